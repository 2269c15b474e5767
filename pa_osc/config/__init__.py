"""Configuration: robot, scenario, rig and sweep schemas, and the files they come from.

Each schema is a frozen value object that checks its own invariants; the YAML loaders
only map keys to fields and name the file and key in every error. :mod:`pa_osc.config.io`
holds the YAML loading and the atomic writes every writer in the package uses.
"""
