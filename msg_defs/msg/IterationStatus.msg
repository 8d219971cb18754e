# Status of a drive-signal iteration run, published once per iteration and on phase changes.
std_msgs/Header header
string run_id
# identification | iterating | converged | stopped | failed | idle
string phase
# Completed iterations (0 after system identification).
uint32 iteration
uint32 max_iterations
# Overall progress 0..1.
float64 progress
# Per response channel (same order as channels):
string[] channels
float64[] tddi
float64[] drel
float64[] rms_error
float64 mean_tddi
float64 max_tddi
float64 mean_drel
# Iteration gain alpha currently in use.
float64 gain
bool converged
string message
