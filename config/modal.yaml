# Operational modal analysis (coach-rig modal; coach_rig_ros.modal.oma.OMAConfig). Every key is
# optional; the values below are the defaults. Frequencies in Hz, damping as a ratio.
schema_version: 1
oma:
  fmin_hz: 1.0              # band of the modes sought
  fmax_hz: 45.0
  analysis_rate_hz: null    # null: the smallest integer fraction of the record's rate >= 2.4 fmax
  block_rows: null          # null: lags spanning half a period of fmin_hz (capped at 2400 rows)
  min_order: 4              # orders of the stabilisation diagram
  max_order: 80
  order_step: 2
  tolerances: {frequency: 0.01, damping: 0.05, damping_abs: 1.0e-4, mac_min: 0.98}   # consecutive-order stability
  damping_range: [0.003, 0.3]   # below: periodic excitation (or too short a record); above: noise
  cluster_distance: 0.04    # pole clustering cut: |df|/f + (1 - MAC)
  min_orders_fraction: 0.3  # a mode is stable in at least this share of the orders
  segments: 6               # record segments for the uncertainty (segment scatter)
  harmonics_hz: []          # known excitation frequencies (engine/driveline orders, ...)
  harmonic_tolerance: 0.03  # relative frequency match of a pole with a known excitation
  road_speed_tolerance: 0.08  # driven speed within this of the nominal: fitted to the road orders
  series_min: 3             # >= this many weakly damped poles at k f0: excitation orders (0: off)
  series_damping_max: 0.01  # "weakly damped" for the series rule
  series_tolerance: 0.01    # relative match of a pole with k f0
  kurtosis_max: 2.2         # band-passed modal response below this kurtosis: a sinusoid
  include_hz: []            # user override: keep the mode nearest each frequency
  exclude_hz: []            # user override: drop the mode nearest each frequency
