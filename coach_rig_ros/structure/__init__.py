"""Structural dynamics of the coach body (functional core, no ROS).

* :mod:`.sections` — thin-walled rectangular tube sections, material.
* :mod:`.beam` — 3-D Timoshenko beam elements, consistent mass, sparse assembly, point masses,
  strain recovery.
* :mod:`.shell` — flat MITC4/QM6 quadrilateral and MITC3/CST triangle shells, consistent or
  lumped mass, Z1/Z2 surface strain recovery.
* :mod:`.nastran` — Nastran bulk-data import (pyNastran reads the cards), verification
  eigen-solve, Craig-Bampton body of an imported model, BDF export of the beam body; a
  package (deck reading and card check, card builder, beam mass, model and eigen-solve,
  interface and gauges, reduction, report, export, body YAML).
* :mod:`.bodyinwhite` — procedural body-in-white from ``config/body.yaml`` (regions, doors,
  attachment points, gauges, mass tuning, joint-stiffness scaling).
* :mod:`.modeshapes` — free-free modes and automatic mode-type labels.
* :mod:`.craig_bampton` — Craig-Bampton + Adams orthonormalisation → :class:`.flexbody.FlexBody`,
  with an on-disk cache; a package (reduction and orthonormalisation, mode ladder, cache,
  flex-body build).
* :mod:`.damping` — modal damping laws (Adams default, STEP, nested IF, overrides).
* :mod:`.info` — ``coach-rig model info`` table.
"""
