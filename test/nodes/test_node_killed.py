"""A node killed mid-run stops the simulator with a clear error instead of hanging."""
import re
import shutil
import signal

import pytest

from hfd_sim.graph import SimulationError, run_processes
from node_helpers import short_scenario


def test_killed_controller_stops_the_plant_with_a_clear_error(ros):
    # 2 s simulated take far longer than the kill; step_timeout_s = 1 s bounds the wait
    sc = short_scenario('none', 2.0)

    def kill_controller(procs):
        procs['controller'].send_signal(signal.SIGKILL)

    with pytest.raises(SimulationError) as err:
        run_processes(sc, domain_id=ros.domain_id, timeout_s=120.0,
                      plant_overrides={'step_timeout_s': 1.0}, on_started=kill_controller)
    text = str(err.value)
    # plant_sim's own error names the missing topic and where it comes from
    assert 'plant_sim exited with code 1' in text
    assert 'no /hfd/force_cmd stamped' in text and 'within 1.0 s' in text
    assert 'nominal_force (controller)' in text
    assert 'node controller exited with code -9' in text
    logs = re.search(r'\(logs in (\S+)\)', text)   # kept for a failed run; not needed here
    assert logs
    shutil.rmtree(logs.group(1), ignore_errors=True)
