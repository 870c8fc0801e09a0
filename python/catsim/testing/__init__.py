"""Test support shipped for tests and benchmarks only: the NumPy reference (oracle)."""
