"""Diagnosis: what the simulation gets wrong, which model extension explains it, how well.

Model-independent statistics and design-of-experiments core (docs/architecture.md §8, thesis 3.4):

* :mod:`.doe` -- central-composite face-centred (CCF), full-factorial and Latin-hypercube
  designs in coded units, linear/log coding to physical ranges (:class:`~.doe.Factor`).
* :mod:`.response_surface` -- full quadratic response surfaces (least squares, R², adjusted and
  predicted R², parameter covariance), prediction with standard errors, optimisation of an
  objective of the surfaces with the optimum's uncertainty.
* :mod:`.selection` -- AICc/BIC, Akaike weights, nested F/LR tests and the significance guard
  that answers "none" (no significant model error) when nothing beats the nominal model.
* :mod:`.discrepancy` -- the discrepancy picture of a correlation result (groups x bands,
  over/under, targets vs non-targets, worst channels) and the residual vector for fitting.
* :mod:`.sensitivity` -- hypotheses (parameterised model extensions), Levenberg-Marquardt and
  CCF + response-surface fits with a pluggable ``map_fn`` for parallel evaluation; a package
  (route settings, hypotheses, Levenberg-Marquardt, the fitting routes).
* :mod:`.explain` -- fit every hypothesis (and pairs) and select the cause.
* :mod:`.config` -- ``config/diagnosis.yaml`` as one validated dataclass.
* :mod:`.pipeline` -- :func:`~.pipeline.diagnose`: a measured proving-ground bag -> discrepancy
  picture, effect families as model extensions fitted and selected, the adopted extension
  re-run and the before -> after gain (``diagnosis.json``, ``diagnosis_schema.json``).
"""
