"""Configuration: robot, scenario, rig and sweep schemas, and the files they come from.

Each schema is a frozen value object that checks its own invariants; the YAML loaders
only map keys to fields and name the file and key in every error. The checks share one
coercion module (:mod:`pa_osc.config.coerce`: numbers with bounds, integers, choices,
vectors, per-joint values, keys) and one set of ranges (:mod:`pa_osc.config.rules`).
:mod:`pa_osc.config.io` holds the YAML loading and the atomic writes every writer in
the package uses.
"""
