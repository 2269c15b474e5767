# The paper's PA² desktop rig (Chu et al., ICRA 2021, §V, Fig. 7), as used by
# configs/rigs/pa2_rig.yaml.
#
# ESTIMATE, NOT MEASURED: the paper gives no link parameters for its rig. These numbers
# describe a plausible small desktop arm: aluminium/printed links with the next joint's
# direct-drive motor (T-motor MN4006, ~66 g) at the tip of links 1 and 2. Replace them by
# measured values (mass on a scale, COM by balancing, inertia by a pendulum test) before
# trusting model-based numbers from the real rig.
#   link 1, 2: 0.20 m, 0.14 kg (50 g bar + 70 g motor + 20 g support wheel at the tip):
#              COM 0.164 m, I_zz ≈ 4.9e-4 kg·m² about the COM
#   link 3:    0.15 m, 0.06 kg (40 g bar + 20 g support wheel at the tip): COM 0.10 m,
#              I_zz ≈ 1.5e-4 kg·m² about the COM
# Why not lighter: with the paper's Kd = 30 N·s/m the joint-space damping Jᵀ Kd J reaches
# ~0.7 N·m·s/rad; a 12 cm / 40 g last link (7e-4 s damping time constant) would make the
# discrete 500 Hz loop chatter. The paper's rig, which ran these gains, cannot be lighter
# than that.
# Convention `standard`: joint-1 zero along the base +x axis, counter-clockwise positive;
# the encoders' zero offsets make the real rig read the same way.
name: pa2_rig
convention: standard
torque_limit: [0.3, 0.1]      # [N·m], the paper's limits on joints 2 and 3
reduction: 1.0                # direct drive
position_limit: 100.0         # [rad]; the rig's own envelope is in configs/rigs/pa2_rig.yaml
velocity_limit: 100.0         # [rad/s]
width: 0.02                   # [m], drawn link thickness
description: "Estimated parameters of the paper's PA² desktop rig (not measured)."
links:
  - {mass: 0.14, length: 0.20, com: 0.164, inertia: 4.9e-4}
  - {mass: 0.14, length: 0.20, com: 0.164, inertia: 4.9e-4}
  - {mass: 0.06, length: 0.15, com: 0.10, inertia: 1.5e-4}
