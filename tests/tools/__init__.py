"""Tests of pa_osc.tools."""
