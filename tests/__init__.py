"""Tests of pa_osc, one folder per package (tests/support: shared helpers)."""
