"""Hardware driver node for the HFD's two CANopen CiA 402 drives: a drop-in for ``plant_sim``.

Topic contract of ``plant_sim`` (docs/design_basis.md §4): publishes ``/clock`` and
``/hfd/joint_states`` of sample k (k = SYNC cycles since both drives were enabled;
``cycle: chain``: periods, a missed one counts; stamp k·dt), applies ``/hfd/force_cmd``;
also reads ``/hfd/reference`` for the following-error check. Safety
(:mod:`hfd_control.cia402.safety`): command watchdog, force limits, NaN/out-of-range rejection,
following-error limit, drive fault bit, e-stop — each latches a fault that only ``/hfd/reset``
clears. State and fault reasons on ``/hfd/diagnostics`` (ERROR level while faulted).

* ``lockstep: true`` (simulation): the cycle of sample k runs when ``/hfd/force_cmd`` stamped k
  arrives, or after ``step_timeout_s`` without it (then the watchdog counts the missing command).
* ``lockstep: false`` (hardware): the cycle thread of :class:`~hfd_control.cia402.cycle.
  HardwareCycle` runs the cycle at the scenario rate (absolute CLOCK_MONOTONIC deadlines) with
  the newest valid command (docs/design_basis.md §4: the hardware driver does not wait); the
  bus exchange blocks that thread only. Its timing (periodicity, execution time, overruns,
  missed cycles, late commands) goes to ``/diagnostics`` every second with OK/WARN/ERROR
  levels, and its policy latches ``CYCLE_TIMING`` after N late or missed cycles in a row
  (``cycle`` section of the units file). Real-time settings (``rt_*`` parameters) are tried,
  logged, never required.
  ``cycle: timer`` runs it on a steady-clock timer of the executor instead (the cycle then
  waits for the executor's other callbacks; no cycle diagnostics or policy).

``simulate_drives: true`` starts :class:`~hfd_control.cia402.sim_drive.SimulatedDrivePair` on
the bus in this process (python-can ``virtual`` interface) to try the driver without hardware.
E-stop: service ``/hfd/estop`` (std_srvs/Trigger) and topic ``/hfd/estop`` (std_msgs/Bool, True =
pressed, False = released); reset: service ``/hfd/reset`` (std_srvs/Trigger; refused while the
e-stop topic holds True, and while a node that is not in ``reset_operators`` holds a client of
it); with ``auth_key_file`` only signed commands and signed reset tokens on ``/hfd/reset_auth``
(:mod:`hfd_control.nodes.auth`). A second writer of ``/hfd/force_cmd`` latches
``FOREIGN_WRITER`` (:mod:`hfd_control.nodes.guard`); an exception of the bus in a cycle latches
``BUS_ERROR`` with torque 0 and quick stop.

The hardware side (bus cycle, safety supervisor, free-running cycle thread, operator
decisions) is :class:`~hfd_control.cia402.hardware.Cia402Hardware`, without ROS; this node turns
messages and services into its calls and its feedback into messages.

It is a managed node (``rclpy.lifecycle``, as ros2_control's hardware components): *configure*
opens the bus and checks the drives (device type, rated torque, PDO mapping), *activate* enables
them (sample 0), *deactivate* sends torque 0 and disables them, *cleanup* closes the bus. With
``autostart`` (default) it configures and activates itself once the graph is complete; without,
``ros2 lifecycle set /cia402_driver configure`` / ``activate`` do it. SIGINT/SIGTERM: torque 0,
drives disabled, bus closed, exit code 0.
"""
import os
import signal
import sys
import time
from typing import Any, List, Optional

from diagnostic_msgs.msg import DiagnosticArray, DiagnosticStatus, KeyValue
from rclpy.clock import Clock as RosClock
from rclpy.clock import ClockType
from rclpy.lifecycle import LifecycleNode, LifecycleState, TransitionCallbackReturn
from sensor_msgs.msg import JointState
from std_msgs.msg import Bool, String
from std_srvs.srv import Trigger

from hfd_control.cia402.hardware import Cia402Hardware
from hfd_control.cia402.realtime import GcMode, RealtimeRequest
from hfd_control.cia402.safety import Fault
from hfd_control.cia402.units import load_config
from hfd_control.contract import GRAPH_TOPICS, SERVICE_ESTOP, SERVICE_RESET, TOPIC_ESTOP
from hfd_control.nodes import messages as m
from hfd_control.nodes.auth import TOPIC_RESET_AUTH
from hfd_control.nodes.base import node_main, spin_until_done
from hfd_control.nodes.diagnostics import diagnostic_array
from hfd_control.nodes.guard import DEFAULT_RESET_OPERATORS
from hfd_control.nodes.params import Param
from hfd_control.nodes.time_owner import CommandGate, TimeOwnerNode

