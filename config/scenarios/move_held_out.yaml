# Held-out move (allocator.optimal.plan, docs/allocator_node.md): another stroke, velocity and
# limits than the reference scenario's, starting at 0.3 s and ending at 4.14 s, the reference
# cut unchanged (1 .. 4.5 s). It stands for a trajectory generator that is not ours: an
# allocator that previews the reference scenario's move instead is measured against it in
# test/bench/bench_plan_source.py.
# Run: python -m hfd_sim.run --scenario config/scenarios/move_held_out.yaml --allocator optimal --plan hold
base: thesis_table_3_2.yaml
description: held-out move, 40 mm at 12 mm/s from 0.3 s, reference cut, 5 s

duration_s: 5.0

trajectory:
  stroke_mm: 40.0
  velocity_mm_s: 12.0
  acceleration_mm_s2: 30.0
  jerk_mm_s3: 400.0
  snap_mm_s4: 15000.0
  start_s: 0.3
