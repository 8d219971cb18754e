# Diagnosis settings (docs/architecture.md §8): fitting hidden-effect hypotheses to the measured
# data and naming the cause. Schema: coach_rig_ros/diagnosis/config.py (DiagnosisConfig).
diagnosis:
  # Fitting route: lsq = sensitivities + Levenberg-Marquardt; ccf = thesis 3.4 central-composite
  # face-centred design + quadratic response surfaces; ladder = discrete search (integers).
  method: lsq
  methods:
    damping: ccf       # the thesis's route (3.4) for the damping level
    modes: ladder      # the kept-mode count is an integer: discrete search (no derivative)
  ccf:
    n_center: 1        # one centre run: the simulator is deterministic
    refinements: 2     # sequential CCF stages around the optimum (0 = the thesis's single
                       # design; one 3-point CCF over the damping range's 2.2 decades is too
                       # coarse for a quadratic)
    shrink: 0.5        # half-width factor per refinement
    fraction: full     # full | resv (resolution-V corner fraction, k >= 5 factors)
  lsq:
    step: 0.03         # finite-difference step, coded units (fraction of the half-range).
                       # Not smaller: the body-level extensions (payload, joint) rebuild a
                       # truncated Craig-Bampton basis whose highest kept modes change with
                       # the parameter, so their responses are rugged at small steps (payload
                       # 800 kg, 10 s: step 1e-2 stops at 722 kg, 0.03 finds 796 kg)
    max_iter: 10       # from the best screening point a few steps suffice
    ftol: 1.0e-3       # relative RSS decrease per step (n ln(1 + 1e-3) ~ 0.3 for n = 300:
                       # far below the AICc margin delta_min)
    xtol: 1.0e-8       # coded step norm
    lambda0: 1.0e-3
    n_starts: 1        # LM starts: nominal + (n_starts - 1) best CCF design points
  ladder:              # integer parameters (the mode count)
    levels: 5          # coarse design: the integers at 5 equally spaced coded points (the
                       # screening's levels: those runs are reused)
    points: 4          # integers per refinement stage inside the best value's bracket
  lack_of_fit: 1.0     # RSS/n of a damping cause above which the banded law (r1..r4) is fitted
  pair_partners: 1     # second families fitted with the cause when its residual picture still
                       # shows a finding or a suspect triad (0: single families only)
  screen:
    keep: 2            # hypotheses fitted after screening (0: fit every hypothesis)
    levels: 5          # design points of a one-parameter hypothesis (k >= 2: the 3-level CCF)
    slope_step: 0.1    # coded step of the slope points (nominal +- step per parameter, nested
                       # hypotheses): the local gradient of the calibrated evidence (0: the
                       # quadratic surfaces' gradient, a secant over the design's spacing)
  selection:
    criterion: aicc    # aicc (default: predictive, small-sample corrected) | bic
    alpha: 0.05        # family-wise level of the nested F-test, Bonferroni over candidates
    delta_min: 6.0     # criterion improvement needed to name a cause ("no significant model error" below)
  discrepancy:
    ratio_threshold: 1.5   # band-energy ratio sim/meas beyond which a group is over (1/1.5: under)
    consistency: 0.75      # fraction of the group's channels sharing the sign of the mean
    energy_floor: 1.0e-6   # cells below this fraction of the channel's measured energy are left out
    rigid_body_hz: 3.0     # bands ending at or below are the rigid-body band
    n_worst: 5
    weighting: band_dof    # band_dof (inverse variance, B*T/2) | quantity | equal
    targets: []            # iteration targets; empty = the recorded accelerations
    # transducer noise floors (white rms, channel units, 0 - fs/2): cells whose measured band
    # energy is below noise_margin x the noise's band energy measure the instrument, not the
    # coach (e.g. the lateral spindle force of a wheel without lateral actuator on the rig)
    noise_floor: {acceleration: 0.001, stroke: 0.05, force: 20.0, strain: 0.5}
    noise_margin: 10.0
    # Each cell's ratio is the median over 4 s segments (both records cut at the same times)
    # instead of the whole record's: a few seconds of a wheel lifting off on a washboard, or of
    # a suspension in its end stops on one obstacle, carry several times the 12-45 Hz energy of
    # the rest of a 30 s record, happen or not with a few per cent of speed or tolerance, and
    # were the heaviest tail of the model-form scatter (docs/budget.md). 4 s: 14 segments in
    # 30 s, 0.25 Hz resolution (the 0-3 Hz band's body modes sit at 1-1.5 Hz).
    band_ratio: window_median   # record | window_median
    window_s: 4.0
  # Instrument faults of the measured channels, found before anything is fitted by comparing
  # each channel with the nominal model's run of the same test (coach_rig_ros/signals/quality.py):
  # a saturation the model also has (a bump stop, a tyre lifting off) is physics, not a fault.
  data_quality:
    exclude: true          # leave faulty channels out of the evidence (reported either way)
    clip_band: 0.05        # extreme band: 5 % of the channel's range (min to max)
    clip_fraction: 0.01    # a pile-up: >= 1 % of the samples in that band (a random response's
                           # thinning tail puts ~0.1 % there, bump stops up to ~2 %) ...
    clip_ratio: 20.0       # ... and >= 20 x the model's share, where the model goes beyond
                           # that level (unclipped channels of the realistic suite: up to 20.4 x,
                           # a tyre lifting off at the model's own bound; clipped at 1.5 x rms:
                           # 252 x)
    stuck_s: 0.1           # a value held this long is a dropout (live channels never repeat)
  # Modal evidence (coach_rig_ros/diagnosis/modal_evidence.py): the measured body modes (OMA of
  # the accelerations, config/modal.yaml) against the nominal model's linearised modes. They do
  # not depend on the road, so they judge the band-energy verdict: a cause whose fit moves the
  # modes away from the test is not named, a `none` whose modes are off is `unexplained`.
  modal:
    enabled: true
    min_duration_s: 20.0   # shorter records are not analysed (six segments of a few seconds)
    alpha: 0.01            # level of the modal chi-square tests
    max_model_damping: 0.06  # without a budget's members: damping compared only for lightly
                             # damped model modes (a 16 % damped axle mode is not identified
                             # to any use by minutes of data)
  # The named cause's parameters refined on the extended model's ensemble-mean prediction (the
  # budget's nuisance draws run with the extension; coach_rig_ros/diagnosis/mean_fit.py): the
  # fits use the nominal draw shifted by the nominal model's offset, which biased a worn
  # damper's rebound to 0.63 for 0.5. With the model-form budget only.
  mean_fit:
    steps: 2               # Gauss-Newton steps (0: report the single-draw fit)
    step: 0.1              # forward-difference step, coded: the draws' mean is smooth in the
                           # parameters (the same draws every time), a single draw is rugged
    trust: 0.5             # largest step, coded (infinity norm)
    xtol: 0.02             # stop when a kept step is smaller
  # The named cause's LM fit restarted from the best screening points outside its basin
  # (coach_rig_ros/diagnosis/basins.py): a rotated triad's tilt and turn fit about equally well;
  # every other minimum within the joint confidence region's margin widens the intervals.
  basins:
    starts: 2              # restarts (0: none); the CCF route and the integer ladder: none
    separation: 0.25       # coded distance (infinity norm) of a restart / another minimum
    level: 0.95            # of the joint confidence region: RSS within s^2 chi2_k(level)
