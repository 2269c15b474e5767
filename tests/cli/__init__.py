"""Tests of pa_osc.cli."""
