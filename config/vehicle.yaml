# Multibody parts of the 4x2 touring coach (12.1 m, 14.5 t, 295/80R22.5 tyres).
# SI units throughout: m, kg, N, Pa, s. Coordinates: x rearwards, y rightwards, z upwards, origin on
# the ground below the front-axle centre (see docs/points.md). Point coordinates of the suspensions are
# given for the right side (y > 0) and mirrored for the left. Body attachment points (FS_*, RA_*,
# PT_mount_*) come from the flex body.
#
# Mass budget (targets below: 5.6 t front / 8.9 t rear axle load = 14.5 t, CoG x = 3.744 m):
# front carriers 2 x 600 kg + rear axle 1400 kg + powertrain 1200 kg = 3.8 t of rigid parts, so the
# flex body (structure + non-structural + lumped masses) must weigh 10.7 t with CoG x = 3.362 m
# (coach_rig_ros.vehicle.assembly.required_body_mass_properties computes this from the file).

gravity: 9.81

# Modal damping ratio of every flexible body mode when no damping law is supplied (Adams default
# CRATIO below 100 Hz is 1 %). The structure package's damping laws override it per mode.
body_damping_ratio: 0.01

front:
  # Unsprung mass per side incl. wheel: tyre 295/80R22.5 (~65 kg) + 22.5x9.00 steel rim (~45 kg),
  # hub, brake disc (~40 kg), caliper + chamber, knuckle + steering arm, half of the wishbones,
  # air spring piston, damper and steering links; the project brief fixes 550-650 kg (front module
  # share moving with the wheel in this lumped model) -> 600 kg.
  carrier_mass: 600.0
  # Wheel + tyre (m 110 kg, r_gyr ~0.40 m about the spin axis) + brake/hub ~ Iyy 45 kg m^2;
  # Ixx, Izz (about axes through the carrier CoG) ~ 35 kg m^2.
  carrier_inertia: [35.0, 45.0, 35.0]
  carrier_cog: [0.0, 0.95, 0.48]
  # Track 2.05 m; static loaded radius of a 295/80R22.5 ~ 0.48 m (free radius 0.52 m).
  wheel_centre: [0.0, 1.025, 0.48]
  # Linearised double wishbone: ball joints where the two links of each A-arm meet.
  lower_ball_joint: [0.0, 0.90, 0.52]
  upper_ball_joint: [0.0, 0.82, 0.84]
  airspring_seat: [0.0, 0.80, 0.55]     # bag 0.40 m tall below FS_*_airspring (z 0.95)
  damper_lower: [0.15, 0.80, 0.40]
  arb_droplink: [0.45, 0.80, 0.40]
  steering_arm: [0.25, 0.80, 0.40]      # track-rod ends behind the axle
  drag_link_arm: [0.10, 0.75, 0.55]     # drag link from the steering box FS_steering (left side)
  # Axial stiffness of a link with its two rubber bushings in series (2 x 4e+7 N/m radial) ~2e+7
  # N/m; small bushing loss.
  link_stiffness: 2.0e+7
  link_damping: 2.0e+3
  steering_stiffness: 1.0e+7
  # Rolling-lobe bag, effective diameter ~250 mm (A 0.050 m^2), 26 l gas incl. piston volume,
  # flared piston +0.12 m^2 per m of compression (progressive). Static pressure ~4.3 bar gauge for
  # (5600 - 1200) kg / 2 per bag (the levelling sets it); k ~ 1.2e+5 N/m -> ~1.2 Hz per corner.
  airspring:
    pressure: 4.3e+5
    volume: 0.026
    area: 0.050
    area_gradient: 0.12
    polytropic_exponent: 1.35
  # Bump stop inside the bag: 70 mm free travel in compression, progressive polyurethane.
  bumpstop: {clearance: 0.070, k1: 2.0e+5, k3: 5.0e+8, side: compression}
  # Rebound stop inside the damper: 80 mm of rebound travel.
  rebound_stop: {clearance: 0.080, k1: 5.0e+5, k3: 1.0e+9, side: rebound}
  # Digressive, asymmetric twin-tube coach damper (rebound ~2x compression, knee ~0.13 m/s):
  # low-speed slope 30 kN s/m rebound / 16 kN s/m compression, ~7.3 kN at 0.52 m/s rebound.
  # Gives ~0.25-0.3 of critical damping of the ~2200 kg corner on ~1.2e+5 N/m.
  damper:
    velocity: [-1.0, -0.52, -0.30, -0.13, -0.05, 0.0, 0.05, 0.13, 0.30, 0.52, 1.0]
    force: [-5200.0, -3600.0, -2700.0, -1700.0, -800.0, 0.0, 1500.0, 3400.0, 5600.0, 7300.0,
            10000.0]
  # Front bar: 6e+4 N m/rad, 0.35 m arms -> 4.9e+5 N/m differential stroke, ~0.7e+6 N m/rad of
  # roll stiffness at the bar bearings (y +-0.60).
  arb: {torsional_stiffness: 6.0e+4, lever_arm: 0.35, damping: 0.0}