#: Watchdog ticks (10 ms) between two checks of the force command's writer (≤ 50 ms).
WRITER_CHECK_TICKS = 5
#: Watchdog ticks (10 ms) between two cycle diagnostics on /diagnostics (1 Hz).
CYCLE_DIAGNOSTICS_TICKS = 100
#: ``cycle: chain``: the longest wait for the drives' TPDOs at a cycle's start [periods]
#: (they answered the previous SYNC; on time they are already in the socket buffer; a
#: drives process preempted on a loaded machine answers later: 0.3 lost feedback 3 times in
#: a row within 30 s here, latching FEEDBACK_LOST).
READ_WAIT_PERIODS = 0.8
#: The standard aggregator topic (diagnostic_aggregator, rqt_robot_monitor read it).
TOPIC_ROS_DIAGNOSTICS = '/diagnostics'

SUMMARY = ('CANopen CiA 402 driver for the screw drive and the linear motor (cyclic synchronous '
           'torque, SYNC-driven): replaces plant_sim. Publishes /clock and /hfd/joint_states, '
           'applies /hfd/force_cmd with a command watchdog, force limits, NaN/out-of-range '
           'rejection, a following-error limit on y_d - z2 and e-stop; faults latch until '
           '/hfd/reset. Units and limits from config/cia402.yaml.')
SUBSCRIBES = [(m.TOPIC_FORCE_CMD, 'sensor_msgs/JointState [screw_drive, linear_motor]: effort '
               'u [N]'),
              (m.TOPIC_REFERENCE, 'sensor_msgs/JointState [table]: position y_d [m] '
               '(following-error check)'),
              (TOPIC_ESTOP, 'std_msgs/Bool: True = e-stop pressed, False = released')]
PUBLISHES = [(m.TOPIC_CLOCK, 'rosgraph_msgs/Clock: sample time k*dt'),
             (m.TOPIC_JOINT_STATES, 'sensor_msgs/JointState [screw, table]: position [m], '
              'velocity [m/s]'),
             (m.TOPIC_DIAGNOSTICS, 'diagnostic_msgs/DiagnosticArray: drive states, faults')]


