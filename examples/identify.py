"""Identify the restitution (and the stiffness) from noisy 1 kHz angle samples, through the integrator.

    python examples/identify.py [--T 0.6] [--noise 1e-4] [--out examples-out/identify]
"""

from __future__ import annotations

import argparse
from pathlib import Path

from selfimpact.control import ocp
from selfimpact.runtime.model import Model


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--T", type=float, default=0.6, help="observed time [s]")
    ap.add_argument("--noise", type=float, default=1e-4, help="angle noise, standard deviation [rad]")
    ap.add_argument("--out", type=Path, default=Path("examples-out/identify"))
    args = ap.parse_args(argv)
    args.out.mkdir(parents=True, exist_ok=True)
    res = ocp.identify(Model.load("paper"), T=args.T, noise=args.noise)
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    fig, (a1, a2) = plt.subplots(2, 1, figsize=(8, 6.5), sharex=True)
    a1.plot(res.t, res.data[:, 0], ".", ms=2, label="theta1 samples")
    a1.plot(res.t, res.data[:, 1], ".", ms=2, label="theta2 samples")
    a1.plot(res.t, res.fit[:, 0], "k-", lw=0.8, label="fit")
    a1.plot(res.t, res.fit[:, 1], "k-", lw=0.8)
    a1.set(ylabel="angle [rad]", title=f"Identification, scene paper: chi = {res.chi:.5f} (true {res.chi_true})")
    a1.legend(fontsize=8)
    a2.plot(res.t, (res.data - res.fit) * 1e6, ".", ms=2)
    a2.set(xlabel="t [s]", ylabel="residual [micro rad]", title=f"residual rms {res.residual_rms:.3g} rad "
           f"(noise {res.noise:g})")
    fig.tight_layout()
    fig.savefig(args.out / "identify.png", dpi=100)
    plt.close(fig)
    text = f"""# Identification

Truth: scene `paper`, chi = {res.chi_true}, k = 10^{res.log10_k_true:g} N m/rad (r = 1e8), {len(res.t)} samples of
both angles at 1 kHz over {args.T:g} s with Gaussian noise of {res.noise:g} rad. Parameters (xi, log10 k), xi =
c / (2 sqrt(k I)); residual Jacobian from CVODES forward sensitivities (CasADi); Levenberg-Marquardt.

- xi = {res.xi:.6g} +- {res.sigma_xi:.2g} (true {res.xi_true:.6g}); chi = {res.chi:.6f} (true {res.chi_true},
  error {res.chi - res.chi_true:+.2g})
- log10 k = {res.log10_k:.3f} +- {res.sigma_log10_k:.2g} (true {res.log10_k_true:g}): the stiffness is only weakly
  identifiable, because an impact lasts ~3e-5 s, far below the 1 ms sampling; chi is set by the impact velocities.
- {res.iterations} iterations ({res.message}; {res.failed_evaluations} trial parameters CVODES could not
  integrate); residual rms {res.residual_rms:.3g} rad against noise {res.noise:g} rad.

![identify](identify.png)
"""
    (args.out / "REPORT.md").write_text(text)
    print(text)
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
