"""Tests of pa_osc.sweep."""
