"""Independent references: simulators written from the equations in plain numpy/scipy, sharing no code with the
engine (``runtime``) or the derivation (``derive``), to check them against."""
