# Body-in-white of the coach (coach_rig_ros.structure.bodyinwhite.BodyConfig).
# Vehicle axes: x rearwards, y rightwards, z upwards; origin on the ground below the front-axle
# centre. SI units (m, kg). Tube sections: b along the member's local y, h along local z, wall t.
# Section sizes are typical of welded steel-tube coach bodies (40x40..60x80 mm, 2-3 mm walls
# in the superstructure; 80x120 mm rails in the underframe); they were tuned so the loaded body's
# first torsion (~7 Hz) and first vertical bending (~11 Hz) fall in the plausible bands (docs/architecture.md §3).

element_length: 0.25         # [m] max beam element length (mesh size: 1.0 ≈ 3.7k dof, 0.25 ≈ 19.5k dof, 0.05 ≈ 103k dof)
shear_deformation: true      # Timoshenko (true) or Euler-Bernoulli (false) stiffness
bracket_nodes: 3             # underframe nodes each attachment bracket connects to
stiffness_scale: {}          # {region: factor} joint-stiffness model extension

material: {E: 210.0e+9, nu: 0.3, rho: 7850.0}

geometry:
  x_front: -2.75
  x_rear: 9.35
  half_width: 1.275
  z_chassis: 0.55
  z_floor: 1.25
  z_lower_rail: 1.6
  z_belt: 2.2
  z_window: 3.1
  z_cant: 3.35
  z_roof: 3.6
  frame_rail_y: 0.5
  station_pitch: 0.8
  roof_bow_segments: 6
  front_axle_x: 0.0
  rear_axle_x: 6.1
  front_wheel_arch: [-0.65, 0.65]
  rear_wheel_arch: [5.45, 6.75]
  engine_bay_start: 7.0
  front_door: [-2.5, -1.5]
  middle_door: [5.0, 6.0]
  door_top_z: 3.1
  spring_tower_y: 0.85
  spring_tower_z: 1.0
  engine_cradle_y: 0.45
  engine_cradle_z: 0.8
  side_wall_diagonals: true

sections:
  chassis_rail:     {b: 0.05, h: 0.08, t: 0.0025}
  chassis_cross:    {b: 0.05, h: 0.08, t: 0.003}
  chassis_post:     {b: 0.05, h: 0.05, t: 0.003}
  chassis_diagonal: {b: 0.04, h: 0.04, t: 0.003}
  spring_tower:     {b: 0.08, h: 0.08, t: 0.004}
  engine_cradle:    {b: 0.08, h: 0.10, t: 0.005}
  floor_cross:      {b: 0.04, h: 0.06, t: 0.0025}
  floor_stringer:   {b: 0.04, h: 0.04, t: 0.002}
  floor_side_rail:  {b: 0.05, h: 0.07, t: 0.003}
  floor_diagonal:   {b: 0.03, h: 0.03, t: 0.002}
  pillar:           {b: 0.05, h: 0.05, t: 0.0025}
  lower_rail:       {b: 0.05, h: 0.05, t: 0.0025}
  belt_rail:        {b: 0.06, h: 0.05, t: 0.003}
  window_rail:      {b: 0.04, h: 0.04, t: 0.002}
  cant_rail:        {b: 0.06, h: 0.05, t: 0.003}
  side_diagonal:    {b: 0.04, h: 0.04, t: 0.0025}
  roof_bow:         {b: 0.08, h: 0.04, t: 0.002}
  roof_rail:        {b: 0.04, h: 0.04, t: 0.002}
  roof_diagonal:    {b: 0.03, h: 0.03, t: 0.0015}
  frame_member:     {b: 0.06, h: 0.06, t: 0.003}
  door_post:        {b: 0.10, h: 0.08, t: 0.004}
  door_header:      {b: 0.10, h: 0.08, t: 0.004}
  door_sill:        {b: 0.08, h: 0.12, t: 0.004}
  bracket:          {b: 0.06, h: 0.06, t: 0.005}   # attachment brackets (~8.5 kg/m)

