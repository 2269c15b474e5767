name: space_planar3
description: >
  A planar 3-link arm (links 1.0, 0.8, 0.6 m; 1.0, 0.8, 0.6 kg) on a 10 kg satellite
  body free in the plane (Pinocchio's planar joint: k = 3 passive coordinates). Every
  joint is actuated; gravity is off.
urdf: space_planar3.urdf
base: planar
ee_frame: ee
base_body: {mass: 10.0, inertia: [1.0, 1.0, 1.5]}
