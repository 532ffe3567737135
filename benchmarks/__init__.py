"""Benchmarks of the study's hot paths (run by hand; the parity test imports the reference TD3)."""
