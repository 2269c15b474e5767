# PA² arm (N = 3) in the y_cw convention: zero of joint 1 along +y, clockwise positive. Used by the PA² stabilization case (paper Fig. 2).
# Link parameters are ASSUMED (docs/mathematics.md, "Assumed link parameters"): the paper
# takes them from references we could not obtain. Every link: m = 1 kg, L = 1 m, COM at
# 0.5 m, I_zz = 1/12 kg·m² about the COM.
name: pa2_y_cw
convention: y_cw
torque_limit: 10.0
links:
  - {mass: 1.0, length: 1.0, com: 0.5, inertia: 0.08333333333333333}
  - {mass: 1.0, length: 1.0, com: 0.5, inertia: 0.08333333333333333}
  - {mass: 1.0, length: 1.0, com: 0.5, inertia: 0.08333333333333333}
