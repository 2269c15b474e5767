"""Tests of the research harness in benchmarks/."""
