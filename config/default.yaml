# adhesion-edge service configuration: the embedded default and the one source of default values.
# A user's file (--config) and --set options overlay it key by key; a user's `nodes` map replaces
# this one whole. `adhesion-edge config show` prints the effective values, `config check FILE`
# validates a file. Why each tuned value is what it is: docs/configuration.md.
# Units are SI unless a key says otherwise. Axes: x forward (direction of travel), y to the left,
# z up; yaw positive anticlockwise seen from above. Relative paths resolve against the folder of the
# file that sets them.

vehicle:
  name: generic modern passenger vehicle (Manchester benchmark vehicle 1 masses and suspension)
  # Source of every value not listed here: Iwnicki 1998, Manchester Benchmarks (physics-facts 3.1).
  assumed:
    - wheelset.conicity 0.15 (new P8 on 1:20 BS113A, typical; not in the benchmark table)
    - wheelset.contact_semi_spacing 0.75 m (standard assumption, EN 15302)
    - wheelset.contact_angle 0.05 rad (small-angle tread contact)
    - wheelset.flangeway_clearance 7.5 mm and flange_stiffness 40 MN/m
    - car_body.cog_height 1.8 m (benchmark CoG table)
    - secondary.yaw_damper 1.2 MN s/m per side with 2.5 MN/m series stiffness (the benchmark lists none)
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
    yaw_damper: 1.2e6               # N s/m per side (assumed, see `assumed`)
    yaw_damper_semi_spacing: 1.25   # m
    yaw_damper_series_stiffness: 2.5e6   # N/m, the damper's end-bush stiffness in series (assumed)
  contact:
    semi_axis_a: 5.88e-3
    semi_axis_b: 4.42e-3
    shear_modulus: 82.0e9
    c11: 4.45
    c22: 4.10
    c23: 1.85

can:
  interface: virtual          # python-can interface: socketcan on a gateway, virtual = in-process test bus
  channel: adhesion-edge      # bus name: can0 / vcan0 for socketcan
  bitrate: 1000000            # bit/s (interfaces that set it: slcan, pcan, ...)
  fd: false                   # CAN FD frames
  ignore_config: true         # ignore ~/.canrc and CAN_* environment variables
  kernel_filters: true        # pass the DBC's frame ids as receive filters (kernel filters on SocketCAN)
  receive_queue: 20000        # frames buffered between the reader and the pipeline; overflow is counted
  idle_reopen: 0              # s without any frame before the bus is re-opened (e.g. 5 for socketcand); 0 = never
  extra: {}                   # further python-can keyword arguments (host, port, ...)

dbc:
  files: [../dbc/adhesion_sensors.dbc]   # CAN databases, relative to this file (then the embedded dbc/)
  strict: true                # cantools strict mode: overlapping signals are an error
  gnss: {position_message: GNSS_Position, motion_message: GNSS_Motion}   # GNSS messages on the bus; null = none
  cache: true                 # keep what the decoder reads from each DBC in a file cache (start-up without importing cantools); false = parse with cantools at each start
  cache_dir: null             # folder of that cache; null = $CACHE_DIRECTORY/dbc-layout under systemd, else ~/.cache/adhesion-edge/dbc-layout

