# Reference scenario at a CANopen cycle rate (2 kHz). Everything not given here comes from
# thesis_table_3_2.yaml (base:). Only the rate, the nominal PID and H0's cutoff differ.
#
# PID: the Table 3.1 PID is stable at 2 kHz (PM 40.9 deg) but not with the extra sample of
#   delay of a real drive. Retuned with python -m hfd_control.cia402.pid_design (ZOH plant,
#   Tustin PID): high crossover 163 Hz, PM 64.9 deg, upper GM 12.4 dB, min|1+L| 0.58; with one
#   extra sample of delay PM 35.5 deg, GM 4.8 dB.
# H0: scan of PB P_total [W] at 2 kHz: 30 Hz 12.45, 40 Hz 7.95, 50 Hz 5.73, 60 Hz 4.58,
#   75 Hz 4.04, 100 Hz 9.51 -> 75 Hz.
# Run: python -m hfd_sim.run --scenario config/scenarios/cia402_2khz.yaml
#      python -m hfd_sim.run --backend ros --plant cia402 --rate 2000
base: thesis_table_3_2.yaml
description: Table 3.2 scenario at 2 kHz with the cia402 2 kHz PID preset, 50 mm stroke, seed 0

rate_hz: 2000.0         # CANopen SYNC cycle rate (CiA 402 cyclic synchronous torque)

controller:             # nominal PID on u2 (eq. 3.38), 2 kHz preset (not Table 3.1)
  kp_N_per_m: 6.20e+6
  ki_N_per_m_s: 6.20e+6
  kd_N_s_per_m: 4.36e+4
  tf_s: 1.77e-4

allocator:
  optimal:
    controller_fit_delay_s: 0.005 # a controller fit applies 5 ms after its start: a switching
                        # fit costs ~3 ms of CPU at 1 kHz on the worker thread, off the
                        # hardware cycle (docs/optimal_allocator_agnostic.md)
  pb:
    h0_cutoff_hz: 75.0
