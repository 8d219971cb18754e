"""Lab file formats: import measured data, export responses and drive files.

Modules (one concept each; every one has its own error class, a subclass of
:class:`~coach_rig_ros.errors.CoachRigError`, whose messages name the file and the
keyword/channel at fault):

* :mod:`.rpc3` — MTS RPC III time histories (``.rsp`` ``.drv`` ``.tim``), read and write.
* :mod:`.mdf` — ASAM MDF3/4 import via asammdf: channel selection, unusable channels skipped
  and reported, undecoded bus logs recognised, common time base.
* :mod:`.csvfile`, :mod:`.matfile` — CSV and MATLAB ``.mat``, read and write.
* :mod:`.units` — unit spellings and conversion to catalog units.
* :mod:`.mapping` — lab channel name -> catalog name mapping files.
* :mod:`.resample` — rate snapping and rational polyphase resampling.
* :mod:`.importer` — ``read_any`` / ``read_files`` / ``merge`` / ``export`` by extension;
  ``import_mapped`` (lab files -> catalog channels, as ``coach-rig import``).
* :mod:`.atomic` — atomic file output used by every writer.
"""