# One 6-axis box per axlebox (one instrumented axlebox per wheelset) and per bogie frame, by name.
# A wheelset may carry two boxes, one per axlebox (position y of opposite sign): config/two-boxes.yaml.
# role: wheelset or bogie; index: wheelset 1..4 (1 leads bogie 1) or bogie 1..2.
# position: m from the centre of the body the box is mounted on (wheelset or bogie frame), in vehicle
# axes; orientation_deg: roll, pitch, yaw that take the box's axes to the vehicle's axes.
# signals: canonical channel (ax ay az in m/s^2, gx gy gz in rad/s) -> DBC message and signal, with
# an optional `scale` from the DBC's unit to SI; a missing channel reads 0.
# Optional per node: counter_signal (default Counter) and crc_signal (default CRC), null for boxes
# without them; status_message: the box's heartbeat message (default none); timeout: s without a
# frame before the node is SILENT (default 0.05).
nodes:
  WS1:
    role: wheelset
    index: 1
    position: [0.0, 1.0, 0.0]
    orientation_deg: [0.0, 0.0, 0.0]
    status_message: WS1_Status
    timeout: 0.05
    signals:
      ax: {message: WS1_Accel, signal: AccelX}
      ay: {message: WS1_Accel, signal: AccelY}
      az: {message: WS1_Accel, signal: AccelZ}
      gx: {message: WS1_Gyro, signal: GyroX}
      gy: {message: WS1_Gyro, signal: GyroY}
      gz: {message: WS1_Gyro, signal: GyroZ}
  WS2:
    role: wheelset
    index: 2
    position: [0.0, 1.0, 0.0]
    orientation_deg: [0.0, 0.0, 180.0]
    status_message: WS2_Status
    timeout: 0.05
    signals:
      ax: {message: WS2_Accel, signal: AccelX}
      ay: {message: WS2_Accel, signal: AccelY}
      az: {message: WS2_Accel, signal: AccelZ}
      gx: {message: WS2_Gyro, signal: GyroX}
      gy: {message: WS2_Gyro, signal: GyroY}
      gz: {message: WS2_Gyro, signal: GyroZ}
  WS3:
    role: wheelset
    index: 3
    position: [0.0, 1.0, 0.0]
    orientation_deg: [0.0, 0.0, 0.0]
    status_message: WS3_Status
    timeout: 0.05
    signals:
      ax: {message: WS3_Accel, signal: AccelX}
      ay: {message: WS3_Accel, signal: AccelY}
      az: {message: WS3_Accel, signal: AccelZ}
      gx: {message: WS3_Gyro, signal: GyroX}
      gy: {message: WS3_Gyro, signal: GyroY}
      gz: {message: WS3_Gyro, signal: GyroZ}
  WS4:
    role: wheelset
    index: 4
    position: [0.0, 1.0, 0.0]
    orientation_deg: [0.0, 0.0, 180.0]
    status_message: WS4_Status
    timeout: 0.05
    signals:
      ax: {message: WS4_Accel, signal: AccelX}
      ay: {message: WS4_Accel, signal: AccelY}
      az: {message: WS4_Accel, signal: AccelZ}
      gx: {message: WS4_Gyro, signal: GyroX}
      gy: {message: WS4_Gyro, signal: GyroY}
      gz: {message: WS4_Gyro, signal: GyroZ}
  BG1:
    role: bogie
    index: 1
    position: [0.6, 0.9, 0.25]
    orientation_deg: [0.0, 0.0, 90.0]
    status_message: BG1_Status
    timeout: 0.05
    signals:
      ax: {message: BG1_Accel, signal: AccelX}
      ay: {message: BG1_Accel, signal: AccelY}
      az: {message: BG1_Accel, signal: AccelZ}
      gx: {message: BG1_Gyro, signal: GyroX}
      gy: {message: BG1_Gyro, signal: GyroY}
      gz: {message: BG1_Gyro, signal: GyroZ}
  BG2:
    role: bogie
    index: 2
    position: [0.6, 0.9, 0.25]
    orientation_deg: [0.0, 0.0, 90.0]
    status_message: BG2_Status
    timeout: 0.05
    signals:
      ax: {message: BG2_Accel, signal: AccelX}
      ay: {message: BG2_Accel, signal: AccelY}
      az: {message: BG2_Accel, signal: AccelZ}
      gx: {message: BG2_Gyro, signal: GyroX}
      gy: {message: BG2_Gyro, signal: GyroY}
      gz: {message: BG2_Gyro, signal: GyroZ}

align:
  step: 0.005                 # s, the fixed step of the whole pipeline (200 Hz, the sensor rate); 1e-4..0.1
  latency: 0.02               # s a tick waits for late frames (frame time)
  hold_limit: 0.05            # s a channel's last value may be held before the channel counts as missing
  reset_gap: 0.5              # s of missing data after which the estimators restart
  block_ticks: 10             # ticks per estimator call on the live path (estimates do not depend on it)

conditioning:                 # the same linear filter on every signal (edge/estimate/conditioning.py)
  highpass_hz: 1.0            # Hz, corner of the band-limited integration to velocity and displacement
  highpass_order: 3           # order of that high-pass
  lowpass_hz: 20.0            # Hz, anti-noise corner before the estimator
  yaw_from_accel_hz: null     # Hz: above it an off-centre box's yaw rate comes from a_x = -psi'' y; null = gyro only
  yaw_from_accel_min_offset: 0.3   # m: boxes nearer the centre line than this keep the gyro only
  pair_yaw_crossover_hz: 0.1  # Hz: two boxes per wheelset: averaged gyros below it, differential a_x / track of the boxes above; null = gyros only

estimator:
  gain: steady_state          # steady_state (constant Kalman gain) or time_varying
  include_damping: true       # primary damping in the suspension forces (the paper neglects it)
  tuning:
    force_noise: 2.0e6        # random-walk intensity of the lateral contact force F_FF, N/s^0.5
    moment_noise: 2.0e6       # random-walk intensity of the contact yaw moment M_FF, N m/s^0.5
    motion_noise: 1.0e-3      # process noise on the motion states
    accel_noise: 0.05         # accelerometer measurement sd, m/s^2
    rate_noise: 5.0e-4        # gyro measurement sd, rad/s
    displacement_noise: 2.0e-4   # integrated displacement measurement sd, m
    angle_noise: 5.0e-5       # integrated angle measurement sd, rad
    discretisation: exact     # model sampling: exact (matrix exponential, input hold) or tustin (trapezoidal)
    yaw_acceleration_noise: 6.0e-3   # rad/s^2, sd of the wheelset yaw acceleration, the 5th measurement of a two-box wheelset; null = unused
  divergence_limit: 1.0e6     # N: an |F| estimate beyond this restarts the estimator
  design_cache: true          # keep the designed discrete matrices and steady-state gains in a file cache (start-up without scipy.linalg); false = design at each start
  design_cache_dir: null      # folder of that cache; null = $CACHE_DIRECTORY/estimator-design under systemd, else ~/.cache/adhesion-edge/estimator-design

