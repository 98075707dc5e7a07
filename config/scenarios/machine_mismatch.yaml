# The reference scenario (thesis Table 3.2 with the raw limits) on a machine that is not the
# model (docs/machine_and_identification.md): the allocators are designed on `plant:` (Table
# 2.1), the simulator runs `machine:` — a table 20 % heavier, a nut 25 % softer, damping
# doubled, a further resonance at 487 Hz (thesis Fig. 2.3), 10 N Coulomb friction on the rotary
# side and a 1.5 kHz current loop on each motor.
base: thesis_table_3_2.yaml
description: reference scenario on a machine that differs from the model
machine:
  m2_kg: 55.56
  k_N_per_um: 2.3602
  b1_kg_per_s: 89.6
  b2_kg_per_s: 166.6
  c_kg_per_s: 11554.4
  modes:
    - {frequency_hz: 487.0, damping_ratio: 0.02}
  coulomb_N: 10.0
  current_loop_hz: 1500.0
