# Diagnosis settings (design.md §8, issue 7): fitting hidden-effect hypotheses to the measured
# data and naming the cause. Schema: coach_rig_ros/diagnosis/config.py (DiagnosisConfig).
diagnosis:
  # Fitting route: lsq = sensitivities + Levenberg-Marquardt; ccf = thesis 3.4 central-composite
  # face-centred design + quadratic response surfaces.
  method: lsq
  ccf:
    n_center: 1        # one centre run: the simulator is deterministic
    refinements: 0     # sequential CCF stages around the optimum (0 = the thesis's single design)
    shrink: 0.5        # half-width factor per refinement
    fraction: full     # full | resv (resolution-V corner fraction, k >= 5 factors)
  lsq:
    step: 1.0e-3       # finite-difference step, coded units (fraction of the half-range)
    max_iter: 50
    ftol: 1.0e-6       # relative RSS decrease per step (n ln(1 + ftol) is negligible in AICc)
    xtol: 1.0e-8       # coded step norm
    lambda0: 1.0e-3
    n_starts: 1        # LM starts: nominal + (n_starts - 1) best CCF design points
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
