# A "true" PA² rig for the emulated twin (configs/rigs/pa2_rig_twin.yaml): the same arm
# as ../robots/pa2_rig.yaml (same joints and lengths) whose masses, centres of mass and
# inertias are off from that estimate by up to ±20 %, with joint friction. The controller
# keeps using the estimate; the twin simulates this file, so identification
# (`pa-osc rig identify`) and robustness can be tested without hardware.
#
#   link   mass [kg]        com [m]            inertia [kg·m²]
#   1      0.14 → 0.161 +15%  0.164 → 0.144 −12%  4.9e-4 → 5.7e-4 +16%
#   2      0.14 → 0.122 −13%  0.164 → 0.180 +10%  4.9e-4 → 4.0e-4 −18%
#   3      0.06 → 0.070 +17%  0.100 → 0.085 −15%  1.5e-4 → 1.75e-4 +17%
# Friction: the passive joint's bearing and support wheel rub most.
name: pa2_rig_true
convention: standard
torque_limit: [0.3, 0.1]      # [N·m], as the estimate
reduction: 1.0
position_limit: 100.0         # [rad]
velocity_limit: 100.0         # [rad/s]
width: 0.02                   # [m]
description: "The twin's true PA² rig: pa2_rig.yaml off by up to ±20 %, with friction."
links:
  - {mass: 0.161, length: 0.20, com: 0.144, inertia: 5.7e-4}
  - {mass: 0.122, length: 0.20, com: 0.180, inertia: 4.0e-4}
  - {mass: 0.070, length: 0.15, com: 0.085, inertia: 1.75e-4}
friction:                     # per joint, base to tip
  viscous: [0.0015, 0.0012, 0.0008]   # [N·m·s/rad]
  coulomb: [0.006, 0.004, 0.003]      # [N·m]
