# Virtual proving-ground tracks (coach_rig_ros.vehicle.road) and the VPG driver
# (coach_rig_ros.vehicle.driver). Lengths in m, heights in m, spatial frequency in cycles/m.
# Track coordinates: s along the track from the start of the first section, y rightwards
# (vehicle y), grid centred on y = 0 (wheel paths at y = +-1.025 for the 2.05 m track).
# Section keys: length, name, iso_class (A-H or null = no random profile), gd_n0 (explicit
# Gd(n0) [m^3], overrides the class), obstacles (type: pave | pothole | bump | washboard;
# 'at' is measured from the section start). See road/config.py and road/obstacles.py for every
# key and its default.
schema_version: 1
default: proving_ground

tracks:
  # Default durability loop, 600 m per lap, driven at 40 km/h (11.1 m/s, 54 s per lap), tuned
  # so that the vertical body accelerations carry most of their energy in the two bands a coach
  # shows on a proving ground (thesis 2.x after Eriksson 2002; tests/vehicle/test_vpg.py):
  #  * 1-2 Hz (body bounce/pitch): long waves 5.5-11 m -> a 7 m long-wave undulation (1.6 Hz)
  #    on the class D rough section and an 8 m undulation (1.4 Hz at 40 km/h);
  #  * 8-12 Hz (rear axle hop, powertrain on mounts, body bending): 0.9-1.4 m waves -> class D
  #    content, a 1.1 m washboard (10 Hz), pave and cleat impulses (broadband, wheel hop);
  #  * one-sided bumps and potholes excite roll and body torsion (first torsion 5-9 Hz).
  # With the small test mesh a lap gives median shares (vertical accelerations, 0.5-45 Hz) of
  # 19 % in 1-2 Hz and 33 % in 8-12 Hz (27 % in 5-8 Hz: front wheel hop ~7 Hz, torsion).
  proving_ground:
    speed_kmh: 40.0
    loop: true          # closed loop: drive it for any duration, the lap joint is seamless
    seed: 2012
    ds: 0.01
    dy: 0.1
    width: 3.2
    band: [0.011, 10.0]
    blend: 2.0
    coherence: {model: isotropic}
    sections:
      - {name: lead_in, length: 40.0, iso_class: A}
      - name: rough_d
        length: 150.0
        iso_class: D
        obstacles:
          - {type: washboard, at: 5.0, length: 140.0, wavelength: 7.0, amplitude: 0.020}
      - name: undulation
        length: 60.0
        iso_class: B
        obstacles:
          - {type: washboard, at: 6.0, length: 48.0, wavelength: 8.0, amplitude: 0.035}
      - name: pave
        length: 120.0
        iso_class: C
        obstacles:
          - {type: pave, at: 2.0, length: 116.0, block_length: 0.20, block_width: 0.15,
             height_std: 0.005, joint_width: 0.015, joint_depth: 0.010}
      - name: washboard
        length: 50.0
        iso_class: B
        obstacles:
          - {type: washboard, at: 4.0, length: 41.8, wavelength: 1.1, amplitude: 0.010}
      - name: cleats
        length: 80.0
        iso_class: B
        obstacles:
          - {type: bump, at: 8.0, length: 0.25, height: 0.04, shape: cosine}
          - {type: bump, at: 24.0, length: 0.25, height: 0.04, shape: cosine}
          - {type: bump, at: 40.0, length: 1.0, height: 0.05, shape: trapezoid, ramp: 0.3,
             y_max: 0.0}
          - {type: bump, at: 52.0, length: 1.0, height: 0.05, shape: trapezoid, ramp: 0.3,
             y_min: 0.0}
          - {type: bump, at: 66.0, length: 0.10, height: 0.03, shape: trapezoid, ramp: 0.02}
      - name: potholes
        length: 60.0
        iso_class: C
        obstacles:
          - {type: pothole, at: 12.0, y: -1.0, length: 0.7, width: 0.6, depth: 0.04}
          - {type: pothole, at: 34.0, y: 1.0, length: 0.7, width: 0.6, depth: 0.04,
             shape: flat}
      - {name: run_out, length: 40.0, iso_class: A}

  # Plain ISO 8608 class C road (for checks and for ride studies).
  rough_c:
    speed_kmh: 50.0
    seed: 1
    sections:
      - {name: class_c, length: 1000.0, iso_class: C}

  # Belgian-block straight (pave only, on a smooth base), 30 km/h.
  belgian_blocks:
    speed_kmh: 30.0
    seed: 3
    sections:
      - {name: approach, length: 20.0, iso_class: A}
      - name: blocks
        length: 200.0
        obstacles:
          - {type: pave, block_length: 0.18, block_width: 0.14, height_std: 0.010,
             joint_width: 0.02, joint_depth: 0.012}
      - {name: exit, length: 20.0, iso_class: A}

# VPG driver (coach_rig_ros.vehicle.driver.DriverParams). Gains are tuned for the 14.5 t coach
# at 30-50 km/h (see driver.py for the closed-loop reasoning). The thesis (3.5.1) found that
# heavy steering corrections distort the front lateral spindle forces: the steering loop is
# deliberately slow (long preview, ~0.1 Hz lateral bandwidth).
driver:
  speed:
    kp: 6000.0          # N m per m/s (total drive/brake torque request at the wheels)
    ki: 1800.0          # N m per m
    setpoint_weight: 0.6
    torque_drive_max: 20000.0
    torque_brake_max: 60000.0
  steering:
    preview: 25.0       # m
    kp: 0.02            # rad road-wheel steer per m of previewed lateral error
    ki: 0.002           # rad per (m s)
    kd: 0.004           # rad per (m/s)
    derivative_tau: 0.2 # s, first-order filter on the derivative
    steer_max: 0.35     # rad
    steer_rate_max: 0.5 # rad/s

# Proving-ground mode (coach_rig_ros.vehicle.vpg.VPGConfig): the coach on its tyres with the driver.
vpg:
  start_s: 0.0              # m, front-axle position on the track at t = 0
  settle_s: 2.0             # s simulated before recording (start transient, tyre states)
  tyre_substeps: 4          # tyre-state (spin, relaxed slips) sub-steps per 512 Hz sample
  # Spin inertias: front wheel = tyre ~65 kg + rim ~45 kg at r_gyr ~0.40 m (17.6 kg m^2) + hub
  # and disc -> 20 kg m^2; drive twin = 2 x 17.6 + drums ~5 + driveline reflected through the
  # axle ratio (~3 kg m^2 engine/gearbox x (1 x 3.4)^2 ~ 35, half per side) -> 60 kg m^2.
  spin_inertia_front: 20.0
  spin_inertia_drive: 60.0
  front_tyre: front         # config/tyre.yaml positions
  drive_tyre: drive
  max_lateral_offset: 1.0   # m: a run beyond this fails (the coach left the track)
  compliance_steer: false   # see vpg.py: the coarse mesh's steering mode, held in rig mode only
