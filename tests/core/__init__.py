"""Tests of pa_osc.core."""
