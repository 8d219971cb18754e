# One block of multichannel samples (drive signals, spindle motion, sensor streams).
# header.stamp is the time of the first sample in the block.
# data holds `samples` x len(names) float64 values, row-major (sample-major):
#   data[s * len(names) + c] is sample s of channel c.
# Units are the channel catalog's units (g, mm, N, um/m, m, ...).
std_msgs/Header header
# Identifies one run (one replay, one iteration, one DOE experiment).
string run_id
# Block counter, 0 for the first block of a run, +1 per block. Receivers fail loudly on a gap.
uint64 seq
# Index of the block's first sample within the run.
uint64 first_sample
# Sampling rate [Hz].
float64 sample_rate
string[] names
string[] units
uint32 samples
float64[] data
# True on the last block of a run.
bool end_of_run