assessment:
  method: creep_slope         # creep_slope, or paper (5 s boxcar RMS of M_FF over RMS of wheelset yaw acceleration)
  window: 4.0                 # s, moving window of the creep_slope measure (paper: always its 5 s boxcar)
  window_kind: ewm            # boxcar, or ewm (exponentially weighted with the boxcar's mean age)
  band_hz: [1.5, 6.0]         # Hz, band-limit of the force estimates before the windowed moments
  output_rate: 10.0           # estimates per second per wheelset
  settle: 2.0                 # s after an estimator (re)start before samples enter the windows
  calibration_file: calibration.yaml   # look-up measure -> mu from `adhesion-edge calibrate`; null = uncalibrated
  calibration: []             # inline look-up points [{measure, mu}, ...], used when calibration_file is null
  classes: {low: 0.15, very_low: 0.05}   # mu below `low` is low, below `very_low` very low
  speed_fallback: 55.6        # m/s used when GNSS has no speed
  min_speed: 8.0              # m/s; below it no adhesion estimate
  creep_slope:                # keys only the creep_slope method reads (also accepted flat, as assessment.KEY)
    combine: vehicle_trailing # whose creep slope a wheelset reports: own, trailing (its bogie's), bogie, vehicle_trailing
    fast_window: 1.0          # s, a second, shorter window; the smaller measure wins; null = off
    saturation_weight: 0.25   # 0..1, weight of the large-creepage slope (F xi^3 / xi^4) in the measure
    dry_baseline: 1.243e7     # N, this vehicle's creep-slope measure on dry rail; the measure is divided by it
                              # (a per-vehicle value, see docs/accuracy.md); null = the absolute slope
    min_creepage_rms: 1.6e-4  # lateral creepage RMS below which a wet reading is reported as the lowest level
                              # (flagged LOW_EXCITATION); null = off
  paper: {}                   # keys only the paper method reads (none: it always uses its 5 s boxcar)

events:
  open_after: 1.0             # s at a low class before an event opens
  close_after: 2.0            # s back at dry before it closes
  hysteresis: 0.02            # mu margin above `classes.low` needed to recover
  update_interval: 5.0        # s between 'updated' messages of an open event
  combine: leading            # vehicle-level view of the wheelsets: leading, any, majority
  # where events start and end (edge/events/detector.py): the start is moved back to where the measure fell
  # below onset_ratio x its median over the onset_window s before, then by time_offset; the end is
  # the start of the measure's final rise, moved back by end_offset
  time_offset: 0.55           # s; null = assessment.window / 2
  end_offset: 0.0             # s; null = time_offset
  onset_ratio: 0.9            # fraction of the dry level; null = start where the class turned low
  onset_window: 5.0           # s, window of the dry level's median
  onset_lookback: 20.0        # s, how far back the start may move

# Input integrity before estimation (edge/decode/plausibility.py, docs/input-integrity.md). A flagged channel
# sample is dropped (the aligner interpolates across it) and counted per node and reason.
plausibility:
  enabled: true
  status_signal: Status       # the sample frames' status nibble (null: the boxes send none)
  accel_saturated_mask: 1     # status bits meaning "accelerometer saturated" (applies to ax, ay, az)
  gyro_saturated_mask: 2      # status bits meaning "gyro saturated" (gx, gy, gz)
  fault_mask: 12              # status bits that void every channel of the sample (self-test, reserved)
  full_scale_margin: 0.01     # fraction of a signal's DBC half-range at its ends read as saturated
  limits: {}                  # optional channel -> |value| limit in SI units (m/s^2, rad/s)
  accel_rate: 3000.0          # m/s^3: largest plausible change of an acceleration between samples
  gyro_rate: 16.0             # rad/s^2: the same for an angular rate
  gradient_gap: 0.05          # s: a reference sample older than this is not compared against
  yaw_rate_tolerance: 0.08    # rad/s: largest yaw-rate difference between boxes of one bogie
  consistency_age: 0.02       # s: a peer's sample older than this does not take part
  min_peers: 2                # fresh peers that must all disagree before a box's sample is dropped
  max_lead: 0.025             # s: a frame further ahead of the running frame time is one bad frame
  max_lag: 0.1                # s: a frame further behind it is one bad frame
  step_nodes: 2               # nodes whose frames must agree before a clock step is taken as real
  step_frames: 4              # consecutive frames (from those nodes) that must agree on it

