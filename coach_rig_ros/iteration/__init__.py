"""RPC-style drive-signal iteration (thesis 2.9.1), functional core without ROS.

* :mod:`~coach_rig_ros.iteration.noise` — band-limited white/pink identification drives.
* :mod:`~coach_rig_ros.iteration.frf` — batched Welch cross spectra, H1, multiple coherence.
* :mod:`~coach_rig_ros.iteration.inverse` — regularised weighted inverse, frequency-domain
  filtering of multichannel signals.
* :mod:`~coach_rig_ros.iteration.rpc` — the resumable iteration loop on a generic plant; a
  package (config, state and records, loop).
* :mod:`~coach_rig_ros.iteration.checkpoint` — atomic checkpoints and resume.
"""
