# Correlation settings (thesis 2.10 and 3.5.2): 45 Hz evaluation band, Basquin slope 6 without
# knee, relative pseudo-damage target band 0.53-1.8, TDDI target 0.3.
correlation:
  conditioning: {remove_mean: true, lowpass_hz: 45.0, filter_order: 4, estimate_shift: true,
                 max_shift_s: 2.0}
  psd: {segment_s: 8.0, overlap: 0.5, window: hann}
  bands: [[0, 3], [3, 8], [8, 12], [12, 20], [20, 45]]
  beta: 6.0
  knee_range: null
  residue: half
  drel_band: [0.53, 1.8]
  tddi_target: 0.3
