"""The spindle-coupled virtual test rig, functional core without ROS.

* :mod:`~coach_rig_ros.rig.layout` — 10/11-channel actuator layouts from ``config/rig.yaml``.
* :mod:`~coach_rig_ros.rig.servo` — per-actuator servo dynamics (ZOH / bilinear), block-wise.
* :mod:`~coach_rig_ros.rig.limits` — stroke / velocity / acceleration limits with reports.
* :mod:`~coach_rig_ros.rig.control` — control modes and the PI force-pair controller.
* :mod:`~coach_rig_ros.rig.chain` — drive -> limits -> servo, block by block.
"""
