"""Tests of pa_osc.viz."""
