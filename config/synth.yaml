# Measured-data synthesizer (coach_rig_ros.synth): defaults of `coach-rig synthesize` and the
# sensor noise added to the truth coach's channels. Units are the channel units of the catalog
# (config/channels.yaml): accelerations g, damper strokes mm, spindle forces N, strains um/m.
schema_version: 1

defaults:
  track: proving_ground   # config/tracks.yaml; its speed_kmh is the default speed
  speed_kmh: null         # null: the track's recommended speed
  duration_s: 60.0        # a little more than one 54 s lap of the default loop at 40 km/h
  seed: 0                 # sensor-noise seed (the road is the track's, fixed by its own seed)
  block_size: 128         # samples per bag message
  start_time_ns: 1700000000000000000   # stamp of the first sample (fixed: bags are bit-identical)

noise:
  # rms of white Gaussian measurement noise (0 - fs/2) per quantity: piezo/ICP accelerometer
  # noise floor + DAQ quantisation ~1 mg, LVDT ~0.05 mm, wheel-force transducer ~20 N, strain
  # bridge ~0.5 um/m.
  floors: {acceleration: 0.001, stroke: 0.05, force: 20.0, strain: 0.5}
  channels: {}            # per-channel overrides {NAME: rms}

# The measured world (coach_rig_ros.synth.world): how the truth differs from the nominal model
# *in form*, besides the hidden effects. Tolerances are 2-sigma of truncated normal laws (the
# "+-" of a production tolerance), except the DAQ skew (uniform). Every draw is recorded in
# the truth sidecar; the diagnosis never reads it. fidelity: exact switches all of it off (the
# closed world of unit tests: truth = model + hidden effects, on the VPG road itself).
world:
  fidelity: realistic
  scatter:                # manufacturing scatter, relative
    stiffness: 0.10       # links, bushings, anti-roll bars, mounts, bump stops, air-spring volume
                          # (rubber parts are typically specified +-10-15 %)
    damping: 0.15         # damper force tables (dampers are accepted at +-15 % of nominal)
    mass: 0.03            # unsprung parts and powertrain
    tyre: 0.08            # tyre radial/longitudinal/cornering stiffness (batch and wear)
    body_stiffness: 0.08  # E of each body region (sheet thickness +-5 %, weld/bond quality)
    body_mass: 0.05       # trim, equipment and glazing items (the total to half of it)
  body:                   # the truth body is finer than the model's
    element_length_factor: 0.7
    modes_factor: 1.5
  road:                   # another road than the VPG model's
    reseed: true          # another realisation of the same ISO 8608 spectra and coherence
    obstacle_position_m: 0.5   # 1-sigma of each obstacle's position along the track
    obstacle_height: 0.10      # 1-sigma of each obstacle's height/depth/amplitude, relative
    speed: 0.03           # 1-sigma of the driven speed, relative (speedometer and driver)
  sensors:                # installation of the accelerometers
    placement_m: 0.02     # a block glued 1-2 cm from its drawing position
    orientation_deg: 2.0  # and a few degrees off the vehicle axes
  daq:
    group_skew_s: 0.0005  # channel-group timing skew (separate DAQ modules), uniform +-
    antialias_hz: 200.0   # anti-alias low-pass of the DAQ (Butterworth, causal)
    antialias_order: 6
