"""CANopen CiA 402 hardware driver for the HFD's two drives, and simulated drives (no ROS).

* :mod:`.od` object dictionary indices; :mod:`.state_machine` controlword/statusword automaton;
* :mod:`.units` SI ↔ drive units from ``config/cia402.yaml``; :mod:`.safety` the supervisor;
* :mod:`.master` canopen master (NMT, SDO, PDO, SYNC); :mod:`.driver` one cycle of the driver;
* :mod:`.sim_drive` two simulated CiA 402 slaves moving the two-mass plant;
* :mod:`.pid_design` nominal PID presets for 1 kHz / 2 kHz and their margins (python-control);
  :mod:`.quantisation` a-priori bounds of what drive units change in error and power.
"""
