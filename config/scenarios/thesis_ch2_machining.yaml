# Thesis §2.5.2 (Table 2.5): a 15 mm slot cut at 300 mm/min (5 mm/s), spindle 3600 rpm.
# The cutting force on the table is eq. (2.48), d2 = 200 + 200 sin(120 pi t) N, plus the reference
# scenario's filtered noise, during the whole move. FF: the thesis leaves it out of the machining
# tests (< 6 mJ at these limits); FB: the state feedback of §2.4.2 (gains designed at start-up,
# ~30 s, cached per process). `python -m hfd_sim.run --scenario THIS --controller ...` picks
# pid | full | ee_direct | ee_indirect. Every other field is the Table 3.2 file's.
base: thesis_table_3_2.yaml
description: Thesis Ch. 2 machining cut (Table 2.5, eq. 2.48), 10 kHz, seed 0

rate_hz: 10000.0
duration_s: null            # end of the move: 15/5 + 0.08 + 0.02 + 0.005 = 3.105 s

trajectory:                 # §2.5.2 kinematic limits
  stroke_mm: 15.0
  velocity_mm_s: 5.0
  acceleration_mm_s2: 62.5
  jerk_mm_s3: 3125.0
  snap_mm_s4: 625000.0
  start_s: 0.0

disturbance:                # eq. (2.48): 200 + 200 sin(120 pi t) = 200 + 200 cos(120 pi t - pi/2)
  dc_N: 200.0
  harmonics:
    - {amplitude_N: 200.0, frequency_hz: 60.0, phase_rad: -1.5707963267948966}
  noise_sigma_N: 100.0
  noise_cutoff_hz: 30.0
  t_on_s: 0.0
  t_off_s: 3.105

controller:
  feedforward: rb           # rb (eq. 2.46) | neo (eq. 2.26, with k_ff)
  k_ff: 1000.0              # NEO FF gain, >= K_ff,min = 30.25 (eq. 2.28)
  feedback: state           # pid (Table 3.1, eq. 3.38) | state (u_fb = K e, eq. 2.30-2.31)
  gains: ee_direct          # full | ee_direct | ee_indirect (python -m hfd_control.feedback)
  # K: [[...5 gains...], [...5 gains...]]   # a given K instead of the designed one

allocator:
  kind: none