rear:
  # Drive axle: housing + differential + half shafts ~750 kg, twin wheels 4 x 110 kg, drums/discs
  # and hubs ~200 kg -> 1400 kg (brief: 1300-1500 kg).
  axle_mass: 1400.0
  # Roll/yaw dominated by the twin wheels at y ~0.9-1.15 m and the housing: ~800 kg m^2;
  # pitch (about the axle) ~150 kg m^2.
  axle_inertia: [800.0, 150.0, 800.0]
  axle_cog: [6.1, 0.0, 0.48]
  wheel_centre: [6.1, 1.025, 0.48]
  lower_link_axle: [6.10, 0.55, 0.40]   # longitudinal lower links from RA_*_lower_link
  upper_link_axle: [6.05, 0.12, 0.80]   # inclined upper V-links from RA_*_upper_link (lateral)
  airspring_seat_front: [5.75, 0.85, 0.60]
  airspring_seat_rear: [6.45, 0.85, 0.60]
  damper_lower_front: [5.85, 0.95, 0.50]
  damper_lower_rear: [6.35, 0.95, 0.50]
  arb_droplink: [6.60, 0.55, 0.45]
  link_stiffness: 3.0e+7
  link_damping: 3.0e+3
  # Four bags for (8900 - 1400) kg: ~18.4 kN each, A 0.045 m^2 -> ~4.1 bar; 22 l; k ~ 1.1e+5 N/m.
  airspring:
    pressure: 4.1e+5
    volume: 0.022
    area: 0.045
    area_gradient: 0.12
    polytropic_exponent: 1.35
  bumpstop: {clearance: 0.075, k1: 3.0e+5, k3: 8.0e+8, side: compression}
  rebound_stop: {clearance: 0.080, k1: 5.0e+5, k3: 1.0e+9, side: rebound}
  # Four dampers share the axle: 0.8 x the front characteristic.
  damper:
    velocity: [-1.0, -0.52, -0.30, -0.13, -0.05, 0.0, 0.05, 0.13, 0.30, 0.52, 1.0]
    force: [-4160.0, -2880.0, -2160.0, -1360.0, -640.0, 0.0, 1200.0, 2720.0, 4480.0, 5840.0,
            8000.0]
  arb: {torsional_stiffness: 8.0e+4, lever_arm: 0.35, damping: 0.0}

powertrain:
  # In-line 6 (~1000 kg wet) + gearbox (~250 kg) ~ 1200 kg (brief 1100-1300 kg); engine bay in
  # the rear overhang between the mounts.
  mass: 1200.0
  cog: [8.15, 0.0, 0.85]
  box: [2.0, 0.9, 1.0]                  # l x w x h of the homogeneous box giving the inertia
  # Rubber mounts tuned so the six mount modes on a rigid body lie in 8-12 Hz
  # (8.1 / 8.7 / 8.7 / 10.1 / 10.2 / 11.7 Hz: lateral, fore-aft, bounce, roll, pitch, yaw).
  mounts:
    - {name: PT_mount_FL, position: [7.40, -0.45, 0.75], stiffness: [9.0e+5, 8.0e+5, 9.0e+5]}
    - {name: PT_mount_FR, position: [7.40, 0.45, 0.75], stiffness: [9.0e+5, 8.0e+5, 9.0e+5]}
    - {name: PT_mount_RL, position: [8.90, -0.45, 0.85], stiffness: [9.0e+5, 8.0e+5, 9.0e+5]}
    - {name: PT_mount_RR, position: [8.90, 0.45, 0.85], stiffness: [9.0e+5, 8.0e+5, 9.0e+5]}
  loss_factor: 0.15                     # natural rubber, eta ~0.1-0.2
  damping_reference_hz: 10.0

rig:
  # Actuator rods: ~1e+8 N/m (steel rod + servo-hydraulic actuator oil column), so rod-carrier
  # modes lie well above 45 Hz; damping ~5 % of critical on the 600 kg carrier.
  # Driven spindle directions: the 10-channel rig of the thesis (docs/thesis.md): vertical +
  # longitudinal at all four spindles, lateral at the right front and right rear; the left
  # spindles are laterally free, so the track change of the front wishbones is not locked. The
  # 11-channel layout adds FL_y; all 12 (x, y, z per wheel) are allowed.
  rod_stiffness: 1.0e+8
  rod_damping: 2.4e+4
  inputs: [FL_x, FL_z, FR_x, FR_y, FR_z, RL_x, RL_z, RR_x, RR_y, RR_z]

targets:
  front_axle_load: 5600.0
  rear_axle_load: 8900.0
  tolerance: 0.005
