"""Tests of pa_osc.config."""
