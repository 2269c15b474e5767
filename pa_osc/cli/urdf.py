"""``pa-osc urdf``: generate a PA^(N-1) URDF from a robot config or a joint count."""

from __future__ import annotations

import argparse
from pathlib import Path
from typing import Any


def register(subparsers: Any) -> None:
    """Add the ``urdf`` subcommand."""
    parser = subparsers.add_parser(
        "urdf",
        help="generate a URDF (xacro) and print the model summary",
        description="Generate a PA^(N-1) URDF through xacro, cached by content, written "
        "atomically, and print the Pinocchio model summary.",
    )
    source = parser.add_mutually_exclusive_group(required=True)
    source.add_argument("--config", type=Path, help="robot config YAML (configs/robots/*.yaml)")
    source.add_argument(
        "--n", type=int, help="number of joints N, 3 ≤ N ≤ 300 (uniform 1 kg, 1 m links)"
    )
    parser.add_argument(
        "--convention",
        default="standard",
        choices=["standard", "y_cw", "y_ccw"],
        help="with --n: joint-1 zero direction and sign (default: standard)",
    )
    parser.add_argument("-o", "--out", type=Path, help="write the URDF here (default: stdout)")
    parser.add_argument("--quiet", action="store_true", help="do not print the model summary")
    parser.set_defaults(func=run)


def run(args: argparse.Namespace) -> int:
    """Render the URDF, validate it by loading it, write it, print the summary."""
    import sys

    from pa_osc.config.io import atomic_write_text
    from pa_osc.config.robot import Robot
    from pa_osc.config.robot_params import RobotConfig
    from pa_osc.config.urdf import MAX_JOINTS, pinocchio_data_bytes, render_urdf
    from pa_osc.errors import ConfigError

    def check(n: int) -> None:
        if n < 3 and args.config is None:
            raise ConfigError(
                f"--n {n}: a PA^(N-1) arm needs N ≥ 3 joints (one passive, two motors or "
                "more); pass n ≥ 3"
            )
        if n > MAX_JOINTS:
            fix = f"--n {MAX_JOINTS} or fewer" if args.config is None else "fewer links"
            raise ConfigError(
                f"N = {n} joints is above the supported maximum N = {MAX_JOINTS}: Pinocchio's "
                f"Data grows as N³ (about {pinocchio_data_bytes(n) / 1e9:.3g} GB here); give "
                f"{fix}"
            )

    if args.out is not None and args.out.is_dir():
        raise ConfigError(f"-o {args.out} is a directory; give the URDF file to write")
    if args.out is not None:
        from pa_osc.config.outputs import check_output

        check_output(args.out, what="-o", inputs=(args.config,))

    if args.config is not None:
        config = RobotConfig.from_yaml(args.config)
    else:
        check(args.n)  # before building N links
        config = RobotConfig.uniform(args.n, convention=args.convention)
    check(config.n)
    urdf = render_urdf(config)
    robot = Robot(urdf, config=config, source=config.source or config.name)
    if args.out is None:
        sys.stdout.write(urdf)
        return 0
    atomic_write_text(args.out, urdf)
    if not args.quiet:
        print(robot.summary())
        print(f"wrote {args.out}")
    return 0
