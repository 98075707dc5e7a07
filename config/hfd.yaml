# Parameters of the hfd_control nodes (ROS 2 Jazzy params file).
#   ros2 run hfd_control allocator --ros-args --params-file config/hfd.yaml
#   python -m hfd_sim.run --backend ros [--processes] reads this file too.
# Floats are written as floats (an integer against a double parameter is refused).
# Every node: the scenario it builds its core block from, stamp checks, diagnostics.
/**:
  ros__parameters:
    scenario_file: ''           # '' = share/hfd_control/config/scenarios/thesis_table_3_2.yaml
    allocator: pb               # none | smb | pb
    force_limit_N: 0.0          # [N] symmetric limit on u1, u2; 0.0 = the scenario's
    duration_s: 0.0             # [s] simulated duration; 0.0 = the whole move (5.62 s)
    lockstep: true              # false: free-running on the newest inputs (hardware)
    max_stamp_age_s: 0.01       # [s] older than the node's newest input -> dropped (stale)
    max_stamp_lead_s: 0.01      # [s] newer than the node's newest input -> dropped (future)
    diagnostics_period_s: 1.0   # [s] wall-clock period of /hfd/diagnostics
    reject_log_period_s: 1.0    # [s] at most one log line per topic and reason per period

trajectory:
  ros__parameters:
    trigger: clock              # clock (simulation) | joint_states (hardware)

plant_sim:
  ros__parameters:
    step_timeout_s: 5.0         # [s] wall time to wait for /hfd/force_cmd of a sample
    start_timeout_s: 60.0       # [s] wall time to wait for the whole graph
    settle_s: 0.3               # [s] the graph must be complete this long before sample 0
    extra_subscribers: 0        # recorders/probes on joint_states and force_cmd to wait for
    autostart: true

cia402_driver:                  # replaces plant_sim on real drives (README: Running on real drives)
  ros__parameters:
    units_file: ''              # '' = config/cia402.yaml (units, node ids, limits, bus)
    interface: ''               # python-can interface; '' = the units file's (socketcan, pcan)
    channel: ''                 # python-can channel; '' = the units file's (can0, PCAN_USBBUS1)
    step_timeout_s: 0.5         # [s] lock-step: cycle without a command after this (watchdog)
    stall_timeout_s: 5.0        # [s] lock-step: no valid command this long -> run fails
    start_timeout_s: 60.0       # [s] wall time to wait for the graph before enabling the drives
    settle_s: 0.3               # [s] the graph must be complete this long before enabling
    wait_for_graph: lockstep    # lockstep: every graph endpoint; own: force_cmd + joint_states
    extra_subscribers: 0        # recorders/probes on /hfd/joint_states to wait for
    autostart: true
