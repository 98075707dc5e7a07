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

The driver starts no simulator: without hardware the simulated drives run beside it on the
same bus (:mod:`hfd_control.cia402.virtual_drives` in one process, as ``hfd_sim.run --plant
cia402`` does; ``python -m hfd_control.cia402.sim_drives`` on ``hfd_udp`` in their own);
``simulate_drives: true`` is refused with that advice.
E-stop: service ``/hfd/estop`` (std_srvs/Trigger) and topic ``/hfd/estop`` (std_msgs/Bool, True =
pressed, False = released); reset: service ``/hfd/reset`` (std_srvs/Trigger; refused while the
e-stop topic holds True, and while a node that is not in ``reset_operators`` holds a client of
it); with ``auth_key_file`` only signed commands and signed reset tokens on ``/hfd/reset_auth``
(:mod:`hfd_control.nodes.auth`). A second writer of ``/hfd/force_cmd`` latches
``FOREIGN_WRITER`` (:mod:`hfd_control.nodes.guard`); an exception of the bus in a cycle latches
``BUS_ERROR`` with torque 0 and quick stop.

Without ROS: the hardware side (bus cycle, safety supervisor, free-running cycle thread,
operator decisions) is :class:`~hfd_control.cia402.hardware.Cia402Hardware`; the run's rules
(lock-step end, watchdog, foreign writer, log texts) :class:`~hfd_control.cia402.driver_run.
DriverRun`; the read-only parameters :class:`~hfd_control.cia402.driver_settings.
DriverSettings`. This node turns parameters into the settings, messages and services into
their calls, and their feedback into messages, log lines and diagnostics.

