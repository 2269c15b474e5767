name: pa3_stabilization_r100
description: >
  VARIANT of pa3_stabilization.yaml with the QP weight r = 100 instead of 1.5: the ½‖u‖²
  term of eq. 26 biases the torques in proportion to 1/r.
  Paper §IV-B-1, Fig. 4: PA³ stabilization at (1.5, 2) m with the inverse-dynamics law
  (eq. 20) and the joint-range secondary task (eqs. 22–23, k0 = 10, joints 1, 3, 4 in
  [−π, π]), QP r = 1.5, y_ccw convention. Case from the paper's ref. [12].
robot: ../robots/pa3.yaml
q0: [pi/2, pi, pi/8, pi/8]
law: id
gains: {kp: 10, kd: 3}
task: {type: setpoint, target: [1.5, 2.0]}
secondary: {type: joint_range, joints: [1, 3, 4], lower: -pi, upper: pi, k0: 10}
null_space: none                 # the paper's τ0 = 0 (no null-space damping)
sigma0: 0                        # the paper's plain Λ = (J M̄⁻¹ Jᵀ)⁻¹ of eq. 20
qp: {r: 100.0, mode: paper}
duration: 20.0
dt: 0.001
substeps: auto                 # RK4 substeps chosen per period (p1 honest to < 1e-9)
paper: {figure: 4, metric: final_error, bound: 4.64e-4, text: "steady-state error < 4.64e-4 m, joints in range"}
