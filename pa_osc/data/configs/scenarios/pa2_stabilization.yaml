name: pa2_stabilization
description: >
  Paper §IV-A-1, Fig. 2: PA² end-effector stabilization with the PD law (eq. 15) and the
  torque QP (eq. 26, r = 1). Case from the paper's ref. [8]; the y_cw convention is the one
  under which it behaves as in the paper (docs/mathematics.md, "Conventions"). Duration
  and step are ours (the paper gives neither).
robot: ../robots/pa2_y_cw.yaml
q0: [1.6, 0.9, 0.5]
law: pd
gains: {kp: 50, kd: 50}
task: {type: setpoint, target: [1.7, -1.2]}
null_space: none                 # the paper's τ0 = 0 (no null-space damping)
qp: {r: 1.0, mode: paper}
duration: 20.0
dt: 0.001
substeps: auto                 # RK4 substeps chosen per period (p1 honest to < 1e-9)
paper: {figure: 2, metric: final_error, bound: 2.6e-5, text: "steady-state error norm < 2.6e-5 m"}
