"""Step time of a floating-base (cyclic) scenario against its floor.

``python -m benchmarks.cyclic_bench space_arm_point`` runs the scenario, then replays
its states through a fresh :class:`~pa_osc.core.controller.OperationalSpaceController`,
timing each ``torques()``, interleaved with the floor at the same state: the Pinocchio
calls the step makes (crba, Coriolis, frame placement, Jacobian and its time variation,
M⁻¹) and ProxQP's update and solve on the same QP data (H, g), on a solver of its own
made by :func:`~pa_osc.core.qp.proxqp_solver`. It prints the medians and the ratio.
Times are this machine's; nothing in the tests asserts on them.
"""

from __future__ import annotations

import argparse
import statistics
import time
from collections.abc import Sequence

import pinocchio as pin

from pa_osc.config.reference import resolve
from pa_osc.config.scenario import Scenario
from pa_osc.core.projection import project
from pa_osc.core.qp import TorqueQP, proxqp_solver
from pa_osc.errors import ConfigError

__all__ = ["main", "measure"]

_LOCAL_WORLD_ALIGNED = pin.ReferenceFrame.LOCAL_WORLD_ALIGNED


def measure(scenario: Scenario, steps: int | None = None) -> dict[str, float]:
    """Medians in [µs] of the step, the floor, its Pinocchio and ProxQP parts, and the ratio."""
    from pa_osc.simulation import simulate

    rollout = simulate(scenario)
    count = len(rollout.t) if steps is None else min(steps, len(rollout.t))
    robot = scenario.robot
    model, data = robot.model, robot.model.createData()
    ee = model.getFrameId(robot.ee_frame)
    reference = scenario.make_controller()  # gives τ_osc of every step
    timed = scenario.make_controller()
    lower, upper = timed.torque_limits
    selection = TorqueQP(robot.actuated, lower, upper, scenario.qp)  # its (H, g)
    solver = proxqp_solver(len(lower), scenario.qp)
    perf = time.perf_counter
    step_times, pin_times, qp_times = [], [], []
    for k in range(count):
        t, q, v = float(rollout.t[k]), rollout.q[k], rollout.dq[k]
        reference.torques(t, q, v)
        d = reference.diagnostics()
        P = project(robot.terms(q, v)).P
        H, g = selection.build(P, d.tau_osc)[:2]  # the data ProxQP is given
        start = perf()
        timed.torques(t, q, v)
        step_times.append(perf() - start)
        start = perf()
        pin.crba(model, data, q)
        pin.computeCoriolisMatrix(model, data, q, v)
        pin.updateFramePlacement(model, data, ee)
        pin.getFrameJacobian(model, data, ee, _LOCAL_WORLD_ALIGNED)
        pin.getFrameJacobianTimeVariation(model, data, ee, _LOCAL_WORLD_ALIGNED)
        pin.computeMinverse(model, data, q)
        middle = perf()
        if k:
            solver.update(H=H, g=g, update_preconditioner=False)
        else:
            solver.init(H, g, None, None, None, None, None, lower, upper)
        solver.solve()
        _ = (solver.results.info.status, solver.results.x)
        qp_times.append(perf() - middle)
        pin_times.append(middle - start)
    floor = [a + b for a, b in zip(pin_times, qp_times, strict=True)]
    medians = {
        "step": statistics.median(step_times),
        "floor": statistics.median(floor),
        "pinocchio": statistics.median(pin_times),
        "proxqp": statistics.median(qp_times),
    }
    result = {name: 1e6 * value for name, value in medians.items()}
    result["ratio"] = medians["step"] / medians["floor"]
    result["steps"] = float(count)
    return result


def main(argv: Sequence[str] | None = None) -> int:
    """Command line: ``python -m benchmarks.cyclic_bench SCENARIO [--steps K]``."""
    parser = argparse.ArgumentParser(prog="python -m benchmarks.cyclic_bench", description=__doc__)
    parser.add_argument("scenario", help="a shipped floating-base scenario name or a YAML path")
    parser.add_argument("--steps", type=int, default=None, help="timed steps (default: all)")
    args = parser.parse_args(argv)
    try:
        scenario = Scenario.from_yaml(resolve(args.scenario, "scenarios"))
        if scenario.robot.planar_chain:
            raise ConfigError(
                f"{args.scenario}: not a floating-base scenario; time PA^(N-1) arms with "
                "`pa-osc bench`"
            )
        r = measure(scenario, args.steps)
    except ConfigError as exc:
        parser.exit(2, f"cyclic_bench: error: {exc}\n")
    print(
        f"{scenario.name}: nv = {scenario.robot.nv}, {int(r['steps'])} steps: step median "
        f"{r['step']:.1f} µs; floor {r['floor']:.1f} µs (Pinocchio {r['pinocchio']:.1f}, "
        f"ProxQP {r['proxqp']:.1f}); ratio {r['ratio']:.2f}×"
    )
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
