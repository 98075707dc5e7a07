# Held-out cut (issue 9): a milling cut at spindle harmonics. Not used to design or tune the
# optimal allocator; its structure is found from the measured force while it runs.
# 3600 rpm spindle, one dominant tooth: 60 Hz and its 2nd and 3rd harmonics, a larger static
# force, less but wider-band noise, another window.
# Run: python -m hfd_sim.run --scenario config/scenarios/cut_spindle_harmonics.yaml
base: thesis_table_3_2.yaml
description: held-out cut, DC -150 N + 60/120/180 Hz spindle harmonics, 50 N noise to 80 Hz

disturbance:
  dc_N: -150.0
  harmonics:
    - {amplitude_N: 80.0, frequency_hz: 60.0, phase_rad: 0.3}
    - {amplitude_N: 40.0, frequency_hz: 120.0, phase_rad: 1.0}
    - {amplitude_N: 20.0, frequency_hz: 180.0, phase_rad: 2.0}
  noise_sigma_N: 50.0
  noise_cutoff_hz: 80.0
  t_on_s: 0.8
  t_off_s: 4.0
