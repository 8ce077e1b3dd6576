# Test config: a box with IEEE-float and big-endian signals (not vectorisable: the batch path must fall
# back to cantools for them). Only can/dbc/nodes differ from the default.
# Units are SI unless a key says otherwise. Axes: x forward (direction of travel), y to the left,
# z up; yaw positive anticlockwise seen from above. Relative paths resolve against this folder.

vehicle:
  name: generic modern passenger vehicle (Manchester benchmark vehicle 1 masses and suspension)
  # Source of every value not listed here: Iwnicki 1998, Manchester Benchmarks (physics-facts 3.1).
  assumed:
    - wheelset.conicity 0.15 (new P8 on 1:20 BS113A, typical; not in the benchmark table)
    - wheelset.contact_semi_spacing 0.75 m (standard assumption, EN 15302)
    - wheelset.contact_angle 0.05 rad (small-angle tread contact)
    - wheelset.flangeway_clearance 7.5 mm and flange_stiffness 40 MN/m
    - car_body.cog_height 1.8 m (benchmark CoG table)
    - secondary.yaw_damper 500 kN s/m per side with 3 MN/m series stiffness (the benchmark lists none)
    - contact semi-axes and Kalker coefficients from physics-facts 2.3 (E 210 GPa, nu 0.28, crown 0.30 m)
  car_body: {mass: 32000.0, yaw_inertia: 1.97e6, roll_inertia: 56800.0, cog_height: 1.8}
  bogie: {mass: 2615.0, yaw_inertia: 3067.0, semi_wheelbase: 1.28, semi_bogie_centres: 9.5}
  wheelset:
    mass: 1813.0
    yaw_inertia: 1120.0
    rolling_radius: 0.46
    contact_semi_spacing: 0.75
    conicity: 0.15
    contact_angle: 0.05
    flangeway_clearance: 0.0075
    flange_stiffness: 4.0e7
  primary: {kx: 31.391e6, ky: 3.884e6, cx: 15.0e3, cy: 2.0e3, semi_spacing: 1.0}
  secondary:
    ky: 160.0e3
    cy: 32.0e3
    kx: 160.0e3
    semi_spacing: 1.0
    yaw_stiffness: 10.5e3
    yaw_damper: 500.0e3             # assumed (the benchmark lists none): without it the bogies hunt
    yaw_damper_semi_spacing: 1.25   # below 60 m/s at dry and ~16 m/s at low mu (Polach slope 0.2 x Kalker)
    yaw_damper_series_stiffness: 3.0e6   # assumed; with it linear critical speed >= 103 m/s at any mu
  contact:
    semi_axis_a: 5.88e-3
    semi_axis_b: 4.42e-3
    shear_modulus: 82.0e9
    c11: 4.45
    c22: 4.10
    c23: 1.85

can:
  interface: virtual
  channel: adhesion-edge-float
  bitrate: 500000

dbc:
  files: [dbc/float_imu.dbc]
  strict: true
  gnss: null

nodes:
  WS1:
    role: wheelset
    index: 1
    status_message: null
    counter_signal: null
    crc_signal: null
    timeout: 0.05
    signals:
      ay: {message: IMU_Lat, signal: AccY}
      gz: {message: IMU_Lat, signal: RateZ}
      az: {message: IMU_Vert, signal: AccZ}

align:
  step: 0.005                 # 200 Hz, the sensor rate
  latency: 0.02
  hold_limit: 0.05
  reset_gap: 0.5

conditioning:
  highpass_hz: 0.3
  highpass_order: 2
  lowpass_hz: 20.0

estimator:
  gain: steady_state
  include_damping: true
  tuning:
    force_noise: 2.0e6
    moment_noise: 2.0e6
    motion_noise: 1.0e-3
    accel_noise: 0.05
    rate_noise: 5.0e-4
    displacement_noise: 2.0e-4
    angle_noise: 5.0e-5
  divergence_limit: 1.0e6

assessment:
  method: creep_slope          # or: paper (5 s RMS of M_FF / RMS of wheelset yaw acceleration)
  window: 5.0
  band_hz: [0.5, 10.0]
  output_rate: 10.0
  calibration_file: null
  classes: {low: 0.15, very_low: 0.05}
  speed_fallback: 55.6
  min_speed: 8.0

events:
  open_after: 1.0
  close_after: 2.0
  hysteresis: 0.02
  update_interval: 5.0
  combine: leading

gps:
  source: can
  stale_after: 3.0

zenoh:
  config_file: zenoh-peer.json5
  fleet: demo-fleet
  vehicle: unit-001
  key_prefix: rail/{fleet}/{vehicle}
  estimates_key: adhesion/{wheelset}
  events_key: events/low-adhesion
  status_key: status
  liveliness_key: alive
  publish_rate: 2.0
  status_interval: 1.0
  history: 1000

store:
  path: adhesion-events.sqlite
  retention_days: 30
  max_events: 100000

recorder:
  enabled: false
  path: blackbox/frames.log
  max_bytes: 20000000
  max_files: 5

service:
  vehicle_id: unit-001
  log_level: INFO
  watchdog: true
