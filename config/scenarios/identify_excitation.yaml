# Identification run (docs/machine_and_identification.md): the reference move and cut in
# closed loop with the nominal controller (no allocator), and a known excitation on both
# motors added to its forces. Record it, then identify the two-mass model from the bag:
#
#   python -m hfd_sim.run --scenario config/scenarios/identify_excitation.yaml \
#       --backend ros --record bags/identify
#   python -m hfd_control.identify bags/identify --write identified.yaml --plot figs
#
# The excitation is regenerated from this file's `excitation:` (stored in the bag), so the
# estimator can use it as its instrument (S_zr S_ur^-1: unbiased under feedback).
# Add a `machine:` section (or `base:` this file from one that has it) to identify a machine
# that differs from the model.
base: thesis_table_3_2.yaml
description: closed-loop identification run, PRBS on both motors, cut running
duration_s: 22.0        # the move ends at 2.39 s; 19 s of excitation at rest after it: 22 Welch
                        # segments of 1.64 s (0.61 Hz resolution)

trajectory:             # a faster, longer move than the reference: the viscous forces b v it
  stroke_mm: 200.0      # carries (b2 v = 8 N at 100 mm/s) are what identifies b1, b2 against
  velocity_mm_s: 100.0  # the cut's noise; m1 a = 246 N on the screw drive (raw limit 444 N)
  acceleration_mm_s2: 400.0
  jerk_mm_s3: 4000.0
  snap_mm_s4: 100000.0

allocator:
  kind: none            # the nominal loop alone; raw limits still held

disturbance:            # the reference cut, running from 0 s to the end of the record
  t_on_s: 0.0
  t_off_s: 22.0

excitation:             # core.excitation: random binary signal, independent on the two motors
  amplitude_N: [150.0, 250.0]   # [screw drive, linear motor]; raw limits 444 N, 1000 N
  clock_samples: 4      # a bit lasts 0.4 ms: flat to ~1 kHz, first null at 2.5 kHz
  t_on_s: 3.0           # after the move: 200 mm of travel would swamp the µm responses
  t_off_s: 22.0
  seed: 7
