# RPC-style drive-signal iteration (thesis 2.9.1, docs/architecture.md §4).
# Schema: coach_rig_ros.iteration.rpc.IterationConfig (unknown keys are rejected).
# Units: Hz, s; noise rms in drive units (m for displacement actuators, N for force actuators).
iteration:
  n_drives: 10                 # 10-channel rig (11 for the 11-channel layout)
  sample_rate: 512.0           # Hz, drives = responses = targets
  max_iterations: 10           # iterations 0..10 (0 = initial drive u0 = J w)
  target_tddi: 0.05            # stop at mean TDDI <= this (thesis limit per channel: 0.3)
  gain: 0.8                    # global gain alpha of u_{i+1} = u_i + alpha J (w - y_i)
  drive_gains: null            # per-drive gains (list of n_drives) or null = all 1
  response_weights: null       # W diagonal per target channel or null = all 1
  response_scaling: unit       # unit | target_rms (W divided by each target's squared in-band RMS: mixed units)
  inverse:
    method: tikhonov           # tikhonov | tsvd
    epsilon: 1.0e-3            # lambda = epsilon * sigma_max^2 per line (tsvd: keep sigma > epsilon * sigma_max)
    band: [0.5, 45.0]          # Hz, J = 0 outside; also the TDDI evaluation band
  frf_update: true             # re-estimate H1 from the accumulated iteration records
  frf_forgetting: 1.0          # weight of earlier spectra at each update (0, 1]
  acceleration: none           # none (classic RPC) | anderson (multisecant combination of the stored runs)
  anderson_depth: 5            # earlier runs the anderson step combines
  divergence_factor: 1.2       # revert when mean TDDI > factor * best
  gain_reduction: 0.5          # gain multiplier on a revert
  min_gain: 0.02               # stop ("stalled") below this gain
  evaluate_in_band: true       # TDDI on band-limited target and response
  target_fade: 0.0             # s half-cosine taper of both target ends (measured records: 1-2 s)
  welch:
    nperseg: 4096              # 0.125 Hz resolution at 512 Hz (8 s): resolves lightly damped modes
    overlap: 0.5
    window: hann
    detrend: constant
  noise:
    duration: 300.0            # s (73 Welch averages with 8 s segments, 50 % overlap)
    band: [0.25, 50.0]         # Hz, must contain inverse.band
    spectrum: pink             # white | pink
    rms: [0.00125]             # m; one value for all drives or one per drive. 2 mm pink noise
                               # exceeds the 150 m/s^2 X/Y acceleration limit (clipped: biased H)
    force_rms: 4000.0          # N; force drives (pairwise control) when rms is one value
    seed: 0
    fade: 2.0                  # s half-cosine fade-in/out