class Cia402DriverNode(TimeOwnerNode, LifecycleNode):
    """The driver, a managed node around :class:`Cia402Hardware`. ``finished`` completes after
    the scenario's ``n_steps`` (lock-step), or with an error (start-up timeout, refused writer
    in lock-step, ...)."""

    PARAMS = TimeOwnerNode.PARAMS + [
        Param('units_file', '', 'drive units and limits YAML; empty = config/cia402.yaml',
              read_only=True),
        Param('interface', '', 'python-can interface (socketcan, pcan, virtual, ...); empty = '
              'the units file\'s', read_only=True),
        Param('channel', '', 'python-can channel (can0, PCAN_USBBUS1, any name for virtual); '
              'empty = the units file\'s', read_only=True),
        Param('simulate_drives', False, 'start simulated CiA 402 drives on the bus in this '
              'process (virtual interface; for trying without hardware)', read_only=True),
        Param('step_timeout_s', 0.5, 'lock-step: run the cycle without a command after this '
              'wall time [s] (the watchdog then counts it)', lo=0.001, hi=3600.0),
        Param('stall_timeout_s', 5.0, 'lock-step: end the run with an error when no valid '
              'command came for this wall time [s] (the graph stalled), as plant_sim does',
              lo=0.01, hi=3600.0),
        Param('wait_for_graph', 'lockstep', 'before enabling, wait for every endpoint of the '
              'lock-step graph (lockstep) or only for a /hfd/force_cmd publisher and a '
              '/hfd/joint_states subscriber (own)', choices=('lockstep', 'own'), read_only=True),
        Param('extra_subscribers', 0, 'additional subscribers of /hfd/joint_states to wait for',
              lo=0, hi=100, read_only=True),
        Param('autostart', True, 'configure and activate (enable the drives) by itself once '
              'the graph is complete; false: wait for ros2 lifecycle set', read_only=True),
        Param('reset_operators', DEFAULT_RESET_OPERATORS, 'comma-separated node names allowed '
              'to hold a client of /hfd/reset ("*" = anyone)', read_only=True),
        Param('auth_key_file', '', 'shared HMAC key file (mode 0600): take only signed '
              'commands and signed reset tokens; empty = off', read_only=True),
        Param('cycle', 'thread', 'free-running: the cycle on its own real-time thread (thread: '
              'timing diagnostics, cycle policy, rt_* settings; chain: the same thread also '
              'steps the co-located chain, read -> update -> write, needs an intra-process '
              'bus) or on a steady timer of the executor (timer: the cycle waits for the '
              'executor, as before issue 17)',
              choices=('thread', 'chain', 'timer'), read_only=True),
        Param('rt_priority', 0, 'free-running: SCHED_FIFO priority of the cycle thread '
              '(0 = off; tried and logged, never required)', lo=0, hi=99, read_only=True),
        Param('rt_cpus', '', 'free-running: CPU affinity of the cycle thread, e.g. "1" '
              '(empty = any)', read_only=True),
        Param('rt_lock_memory', False, 'free-running: mlockall the process', read_only=True),
        Param('rt_gc', 'freeze', 'garbage collector: freeze (start-up objects never scanned '
              'again), manual (off; young generation collected between cycles), auto',
              choices=tuple(g.value for g in GcMode), read_only=True),
    ]
    WATCHDOG_PERIOD_S = 0.01

    def __init__(self, *, loop: Any = None, **kwargs: Any) -> None:
        super().__init__('cia402_driver', loop=loop, **kwargs)
        v = self.values
        self.config = load_config(v['units_file'] or None)
        # lock-step: only the command of sample k; free-running: one up to the command
        # watchdog's age; never one that is not later than the last one taken
        self.command_gate = CommandGate(
            0 if self.lockstep else self.config.safety.watchdog_cycles * self.dt_ns)
        self.rate_hz = float(self.scenario.rate_hz)
        self.hardware = Cia402Hardware(self.config, self.rate_hz, v['interface'] or None,
                                       v['channel'] or None, realtime_request(v))
        self.driver, self.supervisor = self.hardware.driver, self.hardware.supervisor
        self.sim = None
        if v['simulate_drives']:
            from hfd_control.cia402.sim_drive import SimulatedDrivePair
            self.sim = SimulatedDrivePair(
                self.config, self.loop.plant, self.loop.disturbance[:self.n_steps],
                interface=self.driver.master.interface, channel=self.driver.master.channel)
            self.sim.start()
            self.hardware.sync_clocked_drives = True    # DriveClock.SYNC: one sample a SYNC
        self.create_subscription(JointState, m.TOPIC_REFERENCE, self._on_ref, m.SAMPLED_QOS,
                                 raw=True)
        self.create_subscription(Bool, TOPIC_ESTOP, self._on_estop_topic, 10)
        self.create_service(Trigger, SERVICE_ESTOP, self._on_estop_service)
        self.create_service(Trigger, SERVICE_RESET, self._on_reset_service)
        if self._auth is not None:
            self.create_subscription(String, TOPIC_RESET_AUTH, self._on_reset_token, 10)
        self._ros_diag_pub = self.create_publisher(DiagnosticArray, TOPIC_ROS_DIAGNOSTICS, 10)
        self._waiting_since = time.monotonic()
        self._cycle_timer = None
        self._enabled_at = time.monotonic()
        self._chain = not self.lockstep and v['cycle'] == 'chain'
        if self._chain and self.intra_process is None:
            raise ValueError("cia402_driver: cycle 'chain' steps the co-located chain on the "
                             "cycle thread and needs the nodes in this process on an "
                             "intra-process bus (hfd_sim.inprocess.make_bus); without one "
                             "use cycle 'thread'")

    @property
    def cycle_thread(self):
        return self.hardware.cycle

    @property
    def last_reset(self) -> str:
        return self.hardware.last_reset

    # ---- start-up ----
    def graph_missing(self) -> List[str]:
        """What the graph still lacks before the drives may be enabled (empty when complete).

        Lock-step needs every endpoint of the graph matched (the list plant_sim checks): a
        sample published before a subscription matches is lost and the run stalls."""
        missing = []
        if self.lockstep and self.values['wait_for_graph'] == 'lockstep':
            for topic, n_pub, n_sub, who in GRAPH_TOPICS:
                if topic in (m.TOPIC_CLOCK, m.TOPIC_JOINT_STATES, m.TOPIC_FORCE_CMD):
                    continue            # checked below against this node's own endpoints
                if self.count_publishers(topic) < n_pub:
                    missing.append(f'a publisher of {topic} ({who})')
                if self.count_subscribers(topic) < n_sub:
                    missing.append(f'{n_sub} subscriber(s) of {topic} ({who})')
        return missing + self.own_endpoints_missing(clock=self.lockstep)

    def begin(self) -> None:
        """The graph is complete (autostart): configure, then activate."""
        if self.trigger_configure() != TransitionCallbackReturn.SUCCESS:
            self.finish(f'cia402_driver: configure failed: {self._transition_error}')
        elif self.trigger_activate() != TransitionCallbackReturn.SUCCESS:
            self.finish(f'cia402_driver: activate failed: {self._transition_error}')

    # ---- lifecycle ----
    _transition_error = ''

    def _failed(self, what: str, exc: Exception) -> TransitionCallbackReturn:
        self._transition_error = f'{type(exc).__name__}: {exc}'
        self.get_logger().error(f'{what} failed: {self._transition_error}')
        return TransitionCallbackReturn.FAILURE

    def on_configure(self, state: LifecycleState) -> TransitionCallbackReturn:
        """Open the bus and check and configure the drives (they stay disabled)."""
        try:
            self.hardware.configure()
        except Exception as exc:  # noqa: BLE001 - bus / drive errors are the transition's result
            self.hardware.close()
            return self._failed('configure', exc)
        self.counters.state = 'configured (drives disabled)'
        return TransitionCallbackReturn.SUCCESS

    def on_activate(self, state: LifecycleState) -> TransitionCallbackReturn:
        """Enable both drives and run the cycle (sample 0 first time)."""
        try:
            fb = self.hardware.enable()
        except Exception as exc:  # noqa: BLE001 - bus / drive errors are the transition's result
            self.driver.disable()
            return self._failed('activate', exc)
        self.running_from_here()
        self._enabled_at = time.monotonic()
        self._publish(fb)
        if not self.lockstep and self.values['cycle'] == 'timer':
            if self._cycle_timer is None:
                steady = RosClock(clock_type=ClockType.STEADY_TIME)
                self._cycle_timer = self.create_timer(1.0 / self.rate_hz, self._cycle,
                                                      clock=steady)
        elif not self.lockstep:
            # the cycle starts with the graph's answer to sample 0 (a fresh graph's first
            # callbacks are slow; a running cycle would count them against the watchdog)
            self.hardware.arm_cycle(
                time.monotonic(), self.values['step_timeout_s'],
                self._cycle_write if self._chain else self._cycle,
                self._command_late, lambda reason: self._on_fault_change(),
                self._cycle_started, update=self._cycle_update if self._chain else None)
        return super().on_activate(state)

    def on_deactivate(self, state: LifecycleState) -> TransitionCallbackReturn:
        """Torque 0 and disable both drives; the cycle stops."""
        self._halt()
        self.counters.state = 'inactive (torque 0, drives disabled)'
        return super().on_deactivate(state)

    def on_cleanup(self, state: LifecycleState) -> TransitionCallbackReturn:
        """Close the bus."""
        self.hardware.close()
        self.counters.state = 'unconfigured'
        return TransitionCallbackReturn.SUCCESS

    def on_shutdown(self, state: LifecycleState) -> TransitionCallbackReturn:
        """Torque 0, drives disabled, bus closed."""
        self.running = False
        self.hardware.shutdown()
        return TransitionCallbackReturn.SUCCESS

    def on_error(self, state: LifecycleState) -> TransitionCallbackReturn:
        self._halt()
        return TransitionCallbackReturn.SUCCESS

    def _halt(self) -> None:
        self.running = False
        self._stop_timer()
        self.hardware.halt()
        self._inline_off()

    def _cycle_started(self, grant) -> None:
        """On the cycle thread, once: log the grant; ``cycle: chain``: the chain's samples
        published on this thread are delivered on it."""
        if self._chain:
            self.intra_process.inline_here()
        asked_ms = ((self.hardware.start_requested_at or 0.0) - self._enabled_at) * 1e3
        self.get_logger().info(
            f'cycle thread at {self.rate_hz:g} Hz'
            + (' (read -> update of the co-located chain -> write)' if self._chain else '')
            + f', started {(time.monotonic() - self._enabled_at) * 1e3:.0f} ms after enable '
            f'(asked to start {asked_ms:.0f} ms after it: the first command or the '
            f'step_timeout_s wait); real time granted: {grant.summary()}')

    def _inline_off(self) -> None:
        if self._chain and self.intra_process is not None:
            self.intra_process.inline_off()

    def _stop_timer(self) -> None:
        if self._cycle_timer is not None:
            self._cycle_timer.cancel()
            self._cycle_timer = None

    def _command_late(self) -> bool:
        """The command of the sample published last has not arrived (an older one applies)."""
        last_ns = self.command_gate.last_ns
        return last_ns is None or last_ns < self.k * self.dt_ns

    def _publish(self, fb) -> None:
        self.k = fb.k if fb is not None else self.driver.k
        t_ns = self.k * self.dt_ns
        try:
            self.publish_clock(t_ns)
            if fb is not None:
                self._pub_js.publish(m.JOINT_STATES.encode(t_ns, *fb.position_m,
                                                           *fb.velocity_m_s))
        except Exception:  # noqa: BLE001 - a signal shut the context down under a queued cycle
            if self.context.ok():
                raise
        self._waiting_since = time.monotonic()

    # ---- inputs ----
    def _on_force_cmd(self, data: bytes) -> None:
        if not self.context.ok():
            return
        if not self.guard.sample_ok():
            self._foreign_writer()
            return
        reason, t_ns, u = self.check_command(data)
        refused = self.hardware.submit_command(reason, u)
        if reason:
            self.reject(m.TOPIC_FORCE_CMD, reason, t_ns)
        elif refused and not self.supervisor.faulted:
            self.reject(m.TOPIC_FORCE_CMD, 'out_of_range', t_ns)
        else:
            self.count(m.TOPIC_FORCE_CMD)
        self._on_fault_change()
        if self.lockstep and (reason is None or (reason == 'non_finite'
                                                 and t_ns == self.k * self.dt_ns)):
            self._cycle()
        elif reason is None:
            self.hardware.command_arrived()

    def _on_ref(self, data: bytes) -> None:
        reason, t_ns, values = m.REFERENCE.decode(data)
        self.hardware.submit_reference(reason, values[0] if reason is None else None)
        if reason == 'non_finite':
            self._on_fault_change()
        if reason:
            self.reject(m.TOPIC_REFERENCE, reason, t_ns)
        else:
            self.count(m.TOPIC_REFERENCE)

    def _on_estop_topic(self, msg: Bool) -> None:
        self.hardware.set_estop_input(bool(msg.data), 'topic ' + TOPIC_ESTOP)
        self._on_fault_change()

    def _on_estop_service(self, request, response):
        self.hardware.estop('service')
        self._on_fault_change()
        response.success = True
        response.message = 'e-stop latched: torque zero, quick stop; call /hfd/reset to clear'
        return response

    def _on_reset_service(self, request, response):
        problem = (f'reset refused: authentication is on; send a signed token on '
                   f'{TOPIC_RESET_AUTH} (python -m hfd_control.nodes.operator reset --key '
                   f'FILE)') if self._auth is not None else self.guard.reset_problem()
        response.success, response.message = self._reset(problem)
        return response

    def _on_reset_token(self, msg: String) -> None:
        ok, text = self._auth.check_reset_token(msg.data)
        self._reset(None if ok else 'reset refused: ' + text)

    def _reset(self, problem: Optional[str]):
        ok, text = self.hardware.request_reset(problem)
        if ok:
            self.get_logger().warning(f'reset requested: {text}')
        else:
            self.counters.reject(SERVICE_RESET, 'refused')
            self.get_logger().error(f'reset refused: {text}')
        self.publish_diagnostics()
        return ok, text

    def _foreign_writer(self) -> None:
        """A sample while /hfd/force_cmd has more than one writer: refuse it, latch
        ``FOREIGN_WRITER`` (torque 0 at the next cycle), end a lock-step run."""
        problem = self.writer_problem_text()
        self.hardware.reject_command('foreign_writer')
        self.reject(m.TOPIC_FORCE_CMD, 'foreign_writer')
        if Fault.FOREIGN_WRITER not in self.supervisor.faults:
            with self.driver.lock:
                self.supervisor.latch(Fault.FOREIGN_WRITER, problem)
            self._on_fault_change()
            if self.lockstep and self.running:
                self._cycle()                       # torque 0 goes out now
                self.finish(f'cia402_driver: refused {m.TOPIC_FORCE_CMD}: {problem}; '
                            f'stopping the run (torque 0, drives quick-stopped)')

    # ---- the cycle ----
    def _cycle(self) -> None:
        if not self.running or not self.context.ok():
            return
        # lock-step must lose no sample: wait for the (simulated) drives as long as for a
        # command; a missing joint state would stall the graph
        fb = self.hardware.step(self.values['step_timeout_s'] if self.lockstep else None)
        self._on_fault_change()
        if fb is None and self.lockstep:
            if Fault.BUS_ERROR in self.supervisor.faults:
                self.finish(f'cia402_driver: bus error at sample {self.driver.k}: '
                            f'{self.supervisor.faults[Fault.BUS_ERROR]}; torque 0, quick stop')
            else:
                self.finish(f'cia402_driver: no TPDO from the drives within '
                            f'{self.values["step_timeout_s"]} s at sample {self.driver.k}')
            return
        if self.lockstep and self.driver.k >= self.n_steps:
            self.k = self.driver.k
            # like plant_sim, sample n_steps is not published; a run that latched a fault
            # is a failed run (its metrics are those of a stopped machine)
            faults = self.hardware.fault_text()
            self.finish('cia402_driver: the run ended with a latched fault: ' + faults
                        if faults else None)
            return
        self._publish(fb)

    def _cycle_update(self, periods: int = 1) -> None:
        """``cycle: chain``, on the cycle thread: read the drives' answer to the last SYNC
        (sample k; already received when they answer within the period, else waited for at
        most :data:`READ_WAIT_PERIODS`), publish it and step the co-located chain through the
        intra-process bus, synchronously: its ``/hfd/force_cmd`` k is taken before the write."""
        if not self.running or not self.context.ok():
            return
        # the stamp follows the periods that passed, but never further ahead of the last
        # sample the chain saw than its StampGate takes (max_stamp_lead_s): a longer gap
        # would make every later sample 'future' to the chain's nodes and leave it deaf
        fb = self.hardware.read(READ_WAIT_PERIODS / self.rate_hz, periods,
                                int(self.values['max_stamp_lead_s'] * self.rate_hz))
        self._on_fault_change()
        self._publish(fb)
        self.intra_process.run_inline()

    def _cycle_write(self) -> None:
        """``cycle: chain``: the write half (supervisor on sample k and command k, RPDOs and
        the SYNC of sample k + 1; the drives latch the command at that SYNC)."""
        if not self.running or not self.context.ok():
            return
        self.hardware.write()
        self._on_fault_change()

    def _on_fault_change(self) -> None:
        n = self.hardware.fault_change()
        if n is not None:
            if n:
                self.get_logger().error('FAULT latched: ' + self.hardware.fault_text())
            self.publish_diagnostics()

    def finish(self, error: Optional[str]) -> None:
        """End the run (the cycle stops; the drives stay as the last cycle left them)."""
        self._stop_timer()
        self.hardware.stop_cycle()
        self._inline_off()
        super().finish(error)

    def watch(self, now: float) -> None:
        """Cycle diagnostics (1 Hz) and a dead cycle thread; a second writer (every
        :data:`WRITER_CHECK_TICKS` ticks); lock-step: a stalled graph ends the run, a command
        late by ``step_timeout_s`` runs the cycle without it."""
        error = self.hardware.poll(now)
        if error:
            self.finish('cia402_driver: ' + error)
            return
        if self.watchdog_ticks % CYCLE_DIAGNOSTICS_TICKS == 0:
            self.publish_cycle_diagnostics()
        if self.watchdog_ticks % WRITER_CHECK_TICKS == 0 \
                and Fault.FOREIGN_WRITER not in self.supervisor.faults:
            if self.guard.writer_problem():
                self._foreign_writer()
                if not self.running:
                    return
        if self.lockstep and self.since_command_s(now) > self.values['stall_timeout_s']:
            self.finish(f'cia402_driver: no valid {m.TOPIC_FORCE_CMD} for '
                        f'{self.values["stall_timeout_s"]} s at sample {self.k} (the graph '
                        f'stalled); faults: ' + (', '.join(
                            f.name for f in self.supervisor.faults) or 'none'))
        elif self.lockstep and now - self._waiting_since > self.values['step_timeout_s']:
            self._cycle()          # no command within step_timeout_s: the watchdog counts

    # ---- diagnostics ----
    def publish_diagnostics(self) -> None:
        if not self.context.ok():
            return
        st = self.counters.status(self.get_name())
        if self.supervisor.faulted:
            st.level = DiagnosticStatus.ERROR
            st.message = 'FAULT latched (reset required): ' + self.hardware.fault_text()
        st.values += [KeyValue(key=k, value=str(val)) for k, val in
                      self.owner_diagnostics() + self.hardware.status_values()]
        self._diag_pub.publish(diagnostic_array([st], self.get_clock().now().to_msg()))

    def publish_cycle_diagnostics(self) -> None:
        """The cycle's window on /diagnostics and /hfd/diagnostics, as controller_manager
        reports its loop (periodicity, execution time, overruns)."""
        status = self.hardware.cycle_status()
        if status is None or not self.context.ok():
            return
        level, message, values = status
        st = DiagnosticStatus(level=bytes([int(level)]), name=f'{self.get_name()}: cycle',
                              hardware_id='cia402', message=message,
                              values=[KeyValue(key=k, value=v) for k, v in values])
        array = diagnostic_array([st], self.get_clock().now().to_msg())
        self._ros_diag_pub.publish(array)
        self._diag_pub.publish(array)

    def destroy_node(self) -> None:
        """Torque 0, drives disabled, bus closed (also after SIGINT/SIGTERM), then destroy."""
        try:
            self.running = False
            self._stop_timer()
            self.hardware.shutdown()
            by = '' if self.finished.done() or self.context.ok() else \
                ' by a signal (SIGINT/SIGTERM)'
            text = f'stopped{by}: {self.hardware.stop_summary()}, bus closed' + (
                '' if self.sim is None else '; simulated drives: ' + ', '.join(
                    f'{d.machine.state.value} at {d.torque_per_mille} per mille'
                    for d in self.sim.drives))
            if self.context.ok():
                self.get_logger().info(text)
            else:                       # rosout is gone with the context
                print(f'cia402_driver: {text}', file=sys.stderr)
        finally:
            if self.sim is not None:
                self.sim.stop()
            super().destroy_node()


