# Reference scenario at a CANopen cycle rate (1 kHz). Everything not given here comes from
# thesis_table_3_2.yaml (base:). Only the rate, the nominal PID and H0's cutoff differ.
#
# PID: the Table 3.1 PID is unstable sampled at 1 kHz (docs/design_basis.md §3). Selected with
#   python -m hfd_control.cia402.pid_design --select (ZOH plant, Tustin PID) on the loop the
#   drives make (one sample of computation delay): f_c 40 Hz, r 0.5; high crossover 65 Hz,
#   with the drive's delay PM 53.5 deg, upper GM 8.7 dB, min|1+L| 0.26; with a late command on
#   top PM 30.2 deg, GM 4.1 dB; without delay (lock-step simulation) PM 76.8 deg, GM 17.3 dB.
#   (Until issue 17: f_c 60 Hz, 3.30e6 / 1.75e4, PM 61.7 / 31.3 / 1.0 deg at +0 / +1 / +2.)
# H0: the 10 kHz cutoff (100 Hz) is 1/5 of Nyquist here; the ZOH feedforward then amplifies
#   instead of inverting. Scan of PB P_total [W] at 1 kHz with this PID (offline,
#   --allocator pb --no-raw-limit): 30 Hz 2.451, 40 Hz 1.775, 45 Hz 1.624, 50 Hz 1.566,
#   55 Hz 1.588, 60 Hz 1.681, 70 Hz 2.119, 75 Hz 2.554, 80 Hz 3.284, 90 Hz 6.698, 100 Hz 16.70
#   -> 50 Hz (with the default raw limit 444/1000 N: 45 Hz 1.589, 50 Hz 1.603, 60 Hz 3.318).
#   (Until issue 17, with the f_c 60 Hz PID: 30 Hz 7.66, 40 Hz 5.22, 50 Hz 4.16, 60 Hz 3.95,
#   75 Hz 5.72, 100 Hz 50.6 -> 60 Hz.)
# Run: python -m hfd_sim.run --scenario config/scenarios/cia402_1khz.yaml
#      python -m hfd_sim.run --backend ros --plant cia402 --rate 1000
base: thesis_table_3_2.yaml
description: Table 3.2 scenario at 1 kHz with the cia402 1 kHz PID preset, 50 mm stroke, seed 0

rate_hz: 1000.0         # CANopen SYNC cycle rate (CiA 402 cyclic synchronous torque)

controller:             # nominal PID on u2 (eq. 3.38), 1 kHz preset (not Table 3.1)
  kp_N_per_m: 1.46e+6
  ki_N_per_m_s: 1.46e+6
  kd_N_s_per_m: 1.16e+4
  tf_s: 6.63e-4

allocator:
  optimal:
    controller_fit_delay_s: 0.005 # a controller fit applies 5 ms after its start: a switching
                        # fit costs ~3 ms of CPU at 1 kHz on the worker thread, off the
                        # hardware cycle (docs/optimal_allocator_agnostic.md)
  pb:
    h0_cutoff_hz: 50.0     # scan in the header (60 Hz until 2026-12-18)
