# PA² arm (N = 3) in the y_ccw convention: zero of joint 1 along +y, counter-clockwise positive. Used by the PA² tracking case (paper Fig. 3).
# Link parameters are ASSUMED (docs/mathematics.md, "Assumed link parameters"): the paper
# takes them from references we could not obtain. Every link: m = 1 kg, L = 1 m, COM at
# 0.5 m, I_zz = 1/12 kg·m² about the COM.
name: pa2
convention: y_ccw
torque_limit: 10.0
links:
  - {mass: 1.0, length: 1.0, com: 0.5, inertia: 0.08333333333333333}
  - {mass: 1.0, length: 1.0, com: 0.5, inertia: 0.08333333333333333}
  - {mass: 1.0, length: 1.0, com: 0.5, inertia: 0.08333333333333333}
