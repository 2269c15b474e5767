name: pa3_tracking_exact
description: >
  Exact-realization QP variant of pa3_tracking.yaml (qp.mode: exact); everything else as the paper.
  Paper §IV-B-2, Fig. 5: PA³ tracking of x_d = (−1.5, 0.2 sin πt − 2) m with the
  inverse-dynamics law (eq. 20, τ0 = 0) and the QP (r = 10), y_ccw convention.
robot: ../robots/pa3.yaml
q0_deg: [100, 50, 20, 30]
law: id
gains: {kp: 200, kd: 200}
task: {type: sinusoid, center: [-1.5, -2.0], amplitude: [0.0, 0.2], omega: pi}
null_space: none                 # the paper's τ0 = 0 (no null-space damping)
sigma0: 0                        # the paper's plain Λ = (J M̄⁻¹ Jᵀ)⁻¹ of eq. 20
qp: {r: 10.0, mode: exact}
duration: 20.0
dt: 0.001
substeps: auto                 # RK4 substeps chosen per period (p1 honest to < 1e-9)
paper: {figure: 5, metric: max_error_last_5s, bound: 5.84e-4, text: "error bound 5.84e-4 m"}