# Interface (Craig-Bampton attachment) points [m], names agreed with the vehicle assembly.
attachments:
  FS_L_airspring: [0.00, -0.80, 0.95]
  FS_R_airspring: [0.00, 0.80, 0.95]
  FS_L_damper: [0.15, -0.70, 1.00]
  FS_R_damper: [0.15, 0.70, 1.00]
  FS_L_lca_front: [-0.20, -0.45, 0.55]
  FS_R_lca_front: [-0.20, 0.45, 0.55]
  FS_L_lca_rear: [0.25, -0.45, 0.55]
  FS_R_lca_rear: [0.25, 0.45, 0.55]
  FS_L_uca_front: [-0.15, -0.55, 0.85]
  FS_R_uca_front: [-0.15, 0.55, 0.85]
  FS_L_uca_rear: [0.20, -0.55, 0.85]
  FS_R_uca_rear: [0.20, 0.55, 0.85]
  FS_L_arb: [0.45, -0.60, 0.70]
  FS_R_arb: [0.45, 0.60, 0.70]
  FS_steering: [-0.40, -0.60, 0.80]
  RA_L_airspring_front: [5.75, -0.85, 1.00]
  RA_R_airspring_front: [5.75, 0.85, 1.00]
  RA_L_airspring_rear: [6.45, -0.85, 1.00]
  RA_R_airspring_rear: [6.45, 0.85, 1.00]
  RA_L_damper_front: [5.85, -0.95, 1.05]
  RA_R_damper_front: [5.85, 0.95, 1.05]
  RA_L_damper_rear: [6.35, -0.95, 1.05]
  RA_R_damper_rear: [6.35, 0.95, 1.05]
  RA_L_lower_link: [5.30, -0.55, 0.55]
  RA_R_lower_link: [5.30, 0.55, 0.55]
  RA_L_upper_link: [5.50, -0.35, 0.90]
  RA_R_upper_link: [5.50, 0.35, 0.90]
  RA_L_arb: [6.60, -0.55, 0.75]
  RA_R_arb: [6.60, 0.55, 0.75]
  PT_mount_FL: [7.40, -0.45, 0.75]
  PT_mount_FR: [7.40, 0.45, 0.75]
  PT_mount_RL: [8.90, -0.45, 0.85]
  PT_mount_RR: [8.90, 0.45, 0.85]

# Strain gauges: nominal position, member kind glued on; fibre = outer face (default normal
# (0, sign y, 0)); strain is axial strain along the member at that fibre.
gauges:
  TCX03_HB: {xyz: [3.5, 1.275, 1.6], member: lower_rail}
  TCX04_VB: {xyz: [4.5, -1.275, 1.6], member: lower_rail}
  TCX04_VF: {xyz: [2.0, -1.275, 1.6], member: lower_rail}
  TCX09_BAK: {xyz: [8.5, 1.275, 1.3], member: floor_side_rail}

# Non-structural mass [kg], spread over the members of the regions by length. Tunable items are
# rescaled (minimum change) so that mass and CoG hit `tuning`.
nonstructural:
  side_left:
    regions: [side_wall_left]
    total_kg: 370.0
    description: "left side panels, glazing (6 mm, ~12 m2), insulation"
  side_right:
    regions: [side_wall_right, right_door_portals]
    total_kg: 390.0
    description: "right side panels, glazing, front and middle door leaves and actuators"
  roof:
    regions: [roof]
    total_kg: 380.0
    description: "roof skin, insulation, luggage racks, ducts"
  floor_interior:
    regions: [floor]
    total_kg: 1000.0
    description: "floor panels, 49 seats (~20 kg), trim, toilet, interior"
  front_end:
    regions: [front_frame]
    total_kg: 180.0
    description: "windscreen, dashboard, driver seat, front bumper and mask"
  rear_end:
    regions: [rear_frame]
    total_kg: 460.0
    description: "rear panels, engine hatch, rear bumper"
  underframe_equipment:
    regions: [underframe]
    total_kg: 380.0
    description: "luggage-bay floor and hatches, air tanks, wiring, piping"
  passengers:
    regions: [floor]
    kinds: [floor_cross]
    x_range: [-2.0, 8.5]
    total_kg: 2200.0
    tunable: false
    payload: true
    description: "payload: ~30 passengers at 75 kg on the floor cross members"

lumped:
  fuel_tank: {xyz: [1.2, -0.9, 0.85], mass: 420.0, inertia: [25.0, 40.0, 40.0], spread_nodes: 6,
              regions: [underframe], description: "fuel tank, ~350 l diesel"}
  roof_ac: {xyz: [3.0, 0.0, 3.75], mass: 300.0, inertia: [60.0, 40.0, 90.0], spread_nodes: 8,
            regions: [roof], description: "roof air-conditioning unit"}
  cooling_package: {xyz: [8.6, 0.9, 1.4], mass: 250.0, inertia: [20.0, 20.0, 20.0],
                    spread_nodes: 6, regions: [engine_bay, rear_frame],
                    description: "radiator, charge-air cooler, fan"}
  batteries: {xyz: [-1.8, 0.6, 0.8], mass: 150.0, spread_nodes: 4, regions: [underframe],
              description: "batteries"}
  luggage: {xyz: [3.0, 0.0, 0.9], mass: 600.0, inertia: [200.0, 400.0, 400.0], spread_nodes: 12,
            regions: [luggage_truss], payload: true,
            description: "payload: luggage in the luggage bay"}

tuning:
  enabled: true
  # Mass and CoG of the sprung body WITHOUT the payload items (passengers 2200 kg, luggage
  # 600 kg): 7900 kg at (3.4955, 0, 1.7506) m, so that the laden body is 10 700 kg with its CoG
  # at (3.3617, 0, 1.60) m: with the vehicle's multibody parts (3800 kg, config/vehicle.yaml)
  # this gives the static axle loads 5.6 t / 8.9 t (wheelbase 6.1 m) of the design geometry.
  # A payload change moves the total mass and CoG as it physically would.
  target_mass: 7900.0
  target_cog: [3.4955, 0.0, 1.7506]
  scale_bounds: [0.2, 5.0]
