"""Signal processing core of the correlation (thesis 2.10): pure numpy/scipy/numba, no rclpy.

* :mod:`.conditioning` -- mean removal, zero-phase low-pass, alignment check, time-shift estimate
* :mod:`.psd` -- Welch PSD; :mod:`.bands` -- band energies and sim/meas ratios
* :mod:`.tddi` -- time domain discrepancy index (eq. 55-57)
* :mod:`.rainflow` -- ASTM E1049-85 rainflow counting (numba kernel), fused pseudo-damage
* :mod:`.damage` -- S-N curve (Basquin, optional Haibach knee), Miner sum, D_rel (eq. 58-61)
* :mod:`.correlation` -- :func:`~.correlation.correlate` -> :class:`~.correlation.CorrelationResult`
  with JSON serialisation and schema (``correlation_schema.json``)
"""
