name: momentum_pa2_tracking
description: >
  pa2_tracking_exact started with p1 = 0.1 kg·m²/s (q̇0 = A⁺ p1, docs/mathematics.md,
  "Non-zero momentum"): the arm circulates while the tip tracks x_d = (−1, 0.2 sin πt − 1.5) m.
  With law_momentum: measured (p1 = A q̇ each step) it tracks as at p1 = 0; set
  law_momentum: zero for the paper's zero-momentum law, which misses by centimetres.
robot: ../robots/pa2.yaml
q0_deg: [100, 50, 20]
momentum: 0.1
law: id
law_momentum: measured
gains: {kp: 100, kd: 100}
task: {type: sinusoid, center: [-1.0, -1.5], amplitude: [0.0, 0.2], omega: pi}
qp: {r: 50.0, mode: exact}
duration: 20.0
dt: 0.001
substeps: 1
