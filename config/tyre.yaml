# Tyres of the coach (coach_rig_ros.vehicle.tyre.TyreParams): 295/80R22.5 at about 8 bar, the
# size fitted to the tested Scania Touring (thesis 3.1.1; the thesis itself had only an FTire of a
# 315/80R22.5). SI units. Values are engineering estimates with the reasoning given, not fits
# to measurements of this tyre; change them here, never in code.
schema_version: 1

templates:
  t295_80r22_5: &t295
    # Geometry: rim 22.5 in = 571.5 mm, section height 0.80 x 295 mm = 236 mm
    # -> overall diameter 571.5 + 2 x 236 = 1043.5 mm -> r0 = 0.522 m (catalogues list ~1044 mm).
    unloaded_radius: 0.522
    width: 0.295
    # Radial stiffness: a 295/80R22.5 carries ~32 kN (3.25 t, load index ~150 at 8 bar) at a
    # deflection of ~13-15 % of its 236 mm section height, i.e. ~33 mm -> k = 32e3/0.033
    # ~ 0.97 MN/m; 0.95 MN/m used. Static: front tyre 27.5 kN -> 29 mm, drive twin 21.8 kN per
    # tyre -> 23 mm.
    radial_stiffness: 9.5e+5
    # Radial damping: ~5 % of critical for ~450 kg of unsprung mass per wheel,
    # 0.05 x 2 sqrt(0.95e6 x 450) ~ 2.1 kN s/m (truck tyres: 1-3 kN s/m).
    radial_damping: 2.0e+3
    nominal_load: 3.0e+4
    # Longitudinal slip stiffness: C_kappa/Fz ~ 10 for truck tyres (cars 15-20) -> 3.0e5 N per
    # unit slip at 30 kN, roughly proportional to load (q = 1).
    longitudinal_stiffness: 3.0e+5
    load_exponent_kappa: 1.0
    # Cornering stiffness: cornering coefficient ~0.12 /deg for truck tyres -> 0.12 x 30 kN/deg
    # = 3.6 kN/deg = 2.1e5 N/rad at 30 kN, growing less than proportionally with load (q = 0.7).
    cornering_stiffness: 2.1e+5
    load_exponent_alpha: 0.7
    # Peak friction on dry proving-ground asphalt ~0.8; shape C = 1.4 -> sliding force
    # sin(1.4 pi/2) = 0.81 of the peak.
    friction: 0.8
    shape: 1.4
    # Relaxation lengths sigma = C / k_carcass: longitudinal 3.0e5 / ~1.0e6 N/m ~ 0.3 m,
    # lateral 2.1e5 / ~3.5e5 N/m ~ 0.6 m (truck tyres 0.4-1.0 m).
    relaxation_long: 0.3
    relaxation_lat: 0.6
    # Rolling resistance coefficient of a long-haul/coach tyre: 0.005-0.007.
    rolling_resistance: 0.006
    # Effective rolling radius r_e = r0 - rho/3 (radial tyre): 0.522 - 0.029/3 = 0.512 m,
    # i.e. a rolling circumference of 3.22 m, as catalogues list (~3.2 m).
    rolling_radius_factor: 0.3333333333333333
    envelope:
      # Tandem elliptical cams (Schmeitz 2004). The cam contour is the free outer contour of the
      # tyre outside the footprint: a circle of the unloaded radius (a_e = b_e = r0, c_e = 2).
      # The cams sit near the footprint ends: l_s = 0.2 m, ~0.8 of the ~0.25 m contact length at
      # 30 kN. Three lateral lines over the tread width.
      model: tandem_cam
      a_e: 0.522
      b_e: 0.522
      c_e: 2.0
      l_s: 0.20
      n_lines: 3

tyres:
  # Front axle (independent suspension): one tyre per side, 5.6 t axle -> 27.5 kN per tyre.
  front:
    <<: *t295
    count: 1
  # Drive axle (rigid): twin tyres per side (8.9 t axle -> 21.8 kN per tyre), centres 0.34 m
  # apart (22.5 x 9.00 rims with the usual twin offset). Stiffnesses add (count folded in).
  drive:
    <<: *t295
    count: 2
    twin_spacing: 0.34
