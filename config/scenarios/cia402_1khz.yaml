# Reference scenario at a CANopen cycle rate (1 kHz): thesis §3.4.2-3.4.3 with a nominal PID
# retuned for 1 kHz (the Table 3.1 PID is unstable at 1 kHz and has one extra sample of delay
# too few at 2 kHz). Same structure as thesis_table_3_2.yaml; only description, rate_hz and
# controller differ. Design and margins: hfd_control/cia402/pid_design.py
#   (python -m hfd_control.cia402.pid_design), ZOH plant, Tustin PID:
#   high crossover 84 Hz: PM 61.7 deg, upper GM 13.6 dB, min|1+L| 0.32; with one extra sample
#   of delay (a real drive) PM 31.3 deg, GM 5.1 dB.
# Run: python -m hfd_sim.run --scenario config/scenarios/cia402_1khz.yaml
#      python -m hfd_sim.run --backend ros --plant cia402 --rate 1000
# Units are in the key names. Floats are written as floats. Every field is optional; a missing
# field takes the default shown here. `python -m hfd_sim.run --scenario FILE` runs another file.
description: Table 3.2 scenario at 1 kHz with the cia402 1 kHz PID preset, 50 mm stroke, seed 0

rate_hz: 1000.0         # CANopen SYNC cycle rate (CiA 402 cyclic synchronous torque)
seed: 0                 # seed of the disturbance noise generator (integer >= 0)
duration_s: null        # run length; null = end of the move (5.62 s for these limits)

plant:                  # two-mass model, thesis Table 2.1 (all > 0)
  m1_kg: 616.2          # rotating-side equivalent mass
  m2_kg: 46.3           # table mass
  b1_kg_per_s: 44.8     # viscous damping at m1
  b2_kg_per_s: 83.3     # viscous damping at m2
  c_kg_per_s: 5777.2    # damping of the screw-nut connection
  k_N_per_um: 3.1469    # stiffness of the connection

motors:                 # motor constants, thesis §2.3.2 (> 0); R = diag(Km1^-2, Km2^-2)
  Km1_N_per_sqrtW: 380.8   # screw drive (rotary motor, converted with 2*pi/lead)
  Km2_N_per_sqrtW: 21.0    # linear motor

trajectory:             # rest-to-rest snap-limited move (Table 3.1). The window lengths
                        # D/v, v/a, a/j, j/s must decrease.
  stroke_mm: 50.0       # Table 3.1 prints 5 mm, which cannot cruise from 1 s to 4.5 s (SPEC §3)
  velocity_mm_s: 10.0
  acceleration_mm_s2: 20.0
  jerk_mm_s3: 200.0
  snap_mm_s4: 10000.0
  start_s: 0.0

disturbance:            # eq. (3.35)-(3.36), on the table, only inside [t_on_s, t_off_s]
  dc_N: -100.0
  harmonics:            # list of cosines a*cos(2*pi*f*t + phase)
    - {amplitude_N: 100.0, frequency_hz: 10.0, phase_rad: 0.0}
  noise_sigma_N: 100.0  # white noise per sample (>= 0), filtered by H_d = wd/(s + wd)
  noise_cutoff_hz: 30.0 # wd / (2*pi)
  t_on_s: 1.0
  t_off_s: 4.5

controller:             # nominal PID on u2 (eq. 3.38), 1 kHz preset (not Table 3.1), Tustin;
                        # rigid-body feedforward eq. (3.37)
  kp_N_per_m: 3.30e+6
  ki_N_per_m_s: 3.30e+6
  kd_N_s_per_m: 1.75e+4
  tf_s: 4.4e-4

allocator:
  kind: pb              # none | smb | pb   (python -m hfd_sim.run --allocator overrides)
  smb:
    kz: 1000.0          # Zaccarian's K_z (eq. 1.15), B_perp = [1, -1]/sqrt(2)
  pb:                   # proxy-based allocator, §3.4.2.2
    hv_order: 3         # D_d: Butterworth order of H_v = D_ol/D_d (eq. 3.39)
    hv_cutoff_hz: 16.0  # allocator bandwidth
    omega0_hz: 10.0     # W_d resonance (eq. 3.41)
    zeta: 0.01
    epsilon_rad_s: 1.0e-5
    k_al: null          # FB gain; null = K_crit / gain_margin from the roots of theta(s)
    gain_margin: 2.0    # > 1; 2.0 = 6 dB below the gain where theta(s) becomes unstable
    h0_order: 6         # H0 of eq. (3.43), Butterworth; >= hv_order + 2
    h0_cutoff_hz: 100.0 # not given in the thesis; see README "Design choices"
    use_ff: true
    use_fb: true
    anti_windup: true   # model-recovery anti-windup of H_fb when v is bounded

saturation:             # constraint handler (§3.3.3), PB only
  force_limit_N: null   # symmetric bound on |u1| and |u2|; null = none (--force-limit overrides)
  lowpass_hz: 16.0      # bounds act on the forces low-passed at this cutoff (> 0)
  horizon_s: 0.005      # prediction horizon of the bound (> 0); also checked at 4x and at DC
