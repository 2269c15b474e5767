"""Research harness of the checkout, not part of the package: studies and campaigns on the
rig's twin and the floating-base step benchmark. Run each from the repository's root as
``python -m benchmarks.<name>`` (benchmarks/README.md)."""
