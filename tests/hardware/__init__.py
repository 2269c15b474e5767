"""Tests of pa_osc.hardware."""
