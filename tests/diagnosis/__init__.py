"""Tests of coach_rig_ros.diagnosis."""