It is a managed node (``rclpy.lifecycle``, as ros2_control's hardware components): *configure*
opens the bus and checks the drives (device type, rated torque, PDO mapping), *activate* enables
them (sample 0), *deactivate* sends torque 0 and disables them, *cleanup* closes the bus. With
``autostart`` (default) it configures and activates itself once the graph is complete; without,
``ros2 lifecycle set /cia402_driver configure`` / ``activate`` do it. SIGINT/SIGTERM: torque 0,
drives disabled, bus closed, exit code 0.
"""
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

from hfd_control.cia402.driver_run import RESET_NEEDS_TOKEN, DriverRun, missing_endpoints
from hfd_control.cia402.driver_settings import (CycleMode, DriverSettings, GraphWait,
                                                process_age_s)
from hfd_control.cia402.hardware import Cia402Hardware
from hfd_control.cia402.realtime import GcMode
from hfd_control.cia402.units import load_config
from hfd_control.contract import GRAPH_TOPICS, SERVICE_ESTOP, SERVICE_RESET, TOPIC_ESTOP
from hfd_control.nodes import messages as m
from hfd_control.nodes.auth import TOPIC_RESET_AUTH
from hfd_control.nodes.base import node_main, spin_until_done
from hfd_control.nodes.diagnostics import diagnostic_array
from hfd_control.nodes.guard import DEFAULT_RESET_OPERATORS
from hfd_control.nodes.params import Param
from hfd_control.nodes.time_owner import CommandGate, TimeOwnerNode

#: The standard aggregator topic (diagnostic_aggregator, rqt_robot_monitor read it).
TOPIC_ROS_DIAGNOSTICS = '/diagnostics'
#: The node's own endpoints, checked as matched (:meth:`TimeOwnerNode.own_endpoints_missing`).
OWN_TOPICS = (m.TOPIC_CLOCK, m.TOPIC_JOINT_STATES, m.TOPIC_FORCE_CMD)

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

#: The driver's own parameters (read into :class:`DriverSettings`, except the timeouts).
DRIVER_PARAMS = [
    Param('units_file', '', 'drive units and limits YAML; empty = config/cia402.yaml',
          read_only=True),
    Param('interface', '', 'python-can interface (socketcan, pcan, virtual, ...); empty = '
          'the units file\'s', read_only=True),
    Param('channel', '', 'python-can channel (can0, PCAN_USBBUS1, any name for virtual); '
          'empty = the units file\'s', read_only=True),
    Param('simulate_drives', False, 'removed (issue 20): true is refused; the simulated '
          'drives run beside the driver (hfd_sim.run --plant cia402, or python -m '
          'hfd_control.cia402.sim_drives with interface hfd_udp)', read_only=True),
    Param('step_timeout_s', 0.5, 'lock-step: run the cycle without a command after this '
          'wall time [s] (the watchdog then counts it)', lo=0.001, hi=3600.0),
    Param('stall_timeout_s', 5.0, 'lock-step: end the run with an error when no valid '
          'command came for this wall time [s] (the graph stalled), as plant_sim does',
          lo=0.01, hi=3600.0),
    Param('wait_for_graph', 'lockstep', 'before enabling, wait for every endpoint of the '
          'lock-step graph (lockstep) or only for a /hfd/force_cmd publisher and a '
          '/hfd/joint_states subscriber (own)', choices=tuple(w.value for w in GraphWait),
          read_only=True),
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
          choices=tuple(c.value for c in CycleMode), read_only=True),
    Param('rt_priority', 0, 'free-running: SCHED_FIFO priority of the cycle thread '
          '(0 = off; tried and logged, never required)', lo=0, hi=99, read_only=True),
    Param('rt_cpus', '', 'free-running: CPU affinity of the cycle thread, e.g. "1" '
          '(empty = any)', read_only=True),
    Param('rt_lock_memory', False, 'free-running: mlockall the process', read_only=True),
    Param('rt_gc', 'freeze', 'garbage collector: freeze (start-up objects never scanned '
          'again), manual (off; young generation collected between cycles), auto',
          choices=tuple(g.value for g in GcMode), read_only=True),
]


class Cia402DriverNode(TimeOwnerNode, LifecycleNode):
    """The driver, a managed node around :class:`Cia402Hardware`, and the
    :class:`~hfd_control.cia402.driver_run.DriverPort` of its :class:`DriverRun`.
    ``finished`` completes after the scenario's ``n_steps`` (lock-step), or with an error
    (start-up timeout, refused writer in lock-step, ...)."""

    PARAMS = TimeOwnerNode.PARAMS + DRIVER_PARAMS
    WATCHDOG_PERIOD_S = 0.01
    #: the run's rules (a bench subclasses it to time the cycle)
    RUN = DriverRun

    def __init__(self, *, loop: Any = None, **kwargs: Any) -> None:
        super().__init__('cia402_driver', loop=loop, **kwargs)
        self.settings = s = DriverSettings.from_values(self.values, self.lockstep,
                                                       self.intra_process is not None)
        self.config = load_config(s.units_file)
        # lock-step: only the command of sample k; free-running: one up to the command
        # watchdog's age; never one that is not later than the last one taken
        self.command_gate = CommandGate(
            0 if self.lockstep else self.config.safety.watchdog_cycles * self.dt_ns)
        self.rate_hz = float(self.scenario.rate_hz)
        self.hardware = Cia402Hardware(self.config, self.rate_hz, s.interface, s.channel,
                                       s.realtime)
        self.run = self.RUN(self.hardware, s, self.n_steps, self.dt_ns, port=self)
        self.driver, self.supervisor = self.hardware.driver, self.hardware.supervisor
        self.create_subscription(JointState, m.TOPIC_REFERENCE, self._on_ref, m.SAMPLED_QOS,
                                 raw=True)
        self.create_subscription(Bool, TOPIC_ESTOP, self._on_estop_topic, 10)
        self.create_service(Trigger, SERVICE_ESTOP, self._on_estop_service)
        self.create_service(Trigger, SERVICE_RESET, self._on_reset_service)
        if self._auth is not None:
            self.create_subscription(String, TOPIC_RESET_AUTH, self._on_reset_token, 10)
        self._ros_diag_pub = self.create_publisher(DiagnosticArray, TOPIC_ROS_DIAGNOSTICS, 10)
        self._cycle_timer = None

    cycle_thread = property(lambda self: self.hardware.cycle)
    last_reset = property(lambda self: self.hardware.last_reset)

    # ---- start-up and lifecycle ----
    def graph_missing(self) -> List[str]:
        """What the graph lacks before the drives may be enabled (lock-step: every endpoint
        matched, as plant_sim checks: a sample published before a subscription matches is
        lost and the run stalls)."""
        missing = missing_endpoints(GRAPH_TOPICS, OWN_TOPICS, self.count_publishers,
                                    self.count_subscribers) \
            if self.lockstep and self.settings.wait_for_graph is GraphWait.LOCKSTEP else []
        return missing + self.own_endpoints_missing(clock=self.lockstep)

    def begin(self) -> None:
        """The graph is complete (autostart): configure, then activate."""
        for name, trigger in (('configure', self.trigger_configure),
                              ('activate', self.trigger_activate)):
            if trigger() != TransitionCallbackReturn.SUCCESS:
                return self.finish(f'cia402_driver: {name} failed: {self._transition_error}')

    _transition_error = ''

    def _transition(self, what: str, call, undo,
                    state: Optional[str] = None) -> TransitionCallbackReturn:
        """``call()``; on an exception ``undo()``, log and keep the reason, FAILURE."""
        try:
            call()
        except Exception as exc:  # noqa: BLE001 - bus / drive errors are the transition's result
            undo()
            self._transition_error = f'{type(exc).__name__}: {exc}'
            self.get_logger().error(f'{what} failed: {self._transition_error}')
            return TransitionCallbackReturn.FAILURE
        self.counters.state = state or self.counters.state
        return TransitionCallbackReturn.SUCCESS

    def on_configure(self, state: LifecycleState) -> TransitionCallbackReturn:
        """Open the bus and check and configure the drives (they stay disabled)."""
        return self._transition('configure', self.hardware.configure, self.hardware.close,
                                'configured (drives disabled)')

    def on_activate(self, state: LifecycleState) -> TransitionCallbackReturn:
        """Enable both drives, publish sample 0 (first time) and run the cycle."""
        fb = []
        if self._transition('activate', lambda: fb.append(self.hardware.enable()),
                            self.driver.disable) != TransitionCallbackReturn.SUCCESS:
            return TransitionCallbackReturn.FAILURE
        self.running_from_here()
        self.run.enabled_at = time.monotonic()
        self.publish_sample(fb[0])
        if self.settings.timer and self._cycle_timer is None:
            steady = RosClock(clock_type=ClockType.STEADY_TIME)
            self._cycle_timer = self.create_timer(1.0 / self.rate_hz, self.run.cycle,
                                                  clock=steady)
        elif not self.lockstep and not self.settings.timer:
            self.run.arm(self._cycle_started)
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
        self._stop_cycle()
        self.hardware.halt()

    def _stop_timer(self) -> None:
        if self._cycle_timer is not None:
            self._cycle_timer.cancel()
            self._cycle_timer = None

    def _stop_cycle(self) -> None:
        self._stop_timer()
        self.hardware.stop_cycle()
        if self.settings.chain and self.intra_process is not None:
            self.intra_process.inline_off()

    def _cycle_started(self, grant) -> None:
        """On the cycle thread, once: log the grant; ``cycle: chain``: the chain's samples
        published on this thread are delivered on it."""
        if self.settings.chain:
            self.intra_process.inline_here()
        self.get_logger().info(self.run.cycle_started_text(grant))

    # ---- inputs ----
    def _on_force_cmd(self, data: bytes) -> None:
        if not self.context.ok():
            return
        if not self.guard.sample_ok():
            return self.foreign_writer()
        reason, t_ns, u = self.check_command(data)
        self._tally(m.TOPIC_FORCE_CMD, self.run.command(reason, t_ns, u), t_ns)
        self.run.after_command(reason, t_ns)

    def _on_ref(self, data: bytes) -> None:
        reason, t_ns, values = m.REFERENCE.decode(data)
        self._tally(m.TOPIC_REFERENCE, self.run.reference(reason, values), t_ns)

    def _tally(self, topic: str, drop: Optional[str], t_ns: Optional[int]) -> None:
        """Count a message as taken, or as dropped for ``drop`` (logged)."""
        if drop:
            self.reject(topic, drop, t_ns)
        else:
            self.count(topic)

    def _on_estop_topic(self, msg: Bool) -> None:
        self.run.estop(bool(msg.data), 'topic ' + TOPIC_ESTOP)

    def _on_estop_service(self, request, response):
        self.run.estop(True, 'service', latch=True)
        response.success = True
        response.message = 'e-stop latched: torque zero, quick stop; call /hfd/reset to clear'
        return response

    def _on_reset_service(self, request, response):
        response.success, response.message = self._reset(
            RESET_NEEDS_TOKEN if self._auth is not None else self.guard.reset_problem())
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

    # ---- the DriverPort ----
    def active(self) -> bool:
        return self.running and self.context.ok()

    def last_command_ns(self) -> Optional[int]:
        return self.command_gate.last_ns

    def publish_sample(self, fb) -> None:
        self.k = fb.k if fb is not None else self.driver.k
        t_ns = self.k * self.dt_ns
        self._send(self.publish_clock, t_ns)
        if fb is not None:
            self._send(self._pub_js.publish, m.JOINT_STATES.encode(t_ns, *fb.position_m,
                                                                   *fb.velocity_m_s))
        self.run.published_at = time.monotonic()

    def _send(self, publish, msg) -> None:
        """``publish(msg)``; dropped when a signal shut the context down meanwhile (a queued
        cycle or diagnostics tick after SIGINT/SIGTERM)."""
        try:
            publish(msg)
        except Exception:  # noqa: BLE001 - the context went down between check and publish
            if self.context.ok():
                raise

    def step_chain(self) -> None:
        self.intra_process.run_inline()

    def faults_changed(self, latched: Optional[str]) -> None:
        if latched:
            self.get_logger().error('FAULT latched: ' + latched)
        self.publish_diagnostics()

    def foreign_writer(self) -> None:
        """A sample while /hfd/force_cmd has more than one writer: refused, ``FOREIGN_WRITER``
        latched (:meth:`DriverRun.latch_foreign_writer`); a lock-step run ends."""
        problem = self.writer_problem_text()
        self.reject(m.TOPIC_FORCE_CMD, 'foreign_writer')
        if self.run.latch_foreign_writer(problem):
            self.finish(f'cia402_driver: refused {m.TOPIC_FORCE_CMD}: {problem}; '
                        f'stopping the run (torque 0, drives quick-stopped)')

    def finish(self, error: Optional[str]) -> None:
        """End the run (the cycle stops; the drives stay as the last cycle left them)."""
        self._stop_cycle()
        super().finish(error)

    def watch(self, now: float) -> None:
        self.run.watch(now, self.watchdog_ticks, self.since_command_s(now),
                       self.guard.writer_problem)

    def publish_diagnostics(self) -> None:
        if self.context.ok():
            st = self.counters.status(self.get_name())
            message = self.run.fault_message()
            if message:
                st.level, st.message = DiagnosticStatus.ERROR, message
            st.values += [KeyValue(key=k, value=str(val)) for k, val in
                          self.owner_diagnostics() + self.hardware.status_values()]
            self._send(self._diag_pub.publish,
                       diagnostic_array([st], self.get_clock().now().to_msg()))

    def publish_cycle_diagnostics(self) -> None:
        """The cycle's window on /diagnostics and /hfd/diagnostics, as controller_manager
        reports its loop (periodicity, execution time, overruns)."""
        status = self.hardware.cycle_status()
        if status is not None and self.context.ok():
            level, message, values = status
            array = diagnostic_array([DiagnosticStatus(
                level=bytes([int(level)]), name=f'{self.get_name()}: cycle',
                hardware_id='cia402', message=message,
                values=[KeyValue(key=k, value=v) for k, v in values])],
                self.get_clock().now().to_msg())
            self._send(self._ros_diag_pub.publish, array)
            self._send(self._diag_pub.publish, array)

    def destroy_node(self) -> None:
        """Torque 0, drives disabled, bus closed (also after SIGINT/SIGTERM), then destroy."""
        try:
            self.running = False
            self._stop_timer()
            self.hardware.shutdown()
            text = self.run.stopped_text(not (self.finished.done() or self.context.ok()))
            if self.context.ok():
                self.get_logger().info(text)
            else:                       # rosout is gone with the context
                print(f'cia402_driver: {text}', file=sys.stderr)
        finally:
            super().destroy_node()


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
