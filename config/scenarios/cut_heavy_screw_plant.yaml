# Held-out cut (issue 9) on another plant: rotating mass +50 %, connection stiffness -40 %,
# connection damping +38 % (a longer, softer screw), with a 35 Hz harmonic near the new
# two-mass mode and a 7 Hz one. The allocators are designed from this plant model.
# Run: python -m hfd_sim.run --scenario config/scenarios/cut_heavy_screw_plant.yaml
base: thesis_table_3_2.yaml
description: held-out cut on a +50 % m1, -40 % k plant, DC -80 N + 7 Hz + 35 Hz, 80 N noise

plant:
  m1_kg: 924.3
  k_N_per_um: 1.888
  c_kg_per_s: 8000.0

disturbance:
  dc_N: -80.0
  harmonics:
    - {amplitude_N: 60.0, frequency_hz: 7.0, phase_rad: 0.0}
    - {amplitude_N: 30.0, frequency_hz: 35.0, phase_rad: 1.2}
  noise_sigma_N: 80.0
  noise_cutoff_hz: 40.0
  t_on_s: 1.0
  t_off_s: 4.8
