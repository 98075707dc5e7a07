# Held-out cut (issue 9): a low tooth-pass frequency with a high-frequency component near the
# upper end of the 0-300 Hz band, a positive static force, heavy low-frequency noise.
# Run: python -m hfd_sim.run --scenario config/scenarios/cut_tooth_pass.yaml
base: thesis_table_3_2.yaml
description: held-out cut, DC +50 N + 23 Hz and 290 Hz, 150 N noise to 15 Hz

disturbance:
  dc_N: 50.0
  harmonics:
    - {amplitude_N: 60.0, frequency_hz: 23.0, phase_rad: 0.0}
    - {amplitude_N: 30.0, frequency_hz: 290.0, phase_rad: 0.5}
  noise_sigma_N: 150.0
  noise_cutoff_hz: 15.0
  t_on_s: 1.5
  t_off_s: 5.0
