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
