name: space_ur5
description: >
  The UR5 of example-robot-data on a free-flying satellite body of 200 kg with principal
  moments of inertia 20, 20, 20 kg·m² (added to the UR5's own 4 kg base link): k = 6
  passive coordinates, six actuated joints with the URDF's limits (150 N·m for the
  shoulder and elbow, 28 N·m for the wrist); gravity is off. Needs the optional extra
  `robots` (example-robot-data).
example_robot_data: ur5
base: free
ee_frame: tool0
base_body: {mass: 200.0, inertia: [20.0, 20.0, 20.0]}
