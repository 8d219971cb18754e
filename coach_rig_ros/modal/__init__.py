"""Modal evidence from measured responses: operational modal analysis (pure numpy/scipy).

* :mod:`.ssi` -- covariance-driven stochastic subspace identification, stabilisation diagram
* :mod:`.oma` -- :func:`~.oma.identify`: conditioning, automatic mode selection, segment-scatter
  uncertainty, excitation harmonics (known orders, apparent damping, kurtosis), user override
* :mod:`.fdd` -- frequency-domain decomposition and EFDD (the second method, a cross-check)
* :mod:`.shapes` -- MAC, MPC, shape normalisation
* :mod:`.measured` -- a bag's accelerations, the test's road harmonics, ``modal.json``
  (``coach-rig modal``)

The method and its limits are described in ``docs/modal.md``.
"""
