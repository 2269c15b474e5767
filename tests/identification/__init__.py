"""Tests of pa_osc.identification."""
