# Reference scenario: thesis §3.4.2-3.4.3, Table 3.2 (simulation).
# Units are in the key names. Floats are written as floats. Every field is optional; a missing
# field takes the default shown here. `python -m hfd_sim.run --scenario FILE` runs another file.
description: Thesis Table 3.2 simulation, 50 mm stroke, 10 kHz, seed 0

rate_hz: 10000.0        # simulation and control rate. The Table 3.1 PID needs ~10 kHz
                        # (unstable at 1 kHz; docs/design_basis.md §3). Range 10 .. 1e6.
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
  stroke_mm: 50.0       # Table 3.1 prints 5 mm, which cannot cruise from 1 s to 4.5 s (docs/design_basis.md §3)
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

controller:             # nominal PID on u2 (eq. 3.38, Table 3.1), Tustin; RB feedforward eq. (3.37)
  kp_N_per_m: 7.46e+6
  ki_N_per_m_s: 4.07e+6
  kd_N_s_per_m: 1.01e+5
  tf_s: 1.39e-4

allocator:
  kind: pb              # none | smb | pb | optimal   (python -m hfd_sim.run --allocator overrides)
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
  optimal:              # causal LQ-preview allocator (README "The optimal allocator"); nothing
                        # here describes a disturbance: the cut's structure is identified online
    epsilon: 1.0e-4     # LQ penalty on v^2 relative to r1 + r2 (> 0); costs < 0.5 % of the floor
    window_s: 0.4       # identification window of the measured cut force (> 0)
    reidentify_s: 0.05  # time between two identifications (> 0, <= window_s)
    reidentify_delay_s: 0.0  # an identification started at sample k takes effect at k + this/dt
                        # (>= 0, < reidentify_s; 0: within sample k); free-running (hardware) it
                        # is always computed off the sample path and applied >= 1 sample later
    max_harmonics: 8    # harmonics kept per identification (0 .. 32)
    peak_ratio: 30.0    # a harmonic stands this far above its spectral neighbourhood (> 1)
    max_frequency_hz: 500.0  # upper end of the harmonic search (also <= 0.4 * rate_hz)
    dc_drift: 1.0e-3    # DC random-walk variance per sample, relative to the residual's
    harmonic_drift_hz: 0.5   # amplitude/phase bandwidth allowed to each harmonic
    u0_tolerance_N: 1.0e-3   # |u0 received - u0 of the model| counted as a mismatch
    min_force_N: 1.0e-3 # a window whose |d| stays below this is not identified (before the cut)
    forecast: agnostic  # u0's future: agnostic = the controller identified from its data (any
                        # controller; docs/optimal_allocator_agnostic.md), model = the Table 3.1
                        # controller's model (controller: rb + pid only)
    controller_order: 3 # ARX order of the identified controller (1 .. 8)
    controller_memory_s: 1.0      # forgetting time of the controller identification (> 0)
    controller_reidentify_s: 0.05 # time between two controller batches (> 0); an early batch
                        # follows 3 samples of u0 off the model's prediction
    controller_fit_delay_s: 0.002 # a fit started at sample k takes effect at k + this/dt
                        # (>= 1 sample): computed off the sample path (a worker thread in
                        # the nodes), the same run offline and in the graph; 10 kHz runs
                        # lock-step only (the CiA 402 presets: 5 ms)
    plan: scenario      # the planned move it previews: scenario = trajectory: below, topic =
                        # the whole plan of /hfd/plan (latched; any trajectory generator), hold
                        # = none: r[k] of /hfd/reference extrapolated (docs/allocator_node.md)
    hold_order: 2       # plan hold: the reference ahead held (0), at constant velocity (1) or
                        # constant acceleration (2)

saturation:             # constraint handler (§3.3.3): pb and optimal; raw limits for every allocator
  force_limit_N: null   # symmetric bound on |u1| and |u2|; null = none (--force-limit overrides)
  lowpass_hz: 16.0      # bounds act on the forces low-passed at this cutoff (> 0)
  horizon_s: 0.040      # receding horizon of the correction (> 0)
  solve_period_s: 0.001 # time between two solves (> 0, <= horizon_s / 2; at least one sample)
  margin_N: 1.5         # bounds tightened by this much for the forecast error (>= 0)
  objective: bound      # bound: least heat of the correction; energy: of the whole low-passed force
  calibration_seed_offset: 1000  # forecast fitted on an unconstrained run with seed + this (!= 0)
  raw_limit_N: [444.0, 1000.0]   # hard raw |u1|, |u2| [screw_drive, linear_motor]; null = the
                        # thesis conditions. 444 N: the Roh'lix nut (thesis §2.3.1); 1000 N for
                        # the linear motor is our assumption (no figure in the thesis)
