# CANopen CiA 402 drive units and limits of the hybrid feed drive (read by
# hfd_control.cia402.units.load_config and by the cia402_driver node, parameter `units_file`).
#
# Bus side, CiA 402 units:  0x6071 target torque / 0x6077 torque actual  [per mille of 0x6076]
#                           0x6064 position actual [encoder counts], 0x606C velocity [counts/s]
# Our side, SI units:       /hfd/force_cmd effort [N], /hfd/joint_states position [m] and
#                           velocity [m/s]
#
# Conversions (hfd_control/cia402/units.py):
#   screw drive  (rotary):  u1 [N] = T [N m] * 2*pi / lead,  z1 [m] = counts * lead / counts/rev
#   linear motor (linear):  u2 [N] = F [N],                  z2 [m] = counts * resolution_m
#   1 per mille of 0x6071 = rated/1000, i.e. the force quantum of each drive:
#     screw drive  2.7 N m / 1000 * 2*pi / 0.005 m = 3.393 N
#     linear motor 120 N / 1000                    = 0.120 N
#
# Values marked (thesis) are from Duan, §2.3.1; values marked (EXAMPLE) must be replaced with the
# data of YOUR motors and amplifiers before a real drive is enabled (check 0x6076 on the drive:
# the driver reads it at start-up and refuses to run when it differs from `rated_*` here).
# Floats are written with a decimal point (YAML 1.1 reads 5e-3 as a string).

bus:
  interface: virtual        # python-can interface: socketcan | pcan | kvaser | ixxat | virtual
  channel: hfd_can0         # socketcan: can0; pcan: PCAN_USBBUS1; virtual: any name
  bitrate: 1000000          # [bit/s] (ignored by socketcan: set with `ip link`)
  eds_file: ''              # '' = built-in CiA 402 dictionary; else the drive's EDS file
  sdo_timeout_s: 0.5        # [s] per SDO transfer at start-up
  tpdo_timeout_s: 0.05      # [s] wall time to wait for all TPDOs after a SYNC
  heartbeat_ms: 0           # drive producer heartbeat 0x1017 [ms]; 0 = off
  # master-loss watchdog (docs/real_drives.md): the master sends its heartbeat (0x700 + id)
  # every master_heartbeat_ms; each drive consumes it (0x1016) and, when none came for
  # consumer_heartbeat_ms, reacts as 0x6007 says (3 = quick stop: torque 0)
  master_node_id: 127
  master_heartbeat_ms: 10   # [ms]; 0 = no watchdog (the drive keeps its last torque!)
  consumer_heartbeat_ms: 25 # [ms] > master_heartbeat_ms; torque 0 <= 25 ms + 1 cycle after
  abort_connection_option: 3  # 0x6007: 0 none, 1 fault, 2 disable voltage, 3 quick stop

axes:
  screw_drive:              # u1, z1: Kollmorgen AKM33H on the Roh'lix traction screw (thesis)
    node_id: 1              # CANopen node id (EXAMPLE: set on the amplifier)
    kind: rotary
    rated_torque_Nm: 2.7    # [N m] motor rated torque = 0x6076 / 1000 (EXAMPLE)
    lead_m: 0.005           # [m/rev] screw lead l = 5 mm (thesis)
    counts_per_rev: 40000   # [counts/rev] 157 µrad resolution = 2*pi/40000 (thesis)
    polarity: 1             # +1 or -1: sign so that +u1 and +counts move the table along +z
    force_limit_N: 444.0    # [N] Roh'lix nut thrust without slip (thesis); also sets 0x6072
  linear_motor:             # u2, z2: Kollmorgen IL18-100A3 air-core linear motor (thesis)
    node_id: 2              # CANopen node id (EXAMPLE)
    kind: linear
    rated_force_N: 120.0    # [N] motor rated force = 0x6076 / 1000 (EXAMPLE)
    resolution_m: 0.00000008  # [m/count] 0.08 µm table-mounted linear encoder (thesis)
    polarity: 1
    force_limit_N: 400.0    # [N] (EXAMPLE: below the motor's peak force); also sets 0x6072

safety:
  watchdog_cycles: 5        # cycles without a valid /hfd/force_cmd -> zero torque, latched fault
  following_error_m: 0.0002 # [m] |y_d - z2| above 200 µm -> quick stop, latched fault
  reject_factor: 1.5        # |u| above 1.5 x force_limit_N -> command rejected, latched fault
  max_missed_tpdo: 3        # consecutive cycles without drive feedback -> latched fault

cycle:                      # free-running cycle (lockstep: false): fault policy, diagnostics
  # off by default (0): on this shared 2-core machine the Python chain is late in bursts;
  # on a machine that holds its period set e.g. 10 and 5 (docs/real_drives.md)
  max_consecutive_late: 0   # cycles in a row that found the previous sample's command missing
                            # -> CYCLE_TIMING fault (torque 0, quick stop); 0 = off
  max_consecutive_missed: 0 # periods in a row in which no cycle ran -> CYCLE_TIMING; 0 = off
  # cycle: chain (read -> update -> write): RPDOs + SYNC go out this fraction of the period
  # after the cycle's deadline (the drives sample at the SYNC: a SYNC that moves with the
  # chain's execution time moves the sampling instant); 0.0 = right after the chain
  sync_phase: 0.5
  # /diagnostics levels (per cent of the period), as controller_manager's thresholds
  periodicity_mean_error_warn_pct: 5.0
  periodicity_mean_error_error_pct: 10.0
  periodicity_std_warn_pct: 10.0
  periodicity_std_error_pct: 25.0
  execution_time_mean_warn_pct: 50.0
  execution_time_mean_error_pct: 80.0
