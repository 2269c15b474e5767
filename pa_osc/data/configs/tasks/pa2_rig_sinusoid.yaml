# Tracking on the PA² rig: the paper's PA² sinusoid (Fig. 3: amplitude 0.2 m at ω = π rad/s
# on an arm of 2.4 m reach) scaled to the rig's 0.55 m reach: 5 cm up and down at ω = π
# rad/s (a 2 s period), centred in front of the twin's default pose.
#   pa-osc rig plan configs/rigs/pa2_rig.yaml --task configs/tasks/pa2_rig_sinusoid.yaml
#   pa-osc rig run  configs/rigs/pa2_rig.yaml --task configs/tasks/pa2_rig_sinusoid.yaml --emulate
description: "the paper's PA² sinusoid scaled to the rig's workspace"
task: {type: sinusoid, center: [0.05, -0.15], amplitude: [0.0, 0.05], omega: pi}
law: id            # the inverse-dynamics law (eq. 20) feeds the reference's ẍ_d forward
duration: 12.0     # [s]
