"""The CiA 402 stack (master, supervisor, cycle, the driver node's run and settings, simulated
drives and their process, the loopback bus) imports with rclpy unavailable."""
import subprocess
import sys


def test_cia402_imports_without_rclpy():
    code = ('import sys; sys.modules["rclpy"] = None\n'
            'import hfd_control.cia402.driver, hfd_control.cia402.sim_drive\n'
            'import hfd_control.cia402.safety, hfd_control.cia402.units\n'
            'import hfd_control.cia402.cycle, hfd_control.cia402.sim_drives\n'
            'import hfd_control.cia402.udp_bus, hfd_control.cia402.realtime\n'
            'import hfd_control.cia402.driver_run, hfd_control.cia402.driver_settings\n'
            'import hfd_control.cia402.virtual_drives\n'
            'loaded = {m for m in sys.modules if sys.modules[m] is not None}\n'
            'assert not any(m.split(".")[0] in ("rclpy", "rosidl_runtime_py") for m in loaded)\n')
    subprocess.run([sys.executable, '-c', code], check=True, timeout=60)
