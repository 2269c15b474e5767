name: pa2_rig_trials
description: >
  Paper Fig. 6(d): 20 trials of the PD law (eq. 15) on the PA² desktop rig, each from a
  random initial posture to a random target, with the rig's gains Kp = diag(45, 60),
  Kd = 30 I and torque limits |u2| ≤ 0.3, |u3| ≤ 0.1 N·m (configs/robots/pa2_rig.yaml;
  its link parameters are estimates, not measurements). The paper reports a final error
  below 0.018 m in all 20. Initial postures: joint 1 anywhere, joints 2 and 3 within
  ±2.5 rad (away from the folded posture); targets uniform in area over the reachable
  disk, 2 cm inside its rim. Control at 1 kHz (the stiff gains on the light rig need
  a short control period), 5 s per trial.
base:
  name: pa2_rig_trial
  robot: ../robots/pa2_rig.yaml
  q0: [0.0, 1.0, 1.0]            # replaced by the random draw
  law: pd
  gains: {kp: [45, 60], kd: 30}
  task: {type: setpoint, target: [0.2, 0.1]}   # replaced by the random draw
  qp: {r: 1.0, mode: paper}
  duration: 5.0
  dt: 0.001
  substeps: 1
seed: 2021
tolerance: 0.018               # [m]: the paper's bound for the rig trials
random:
  count: 20
  q0: {uniform: [[-pi, -2.5, -2.5], [pi, 2.5, 2.5]]}
  target: {annulus: {margin: 0.02}}
