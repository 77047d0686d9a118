"""Optimal control and identification on the generated model (CasADi Opti + IPOPT, CVODES sensitivities)."""
