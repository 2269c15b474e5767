"""Helpers shared by the tests: closed forms, robots, tables, a headless browser."""
