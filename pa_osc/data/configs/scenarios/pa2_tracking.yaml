name: pa2_tracking
description: >
  Paper §IV-A-2, Fig. 3: PA² tracking of x_d = (−1, 0.2 sin πt − 1.5) m with the
  inverse-dynamics law (eq. 20, τ0 = 0) and the QP (r = 50), y_ccw convention.
robot: ../robots/pa2.yaml
q0_deg: [100, 50, 20]
law: id
gains: {kp: 100, kd: 100}
task: {type: sinusoid, center: [-1.0, -1.5], amplitude: [0.0, 0.2], omega: pi}
null_space: none                 # the paper's τ0 = 0 (no null-space damping)
sigma0: 0                        # the paper's Λ = (J M̄⁻¹ Jᵀ)⁻¹: this case passes σ_min(J) = 3.5e-6 at t = 1.439 s
qp: {r: 50.0, mode: paper}
duration: 20.0
dt: 0.001
substeps: auto                 # RK4 substeps chosen per period (p1 honest to < 1e-9)
paper: {figure: 3, metric: max_error_last_5s, bound: 2.69e-4, text: "error bound 2.69e-4 m"}
