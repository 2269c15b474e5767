name: momentum_pa3_hover
description: >
  Hovering with momentum (docs/mathematics.md, "Non-zero momentum"): pa3_stabilization's
  target (1.5, 2) m and gains, exact realization, started with p1 = 0.1 kg·m²/s
  (q̇0 = A⁺ p1). The law uses the measured momentum; the null-space term climbs the
  constrained manipulability log det(J Jᵀ) with velocity feedback kv, so the arm keeps
  circulating away from constrained singularities while the tip holds.
robot: ../robots/pa3.yaml
q0: [pi/2, pi, pi/8, pi/8]
momentum: 0.1
law: id
law_momentum: measured
gains: {kp: 10, kd: 3}
task: {type: setpoint, target: [1.5, 2.0]}
secondary: {type: manipulability, k0: 0.1, kv: 2}
qp: {r: 1.5, mode: exact}
duration: 20.0
dt: 0.001
substeps: 1
