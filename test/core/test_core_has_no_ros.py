"""STYLE §1: the control core imports with rclpy unavailable."""
import subprocess
import sys


def test_core_imports_without_rclpy():
    code = ('import sys; sys.modules["rclpy"] = None\n'
            'import hfd_control.core.simulation, hfd_control.core.metrics, hfd_control.design\n'
            'assert "rclpy" not in {m for m in sys.modules if sys.modules[m] is not None}\n')
    subprocess.run([sys.executable, '-c', code], check=True, timeout=60)
