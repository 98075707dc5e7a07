# Held-out cut (issue 9) on another plant: table mass -50 % and its damping -50 %, a stiffer
# connection (+30 %), with a slow 4 Hz and a 45 Hz harmonic and low noise.
# Run: python -m hfd_sim.run --scenario config/scenarios/cut_light_table_plant.yaml
base: thesis_table_3_2.yaml
description: held-out cut on a -50 % m2, +30 % k plant, DC -60 N + 4 Hz + 45 Hz, 30 N noise

plant:
  m2_kg: 23.15
  b2_kg_per_s: 41.65
  k_N_per_um: 4.091

disturbance:
  dc_N: -60.0
  harmonics:
    - {amplitude_N: 50.0, frequency_hz: 4.0, phase_rad: 0.7}
    - {amplitude_N: 25.0, frequency_hz: 45.0, phase_rad: 0.0}
  noise_sigma_N: 30.0
  noise_cutoff_hz: 30.0
  t_on_s: 0.5
  t_off_s: 4.0
