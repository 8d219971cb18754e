# Correlation of a simulated run against a measured run (thesis 2.10).
std_msgs/Header header
string run_id
string[] channels
string[] units
# TDDI per channel, G = sqrt(sum((a-f)^2) / sum((a-mean(a))^2)), a measured, f simulated.
float64[] tddi
# Relative pseudo-damage Dsim/Dmeas per channel (Basquin slope beta, Miner sum).
float64[] drel
# Band labels, e.g. "0-3", "3-8" [Hz].
string[] bands
# Simulated/measured band-energy ratios, channels x bands, row-major.
float64[] band_ratio
float64 mean_tddi
float64 max_tddi
float64 mean_drel
# Channels with 0.53 <= Drel <= 1.8.
uint32 n_drel_in_band
# One-line diagnosis (what the simulation gets wrong), may be empty.
string diagnosis
# Directory of the written report files, may be empty.
string report_dir
# The full result as JSON (schema in coach_rig_ros/signals/correlation.py).
string json
