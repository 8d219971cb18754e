"""Measured-data synthesizer: truth model (nominal + hidden effects), noise, measured bags.

Public API: :func:`~coach_rig_ros.synth.synthesize.synthesize`,
:func:`~coach_rig_ros.synth.truth.apply_effects` (model extensions for the diagnosis),
:mod:`coach_rig_ros.families` (the effect families: registry, :func:`parse_effect`,
:func:`make_effect`),
:func:`~coach_rig_ros.synth.synthesize.read_truth` / ``truth_path`` (sidecar).
"""
