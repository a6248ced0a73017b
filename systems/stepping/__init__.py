"""The step reflex: the capture step (law 5, beyond the paper), its system, kernel, math and configuration."""
