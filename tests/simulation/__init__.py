"""Tests of pa_osc.simulation."""