def realtime_request(values) -> RealtimeRequest:
    """The ``rt_*`` parameters as a request (bad values: one error naming what is allowed)."""
    text = str(values['rt_cpus'])
    try:
        cpus = frozenset(int(c) for c in text.split(',') if c.strip())
    except ValueError:
        raise ValueError(f"cia402_driver: rt_cpus must be comma-separated CPU numbers (e.g. "
                         f"'1' or '0,1'), got {text!r}") from None
    try:
        return RealtimeRequest(int(values['rt_priority']), cpus, bool(values['rt_lock_memory']),
                               GcMode(values['rt_gc']))
    except ValueError as exc:
        raise ValueError(f'cia402_driver: {exc}') from None


def process_age_s() -> float:
    """Seconds since this process started (Linux ``/proc``; 0 where unknown)."""
    try:
        with open('/proc/self/stat') as f:
            start_ticks = int(f.read().rsplit(')', 1)[1].split()[19])
        return max(0.0, time.clock_gettime(time.CLOCK_BOOTTIME)
                   - start_ticks / os.sysconf('SC_CLK_TCK'))
    except (OSError, ValueError, IndexError, AttributeError):
        return 0.0


class _Executable(Cia402DriverNode):
    """The executable's node: ``start_timeout_s`` counts from the start of the process
    (imports and rclpy start-up included), so the executable exits within it."""

    def __init__(self, **kwargs: Any) -> None:
        super().__init__(**kwargs)
        self._created -= process_age_s()


def _run(node: Cia402DriverNode, executor: Any) -> int:
    spin_until_done(executor, node.finished, step_s=0.1)
    return 1 if node.error else 0


def main(args=None) -> int:
    """Entry point of ``cia402_driver``.

    SIGINT must not raise ``KeyboardInterrupt`` inside a cycle (it would cut a bus exchange in
    half and escape the timer callback): rclpy's handler shuts the context down, the spin loop
    ends and ``destroy_node`` sends torque 0 and disables the drives — as for SIGTERM."""
    signal.signal(signal.SIGINT, lambda signum, frame: None)
    return node_main(_Executable, 'cia402_driver', SUMMARY, SUBSCRIBES, PUBLISHES, args,
                     run=_run)


if __name__ == '__main__':
    raise SystemExit(main())
