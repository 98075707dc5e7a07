rosbag2_bagfile_information:
  version: 9
  storage_identifier: mcap
  duration:
    nanoseconds: 499900000
  starting_time:
    nanoseconds_since_epoch: 0
  message_count: 45000
  topics_with_message_count:
  - topic_metadata:
      name: /clock
      type: rosgraph_msgs/msg/Clock
      serialization_format: cdr
      offered_qos_profiles:
      - history: keep_all
        depth: 0
        reliability: reliable
        durability: volatile
        deadline:
          sec: 2147483647
          nsec: 4294967295
        lifespan:
          sec: 2147483647
          nsec: 4294967295
        liveliness: automatic
        liveliness_lease_duration:
          sec: 2147483647
          nsec: 4294967295
        avoid_ros_namespace_conventions: false
      type_description_hash: RIHS01_692f7a66e93a3c83e71765d033b60349ba68023a8c689a79e48078bcb5c58564
    message_count: 5000
  - topic_metadata:
      name: /hfd/joint_states
      type: sensor_msgs/msg/JointState
      serialization_format: cdr
      offered_qos_profiles:
      - history: keep_all
        depth: 0
        reliability: reliable
        durability: volatile
        deadline:
          sec: 2147483647
          nsec: 4294967295
        lifespan:
          sec: 2147483647
          nsec: 4294967295
        liveliness: automatic
        liveliness_lease_duration:
          sec: 2147483647
          nsec: 4294967295
        avoid_ros_namespace_conventions: false
      type_description_hash: RIHS01_a13ee3a330e346c9d87b5aa18d24e11690752bd33a0350f11c5882bc9179260e
    message_count: 5000
  - topic_metadata:
      name: /hfd/disturbance
      type: sensor_msgs/msg/JointState
      serialization_format: cdr
      offered_qos_profiles:
      - history: keep_all
        depth: 0
        reliability: reliable
        durability: volatile
        deadline:
          sec: 2147483647
          nsec: 4294967295
        lifespan:
          sec: 2147483647
          nsec: 4294967295
        liveliness: automatic
        liveliness_lease_duration:
          sec: 2147483647
          nsec: 4294967295
        avoid_ros_namespace_conventions: false
      type_description_hash: RIHS01_a13ee3a330e346c9d87b5aa18d24e11690752bd33a0350f11c5882bc9179260e
    message_count: 5000
  - topic_metadata:
      name: /hfd/reference
      type: sensor_msgs/msg/JointState
      serialization_format: cdr
      offered_qos_profiles:
      - history: keep_all
        depth: 0
        reliability: reliable
        durability: volatile
        deadline:
          sec: 2147483647
          nsec: 4294967295
        lifespan:
          sec: 2147483647
          nsec: 4294967295
        liveliness: automatic
        liveliness_lease_duration:
          sec: 2147483647
          nsec: 4294967295
        avoid_ros_namespace_conventions: false
      type_description_hash: RIHS01_a13ee3a330e346c9d87b5aa18d24e11690752bd33a0350f11c5882bc9179260e
    message_count: 5000
  - topic_metadata:
      name: /hfd/nominal_force
      type: sensor_msgs/msg/JointState
      serialization_format: cdr
      offered_qos_profiles:
      - history: keep_all
        depth: 0
        reliability: reliable
        durability: volatile
        deadline:
          sec: 2147483647
          nsec: 4294967295
        lifespan:
          sec: 2147483647
          nsec: 4294967295
        liveliness: automatic
        liveliness_lease_duration:
          sec: 2147483647
          nsec: 4294967295
        avoid_ros_namespace_conventions: false
      type_description_hash: RIHS01_a13ee3a330e346c9d87b5aa18d24e11690752bd33a0350f11c5882bc9179260e
    message_count: 5000
  - topic_metadata:
      name: /hfd/allocation
      type: sensor_msgs/msg/JointState
      serialization_format: cdr
      offered_qos_profiles:
      - history: keep_all
        depth: 0
        reliability: reliable
        durability: volatile
        deadline:
          sec: 2147483647
          nsec: 4294967295
        lifespan:
          sec: 2147483647
          nsec: 4294967295
        liveliness: automatic
        liveliness_lease_duration:
          sec: 2147483647
          nsec: 4294967295
        avoid_ros_namespace_conventions: false
      type_description_hash: RIHS01_a13ee3a330e346c9d87b5aa18d24e11690752bd33a0350f11c5882bc9179260e
    message_count: 5000
  - topic_metadata:
      name: /hfd/force_cmd
      type: sensor_msgs/msg/JointState
      serialization_format: cdr
      offered_qos_profiles:
      - history: keep_all
        depth: 0
        reliability: reliable
        durability: volatile
        deadline:
          sec: 2147483647
          nsec: 4294967295
        lifespan:
          sec: 2147483647
          nsec: 4294967295
        liveliness: automatic
        liveliness_lease_duration:
          sec: 2147483647
          nsec: 4294967295
        avoid_ros_namespace_conventions: false
      type_description_hash: RIHS01_a13ee3a330e346c9d87b5aa18d24e11690752bd33a0350f11c5882bc9179260e
    message_count: 5000
  - topic_metadata:
      name: /hfd/allocation_applied
      type: sensor_msgs/msg/JointState
      serialization_format: cdr
      offered_qos_profiles:
      - history: keep_all
        depth: 0
        reliability: reliable
        durability: volatile
        deadline:
          sec: 2147483647
          nsec: 4294967295
        lifespan:
          sec: 2147483647
          nsec: 4294967295
        liveliness: automatic
        liveliness_lease_duration:
          sec: 2147483647
          nsec: 4294967295
        avoid_ros_namespace_conventions: false
      type_description_hash: RIHS01_a13ee3a330e346c9d87b5aa18d24e11690752bd33a0350f11c5882bc9179260e
    message_count: 5000
  - topic_metadata:
      name: /hfd/proxy
      type: sensor_msgs/msg/JointState
      serialization_format: cdr
      offered_qos_profiles:
      - history: keep_all
        depth: 0
        reliability: reliable
        durability: volatile
        deadline:
          sec: 2147483647
          nsec: 4294967295
        lifespan:
          sec: 2147483647
          nsec: 4294967295
        liveliness: automatic
        liveliness_lease_duration:
          sec: 2147483647
          nsec: 4294967295
        avoid_ros_namespace_conventions: false
      type_description_hash: RIHS01_a13ee3a330e346c9d87b5aa18d24e11690752bd33a0350f11c5882bc9179260e
    message_count: 5000
  compression_format: ''
  compression_mode: ''
  relative_file_paths:
  - reference_0.mcap
  files:
  - path: reference_0.mcap
    starting_time:
      nanoseconds_since_epoch: 0
    duration:
      nanoseconds: 499900000
    message_count: 45000
  custom_data:
    hfd.scenario_yaml: "# Reference scenario: thesis \xA73.4.2-3.4.3, Table 3.2 (simulation).\n\
      # Units are in the key names. Floats are written as floats. Every field is optional;\
      \ a missing\n# field takes the default shown here. `python -m hfd_sim.run --scenario\
      \ FILE` runs another file.\ndescription: Thesis Table 3.2 simulation, 50 mm\
      \ stroke, 10 kHz, seed 0\n\nrate_hz: 10000.0        # simulation and control\
      \ rate. The Table 3.1 PID needs ~10 kHz\n                        # (unstable\
      \ at 1 kHz; SPEC \xA73). Range 10 .. 1e6.\nseed: 0                 # seed of\
      \ the disturbance noise generator (integer >= 0)\nduration_s: null        #\
      \ run length; null = end of the move (5.62 s for these limits)\n\nplant:   \
      \               # two-mass model, thesis Table 2.1 (all > 0)\n  m1_kg: 616.2\
      \          # rotating-side equivalent mass\n  m2_kg: 46.3           # table\
      \ mass\n  b1_kg_per_s: 44.8     # viscous damping at m1\n  b2_kg_per_s: 83.3\
      \     # viscous damping at m2\n  c_kg_per_s: 5777.2    # damping of the screw-nut\
      \ connection\n  k_N_per_um: 3.1469    # stiffness of the connection\n\nmotors:\
      \                 # motor constants, thesis \xA72.3.2 (> 0); R = diag(Km1^-2,\
      \ Km2^-2)\n  Km1_N_per_sqrtW: 380.8   # screw drive (rotary motor, converted\
      \ with 2*pi/lead)\n  Km2_N_per_sqrtW: 21.0    # linear motor\n\ntrajectory:\
      \             # rest-to-rest snap-limited move (Table 3.1). The window lengths\n\
      \                        # D/v, v/a, a/j, j/s must decrease.\n  stroke_mm: 50.0\
      \       # Table 3.1 prints 5 mm, which cannot cruise from 1 s to 4.5 s (SPEC\
      \ \xA73)\n  velocity_mm_s: 10.0\n  acceleration_mm_s2: 20.0\n  jerk_mm_s3: 200.0\n\
      \  snap_mm_s4: 10000.0\n  start_s: 0.0\n\ndisturbance:            # eq. (3.35)-(3.36),\
      \ on the table, only inside [t_on_s, t_off_s]\n  dc_N: -100.0\n  harmonics:\
      \            # list of cosines a*cos(2*pi*f*t + phase)\n    - {amplitude_N:\
      \ 100.0, frequency_hz: 10.0, phase_rad: 0.0}\n  noise_sigma_N: 100.0  # white\
      \ noise per sample (>= 0), filtered by H_d = wd/(s + wd)\n  noise_cutoff_hz:\
      \ 30.0 # wd / (2*pi)\n  t_on_s: 1.0\n  t_off_s: 4.5\n\ncontroller:         \
      \    # nominal PID on u2 (eq. 3.38, Table 3.1), Tustin; RB feedforward eq. (3.37)\n\
      \  kp_N_per_m: 7.46e+6\n  ki_N_per_m_s: 4.07e+6\n  kd_N_s_per_m: 1.01e+5\n \
      \ tf_s: 1.39e-4\n\nallocator:\n  kind: pb              # none | smb | pb | optimal\
      \   (python -m hfd_sim.run --allocator overrides)\n  smb:\n    kz: 1000.0  \
      \        # Zaccarian's K_z (eq. 1.15), B_perp = [1, -1]/sqrt(2)\n  pb:     \
      \              # proxy-based allocator, \xA73.4.2.2\n    hv_order: 3       \
      \  # D_d: Butterworth order of H_v = D_ol/D_d (eq. 3.39)\n    hv_cutoff_hz:\
      \ 16.0  # allocator bandwidth\n    omega0_hz: 10.0     # W_d resonance (eq.\
      \ 3.41)\n    zeta: 0.01\n    epsilon_rad_s: 1.0e-5\n    k_al: null         \
      \ # FB gain; null = K_crit / gain_margin from the roots of theta(s)\n    gain_margin:\
      \ 2.0    # > 1; 2.0 = 6 dB below the gain where theta(s) becomes unstable\n\
      \    h0_order: 6         # H0 of eq. (3.43), Butterworth; >= hv_order + 2\n\
      \    h0_cutoff_hz: 100.0 # not given in the thesis; see README \"Design choices\"\
      \n    use_ff: true\n    use_fb: true\n    anti_windup: true   # model-recovery\
      \ anti-windup of H_fb when v is bounded\n  optimal:              # causal LQ-preview\
      \ allocator (README \"The optimal allocator\"); nothing\n                  \
      \      # here describes a disturbance: the cut's structure is identified online\n\
      \    epsilon: 1.0e-4     # LQ penalty on v^2 relative to r1 + r2 (> 0); costs\
      \ < 0.5 % of the floor\n    window_s: 0.4       # identification window of the\
      \ measured cut force (> 0)\n    reidentify_s: 0.05  # time between two identifications\
      \ (> 0, <= window_s)\n    max_harmonics: 8    # harmonics kept per identification\
      \ (0 .. 32)\n    peak_ratio: 30.0    # a harmonic stands this far above its\
      \ spectral neighbourhood (> 1)\n    max_frequency_hz: 500.0  # upper end of\
      \ the harmonic search (also <= 0.4 * rate_hz)\n    dc_drift: 1.0e-3    # DC\
      \ random-walk variance per sample, relative to the residual's\n    harmonic_drift_hz:\
      \ 0.5   # amplitude/phase bandwidth allowed to each harmonic\n    u0_tolerance_N:\
      \ 1.0e-3   # |u0 received - u0 of the model| counted as a mismatch\n    min_force_N:\
      \ 1.0e-3 # a window whose |d| stays below this is not identified (before the\
      \ cut)\n\nsaturation:             # constraint handler (\xA73.3.3): pb and optimal;\
      \ raw limits for every allocator\n  force_limit_N: null   # symmetric bound\
      \ on |u1| and |u2|; null = none (--force-limit overrides)\n  lowpass_hz: 16.0\
      \      # bounds act on the forces low-passed at this cutoff (> 0)\n  horizon_s:\
      \ 0.040      # receding horizon of the correction (> 0)\n  solve_period_s: 0.001\
      \ # time between two solves (> 0, <= horizon_s / 2; at least one sample)\n \
      \ margin_N: 1.5         # bounds tightened by this much for the forecast error\
      \ (>= 0)\n  objective: bound      # bound: least heat of the correction; energy:\
      \ of the whole low-passed force\n  calibration_seed_offset: 1000  # forecast\
      \ fitted on an unconstrained run with seed + this (!= 0)\n  raw_limit_N: [444.0,\
      \ 1000.0]   # hard raw |u1|, |u2| [screw_drive, linear_motor]; null = the\n\
      \                        # thesis conditions. 444 N: the Roh'lix nut (thesis\
      \ \xA72.3.1); 1000 N for\n                        # the linear motor is our\
      \ assumption (no figure in the thesis)\n"
    hfd.scenario_source: /work/main/config/scenarios/thesis_table_3_2.yaml
    hfd.allocator: pb
    hfd.force_limit_N: ''
    hfd.duration_s: '0.5'
    hfd.rate_hz: '10000.0'
    hfd.seed: '0'
    hfd.raw_limit_N: 444.0,1000.0
    hfd.n_steps: '5000'
    hfd.scenario_repr: Scenario(rate_hz=10000.0, seed=0, duration_s=0.5, allocator='pb',
      plant=PlantParams(m1=616.2, m2=46.3, b1=44.8, b2=83.3, c=5777.2, k=3146900.0),
      motors=MotorParams(Km1=380.8, Km2=21.0), trajectory=TrajectoryLimits(stroke=0.05,
      velocity=0.01, acceleration=0.02, jerk=0.2, snap=10.0, start=0.0), disturbance=DisturbanceConfig(dc=-100.0,
      harmonics=(Harmonic(amplitude=100.0, frequency=10.0, phase=0.0),), noise_sigma=100.0,
      noise_cutoff=30.0, t_on=1.0, t_off=4.5), controller=PidGains(kp=7460000.0, ki=4070000.0,
      kd=101000.0, tf=0.000139), smb=SmbDesign(kz=1000.0), pb=PbDesign(hv_order=3,
      hv_cutoff_hz=16.0, omega0_hz=10.0, zeta=0.01, epsilon=1e-05, k_al=None, gain_margin=2.0,
      h0_order=6, h0_cutoff_hz=100.0, use_ff=True, use_fb=True, anti_windup=True),
      saturation=SaturationConfig(force_limit=None, lowpass_hz=16.0, horizon_s=0.04,
      solve_period_s=0.001, margin=1.5, objective='bound', calibration_seed_offset=1000,
      raw_limit=(444.0, 1000.0)), source='/work/main/config/scenarios/thesis_table_3_2.yaml')
    hfd.controller: pid
    hfd.origin: offline
    hfd.infeasible_samples: '0'
    hfd.raw_governed_samples: '0'
    hfd.raw_infeasible_samples: '0'
    hfd.raw_clamped_samples: '0'
    hfd.raw_clamp_max_N: '0.0'
    hfd.audit: '{"/clock": {"lost": 0, "published": 5000, "writers": 1, "written":
      5000}, "/hfd/allocation": {"lost": 0, "published": 5000, "writers": 1, "written":
      5000}, "/hfd/allocation_applied": {"lost": 0, "published": 5000, "writers":
      1, "written": 5000}, "/hfd/disturbance": {"lost": 0, "published": 5000, "writers":
      1, "written": 5000}, "/hfd/force_cmd": {"lost": 0, "published": 5000, "writers":
      1, "written": 5000}, "/hfd/joint_states": {"lost": 0, "published": 5000, "writers":
      1, "written": 5000}, "/hfd/nominal_force": {"lost": 0, "published": 5000, "writers":
      1, "written": 5000}, "/hfd/proxy": {"lost": 0, "published": 5000, "writers":
      1, "written": 5000}, "/hfd/reference": {"lost": 0, "published": 5000, "writers":
      1, "written": 5000}}'
  ros_distro: jazzy