gps:
  source: can                 # none, gpsd, nmea (serial device or file) or can (GNSS messages on the bus)
  host: 127.0.0.1             # gpsd host
  port: 2947                  # gpsd port
  nmea_path: null             # serial device (/dev/...) or file for source nmea
  stale_after: 3.0            # s; older fixes are flagged stale
  reconnect_max: 30.0         # s, ceiling of the reconnect back-off

zenoh:
  config_file: zenoh-peer.json5   # Zenoh session config (JSON5), relative to this file; null = Zenoh's defaults
  fleet: demo-fleet
  vehicle: unit-001
  key_prefix: rail/{fleet}/{vehicle}   # every key below starts with this
  estimates_key: adhesion/{wheelset}
  events_key: events/low-adhesion
  status_key: status
  liveliness_key: alive
  publish_rate: 2.0           # estimate messages per second per wheelset
  estimates_express: false    # true: every estimate put is sent alone (Zenoh express); false: a tick's puts share one batch
  status_interval: 1.0        # s between status messages
  history: 1000               # events kept in the publisher's cache for late joiners
  delivery_key: delivery/low-adhesion  # under key_prefix: the receivers' acknowledging queryable
  ack_timeout: 2.0            # s a delivery query waits for the receiver's ack
  ack_retry: 2.0              # s between re-sends of unacknowledged event states while a link is up
  ack_batch: 50               # unacknowledged event states offered per re-send round

store:                        # store-and-forward of events (SQLite)
  path: adhesion-events.sqlite   # relative to the working directory
  retention_days: 30          # days an event is kept
  max_events: 100000          # events kept at most
  busy_timeout: 0.2           # s SQLite waits on another connection's lock per write
  retry_interval: 1.0         # s between write attempts while the store is not writable
  pending_max: 1000           # event states held in memory while the store is not writable

watch:                  # the control-centre watcher (adhesion-edge watch)
  max_message: 65536    # bytes; a larger message is rejected before parsing
  queue_max: 10000      # messages waiting for the watcher's worker thread
  queue_bytes: 16000000 # bytes waiting for the worker thread, all messages together
  estimates_retention: 86400  # s of received estimates kept in the watcher's database
  estimates_max_rows: 1000000 # estimate rows kept in the watcher's database
  max_seq_rate: 10.0    # event states per s of event time a seq may advance by
  log_interval: 10.0    # s between log lines per rejection reason

recorder:                     # black-box recording of the received frames (candump -L format, rotated)
  enabled: false
  path: blackbox/frames.log   # relative to the working directory
  max_bytes: 20000000         # bytes per file before it rotates
  max_files: 5                # files kept

service:
  vehicle_id: unit-001
  log_level: INFO             # DEBUG, INFO, WARNING, ERROR
  watchdog: true              # feed the systemd watchdog when WATCHDOG_USEC is set

# The control centre's fleet view (adhesion-edge serve, edge/wayside): track sites and the web page.
wayside:
  cell_m: 200.0              # m, side of a track site's grid cell
  pass_gap: 120.0            # s; a vehicle silent this long in a site has finished its pass there
  report_confidence: 0.5     # confidence one fresh low/very-low report from one vehicle gives a site
  half_life: 3600.0          # s; a report's weight halves in this time
  dry_passes_to_clear: 2     # finished dry passes after the last report that return a site to green
  recent_passes: 8           # passes kept per site for display
  clock: wall                # ages measured from the wall clock (wall) or the latest data time (data)
  key: rail/**               # key expression the control centre subscribes to
  key_prefix: rail           # messages must arrive on <key_prefix>/<fleet>/<vehicle>/... matching their payload
  vehicle_id_pattern: "^[A-Za-z0-9][A-Za-z0-9_.-]{0,63}$"   # vehicle and fleet ids outside it are rejected
  max_payload_bytes: 65536   # bytes; larger messages are rejected
  queue_max: 200000          # messages waiting for ingest; more are counted as drops
  batch_max: 5000            # messages per store transaction
  batch_wait: 0.02           # s the ingest waits after a batch shorter than batch_max (fewer, larger commits)
  store_sites_interval: 1.0  # s between writes of the changed sites and vehicles to the store
  estimate_retention: 86400.0  # s of raw estimates kept in the store
  map_max_features: 4000     # map items per reply before the server clusters them
  tiles_url: null            # base-map tile URL template with {z}/{x}/{y}; null = plain background
  tiles_attribution: ""      # credit shown with the tiles
  vehicle_stale_after: 300.0 # s without a message after which a vehicle shows as stale
