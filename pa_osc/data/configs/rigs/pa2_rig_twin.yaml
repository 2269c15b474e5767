# The emulated twin of the paper's PA² rig whose true plant differs from the controller's
# model: the controller (and the preflight) use the estimate ../robots/pa2_rig.yaml, the
# twin simulates ../robots/pa2_rig_true.yaml (masses, COMs and inertias off by up to
# ±20 %, with joint friction). For identification without hardware:
#   pa-osc rig excite configs/rigs/pa2_rig_twin.yaml --emulate --duration 20 --log excite.npz
# Everything else is configs/rigs/pa2_rig.yaml.
robot: ../robots/pa2_rig.yaml
loop_rate: 500.0              # [Hz] control rate
staleness_timeout: 0.02       # [s] oldest acceptable encoder sample or VESC STATUS
velocity_filter: 40.0         # [Hz] first-order low-pass on encoder differences
bus: {interface: socketcan, channel: can0, bitrate: 1000000}
spi: {bus: 0, speed_hz: 1000000}   # AS5047D: SPI mode 1, ≤ 10 MHz
joints:
  joint1:                     # passive: encoder only
    encoder: {source: spi, channel: 0, counts_per_turn: 16384, zero_offset: 0, direction: 1}
  joint2:
    encoder: {source: spi, channel: 1, counts_per_turn: 16384, zero_offset: 0, direction: 1}
    # k_t = 60 / (2π · 380 rpm/V) = 0.0251 N·m/A; 12 A ≈ 0.30 N·m; reduction from the URDF
    motor: {can_id: 23, torque_constant: 0.0251, current_limit: 12.0, direction: 1, pole_pairs: 11}
  joint3:
    encoder: {source: spi, channel: 2, counts_per_turn: 16384, zero_offset: 0, direction: 1}
    motor: {can_id: 24, torque_constant: 0.0251, current_limit: 4.0, direction: 1, pole_pairs: 11}
safety:
  position_limit: {joint1: 12.0, joint2: 2.9, joint3: 2.9}     # [rad] |q| ≤ (or [lo, hi])
  velocity_limit: {joint1: 20.0, joint2: 25.0, joint3: 25.0}   # [rad/s]
  max_torque: {joint2: 0.3, joint3: 0.1}                       # [N·m], the paper's limits
controller:                   # PD law (eq. 15), the paper's rig gains
  kp: [45.0, 60.0]            # [N/m]
  kd: [30.0, 30.0]            # [N·s/m]
  r: 1.0
  qp_mode: paper
emulator:                     # the twin: its true plant and friction differ from `robot`
  plant: ../robots/pa2_rig_true.yaml  # relative to this file; same joints as `robot`
  friction:                   # viscous / coulomb not given: the plant's `friction:`
    smoothing: 0.02                   # [rad/s]
  encoder_latency: 0.0005     # [s] SPI read → sample age
  command_latency: 0.0002     # [s] CAN frame + VESC current loop
  status_period: 0.002        # [s] VESC STATUS / STATUS_4 broadcast (500 Hz)
  physics_dt: 0.0005          # [s] plant RK4 step
  command_timeout: 0.5        # [s] VESC releases the motor without SET_CURRENT
  bus_voltage: 24.0           # [V]
  q0: [0.07, -1.92, -1.91]    # [rad] initial pose of the twin
