"""The RMC motion generator: Resolved Momentum Control on a reference model (eqs. 2, 3, 5)."""
