# Reference scenario at a CANopen cycle rate (2 kHz). Everything not given here comes from
# thesis_table_3_2.yaml (base:). Only the rate, the nominal PID and H0's cutoff differ.
#
# PID: the Table 3.1 PID is stable at 2 kHz (PM 40.9 deg) but not with the extra sample of
#   delay of a real drive. Selected with python -m hfd_control.cia402.pid_design --select (ZOH
#   plant, Tustin PID) on the loop the drives make (one sample of computation delay): f_c 70 Hz,
#   r 0.5; high crossover 94 Hz, with the drive's delay PM 48.4 deg, upper GM 9.8 dB,
#   min|1+L| 0.33; with a late command on top PM 31.5 deg, GM 5.4 dB; without delay PM 65.3 deg,
#   GM 18.2 dB. (Until issue 17: f_c 150 Hz, r 0.15, 6.20e6 / 4.36e4, PM 64.9 / 35.5 / 6.2 deg
#   at +0 / +1 / +2.)
# H0: scan of PB P_total [W] at 2 kHz with this PID (offline, --allocator pb --no-raw-limit):
#   30 Hz 10.63, 40 Hz 6.746, 50 Hz 4.854, 60 Hz 3.902, 70 Hz 3.532, 75 Hz 3.531, 80 Hz 3.686,
#   90 Hz 4.808, 100 Hz 8.381 -> 75 Hz, unchanged (70 Hz within 0.001 W; with the default raw
#   limit 444/1000 N 50 Hz 4.843 is lowest, 75 Hz 9.748). (Until issue 17, with the f_c 150 Hz
#   PID: 30 Hz 12.45, 40 Hz 7.95, 50 Hz 5.73, 60 Hz 4.58, 75 Hz 4.04, 100 Hz 9.51 -> 75 Hz.)
# Run: python -m hfd_sim.run --scenario config/scenarios/cia402_2khz.yaml
#      python -m hfd_sim.run --backend ros --plant cia402 --rate 2000
base: thesis_table_3_2.yaml
description: Table 3.2 scenario at 2 kHz with the cia402 2 kHz PID preset, 50 mm stroke, seed 0

rate_hz: 2000.0         # CANopen SYNC cycle rate (CiA 402 cyclic synchronous torque)

controller:             # nominal PID on u2 (eq. 3.38), 2 kHz preset (not Table 3.1)
  kp_N_per_m: 4.48e+6
  ki_N_per_m_s: 4.48e+6
  kd_N_s_per_m: 2.04e+4
  tf_s: 3.79e-4

allocator:
  optimal:
    controller_fit_delay_s: 0.005 # a controller fit applies 5 ms after its start: a switching
                        # fit costs ~3 ms of CPU at 1 kHz on the worker thread, off the
                        # hardware cycle (docs/optimal_allocator_agnostic.md)
  pb:
    h0_cutoff_hz: 75.0
