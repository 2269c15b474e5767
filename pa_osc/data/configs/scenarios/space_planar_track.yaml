name: space_planar_track
description: >
  A planar 3-link arm on a 10 kg satellite free in the plane (k = 3 passive
  coordinates) tracks a circle of radius 0.2 m with the inverse-dynamics law and the
  exact QP; the base drifts and turns as zero momentum dictates.
robot: ../robots/space_planar3.yaml
q0: [0.3, 1.2, 0.9]
law: id
gains: {kp: 25, kd: 10}
task: {type: circle, center: [0.67, 1.35], radius: 0.2, omega: 1.0, axes: [0, 1]}
null_space_damping: 20.0
sigma0: 1.0e-2
qp: {mode: exact, r: 1.0}
duration: 10.0
dt: 0.002
substeps: 1
