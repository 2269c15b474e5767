name: pa2_workspace
description: >
  Workspace convergence map of the PA² arm from the paper's stabilization posture
  q0 = [1.6, 0.9, 0.5] rad (configs/scenarios/pa2_stabilization.yaml): a square grid
  of set-point targets (pitch 0.3 m) over the reachable disk |x| ≤ 3 m, under both y_cw
  and y_ccw, with the PD law (eq. 15, Kp = Kd = 50 as in the paper) and the
  inverse-dynamics law (eq. 20) used as a stabilizer (Kp = 25, Kd = 10: critically
  damped). Torque limits 10 N·m, QP r = 1 (paper mode). To keep ~1200 rollouts cheap
  the controller runs at 200 Hz (dt = 5 ms) with the plant integrated by RK4 at 1 ms
  (5 substeps), for 10 s: long enough for the paper case to reach ~1e-4 m.
base: ../scenarios/pa2_stabilization.yaml
seed: 0
tolerance: 1.0e-3            # [m]: settling = enter and stay within 1 mm
overrides: {duration: 10.0, dt: 0.005, substeps: 5}
grid:
  convention: [y_cw, y_ccw]
  variant:
    - {name: pd, law: pd, kp: 50, kd: 50}
    - {name: id, law: id, kp: 25, kd: 10}
  target: {annulus_grid: {spacing: 0.3, margin: 0.05}}
