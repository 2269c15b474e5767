name: pa3_stabilization_kv
description: >
  VARIANT of pa3_stabilization.yaml (paper QP form, r = 1.5) with a velocity-feedback term
  in the secondary task: q̈0 = d/dt q̇0 + kv (q̇0 − q̇), kv = 1 /s. The paper feeds only
  d/dt q̇0 forward, which leaves the self-motion undamped; the QP damping term then biases
  the task torques (final error 1.9e-3 m). Damping the self-motion removes the bias.
  Paper §IV-B-1, Fig. 4: PA³ stabilization at (1.5, 2) m with the inverse-dynamics law
  (eq. 20) and the joint-range secondary task (eqs. 22–23, k0 = 10, joints 1, 3, 4 in
  [−π, π]), QP r = 1.5, y_ccw convention. Case from the paper's ref. [12].
robot: ../robots/pa3.yaml
q0: [pi/2, pi, pi/8, pi/8]
law: id
gains: {kp: 10, kd: 3}
task: {type: setpoint, target: [1.5, 2.0]}
secondary: {type: joint_range, joints: [1, 3, 4], lower: -pi, upper: pi, k0: 10, kv: 1.0}
sigma0: 0                        # the paper's plain Λ = (J M̄⁻¹ Jᵀ)⁻¹ of eq. 20
qp: {r: 1.5, mode: paper}
duration: 20.0
dt: 0.001
substeps: auto                 # RK4 substeps chosen per period (p1 honest to < 1e-9)
paper: {figure: 4, metric: final_error, bound: 4.64e-4, text: "steady-state error < 4.64e-4 m, joints in range"}
