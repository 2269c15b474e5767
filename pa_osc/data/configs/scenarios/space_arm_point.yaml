name: space_arm_point
description: >
  The UR5 of example-robot-data on a 200 kg free-flying satellite (k = 6) moves its
  tool to a 3-D point 0.17 m away within the URDF's torque limits, gravity off; the
  base drifts as zero momentum dictates. Needs the optional extra `robots`.
robot: ../robots/space_ur5.yaml
q0: [0.0, -1.2, 1.5, -1.0, -1.5, 0.0]
law: id
gains: {kp: 25, kd: 10}
task: {type: setpoint, target: [0.627, 0.015, 0.344]}
null_space_damping: 20.0
sigma0: 1.0e-2
qp: {mode: exact, r: 1.0}
duration: 5.0
dt: 0.002
substeps: 1
