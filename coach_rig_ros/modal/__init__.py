"""Modal evidence from measured responses: operational modal analysis (pure numpy/scipy).

* :mod:`.ssi` -- covariance-driven stochastic subspace identification, stabilisation diagram
* :mod:`.oma` -- :func:`~.oma.identify`: conditioning, automatic mode selection, segment-scatter
  uncertainty, excitation harmonics (known orders, apparent damping, kurtosis), user override
* :mod:`.fdd` -- frequency-domain decomposition and EFDD (the second method, a cross-check)
* :mod:`.shapes` -- MAC, MPC, shape normalisation
* :mod:`.model` -- the model's complex modes at the accelerometers (of a linearised model,
  :mod:`coach_rig_ros.vehicle.linearised`), their energy split and observed share; exact
  modal simulation
* :mod:`.pairing` -- test-analysis correlation: pairs by MAC, unpaired and unseen modes
* :mod:`.measured` -- a bag's accelerations, the test's road harmonics, the model for its test,
  ``modal.json`` (``coach-rig modal [--model]``; the page: :mod:`coach_rig_ros.report.modal`)

The method and its limits are described in ``docs/modal.md``.
"""
