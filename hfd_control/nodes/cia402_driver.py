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

Without ROS (as ros2_control keeps its hardware components and the controller manager's
loop apart from the node): the hardware side (bus cycle, safety supervisor, free-running cycle
thread, operator decisions) is :class:`~hfd_control.cia402.hardware.Cia402Hardware`; the run's
rules (lifecycle transitions, lock-step end, watchdog, foreign writer, log texts)
:class:`~hfd_control.cia402.driver_run.DriverRun`; the read-only parameters
:class:`~hfd_control.cia402.driver_settings.DriverSettings`. The time owner's part (start-up
handshake, command path and stamp gate, the run's record ``owner.finished`` / ``owner.error``)
is the :class:`~hfd_control.nodes.time_owner.TimeOwner` the node holds, as ``plant_sim``
does. This node turns parameters into the settings, messages, services and lifecycle
transitions into their calls, and their feedback into messages, log lines and diagnostics.

It is a managed node (``rclpy.lifecycle``'s ``LifecycleNodeMixin`` on the package's
``HfdNode``, no second node class; the transitions are a ``ManagedEntity``,
:class:`DriverTransitions`, as ros2_control's resource manager drives a hardware component's
lifecycle): *configure* opens the bus and checks the drives (device type, rated torque, PDO
mapping), *activate* enables them (sample 0), *deactivate* sends torque 0 and disables them,
*cleanup* closes the bus. With
``autostart`` (default) it configures and activates itself once the graph is complete; without,
``ros2 lifecycle set /cia402_driver configure`` / ``activate`` do it. SIGINT/SIGTERM: torque 0,
drives disabled, bus closed, exit code 0.
"""
import signal
import sys
import time
from typing import Any, List, Optional, Tuple

from diagnostic_msgs.msg import DiagnosticArray, DiagnosticStatus
from rclpy.clock import Clock as RosClock
from rclpy.clock import ClockType
from rclpy.lifecycle import (LifecycleNodeMixin, LifecycleState, ManagedEntity,
                             TransitionCallbackReturn)
from sensor_msgs.msg import JointState
from std_msgs.msg import Bool, String
from std_srvs.srv import Trigger

from hfd_control.cia402.driver_run import (ESTOP_REPLY, RESET_NEEDS_TOKEN, DriverRun,
                                           missing_endpoints)
from hfd_control.cia402.driver_settings import (CycleMode, DriverSettings, GraphWait,
                                                process_age_s)
from hfd_control.cia402.hardware import Cia402Hardware
from hfd_control.cia402.realtime import GcMode
from hfd_control.cia402.units import load_config
from hfd_control.contract import GRAPH_TOPICS, SERVICE_ESTOP, SERVICE_RESET, TOPIC_ESTOP
from hfd_control.nodes import messages as m
from hfd_control.nodes.auth import TOPIC_RESET_AUTH
from hfd_control.nodes.base import HfdNode, node_main, spin_until_done
from hfd_control.nodes.diagnostics import diagnostic_array, key_values, status_of
from hfd_control.nodes.guard import DEFAULT_RESET_OPERATORS
from hfd_control.nodes.params import Param
from hfd_control.nodes.time_owner import (TIME_OWNER_PARAMS, CommandGate, TimeOwner,
                                          state_readers)

#: The standard aggregator topic (diagnostic_aggregator, rqt_robot_monitor read it).
TOPIC_ROS_DIAGNOSTICS = '/diagnostics'
#: The node's own endpoints, checked as matched (:meth:`TimeOwner.own_endpoints_missing`).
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


class DriverTransitions(ManagedEntity):
    """The driver's lifecycle transitions, the managed entity (``rclpy.lifecycle``) of its node:
    as ros2_control's resource manager drives the lifecycle of a hardware component, the node
    only forwards each transition to :class:`DriverRun` (configure: bus open, drives checked;
    activate: enabled, sample 0, the cycle; deactivate and error: torque 0, disabled; cleanup:
    bus closed; shutdown: all of it). A failed one is logged and kept as :attr:`error`; a
    successful one sets the diagnostics state."""

    def __init__(self, run: DriverRun, logger: Any, counters: Any) -> None:
        self.run, self.logger, self.counters = run, logger, counters
        self.error = ''

    def _done(self, what: str, error: Optional[str] = None,
              state: Optional[str] = None) -> TransitionCallbackReturn:
        if error:
            self.error = error
            self.logger.error(f'{what} failed: {error}')
            return TransitionCallbackReturn.FAILURE
        self.counters.state = state or self.counters.state
        return TransitionCallbackReturn.SUCCESS

    def on_configure(self, state: LifecycleState) -> TransitionCallbackReturn:
        return self._done('configure', self.run.configure(), 'configured (drives disabled)')

    def on_activate(self, state: LifecycleState) -> TransitionCallbackReturn:
        return self._done('activate', self.run.activate())

    def on_deactivate(self, state: LifecycleState) -> TransitionCallbackReturn:
        return self._done('deactivate', self.run.halt(), 'inactive (torque 0, drives disabled)')

    def on_cleanup(self, state: LifecycleState) -> TransitionCallbackReturn:
        return self._done('cleanup', self.run.cleanup(), 'unconfigured')

    def on_shutdown(self, state: LifecycleState) -> TransitionCallbackReturn:
        return self._done('shutdown', self.run.shutdown())

    def on_error(self, state: LifecycleState) -> TransitionCallbackReturn:
        return self._done('error', self.run.halt())


class OperatorInputs:
    """The operator's inputs of the driver ``node``: e-stop (service ``/hfd/estop``:
    momentary; topic ``/hfd/estop``: held) and reset (service ``/hfd/reset``, refused while a
    node not in ``reset_operators`` holds a client of it; with HMAC on, only signed tokens on
    ``/hfd/reset_auth``). Each is one call of the run or the hardware; a reset's outcome is
    logged, a refused one counted."""

    def __init__(self, node: 'Cia402DriverNode') -> None:
        self.node, self.run, self.owner = node, node.run, node.owner
        node.create_subscription(Bool, TOPIC_ESTOP, self._on_estop_topic, 10)
        node.create_service(Trigger, SERVICE_ESTOP, self._on_estop_service)
        node.create_service(Trigger, SERVICE_RESET, self._on_reset_service)
        if self.owner.auth is not None:
            node.create_subscription(String, TOPIC_RESET_AUTH, self._on_reset_token, 10)

    def _on_estop_topic(self, msg: Bool) -> None:
        self.run.estop(bool(msg.data), 'topic ' + TOPIC_ESTOP)

    def _on_estop_service(self, request, response):
        self.run.estop(True, 'service', latch=True)
        response.success, response.message = True, ESTOP_REPLY
        return response

    def _on_reset_service(self, request, response):
        owner = self.owner
        response.success, response.message = self.reset(
            RESET_NEEDS_TOKEN if owner.auth is not None else owner.guard.reset_problem())
        return response

    def _on_reset_token(self, msg: String) -> None:
        ok, text = self.owner.auth.check_reset_token(msg.data)
        self.reset(None if ok else 'reset refused: ' + text)

    def reset(self, problem: Optional[str]) -> Tuple[bool, str]:
        """A reset request (``problem``: why it is refused before it reaches the supervisor)."""
        node = self.node
        ok, text = node.hardware.request_reset(problem)
        if ok:
            node.get_logger().warning(f'reset requested: {text}')
        else:
            node.counters.reject(SERVICE_RESET, 'refused')
            node.get_logger().error(f'reset refused: {text}')
        node.publish_diagnostics()
        return ok, text


class Cia402DriverNode(LifecycleNodeMixin, HfdNode):
    """The driver node: parameters -> :class:`DriverSettings` -> :class:`Cia402Hardware` and
    :class:`DriverRun`, whose :class:`~hfd_control.cia402.driver_run.DriverPort` it is; it
    holds a :class:`TimeOwner` (the cycle's topics, the start-up handshake, the run's record:
    ``owner.finished`` completes after the scenario's ``n_steps`` in lock-step, or with an
    error), its :class:`DriverTransitions` and its :class:`OperatorInputs`."""

    PARAMS = TIME_OWNER_PARAMS + DRIVER_PARAMS
    WATCHDOG_PERIOD_S = 0.01
    #: the run's rules (a bench subclasses it to time the cycle)
    RUN = DriverRun

    def __init__(self, *, loop: Any = None, **kwargs: Any) -> None:
        HfdNode.__init__(self, 'cia402_driver', loop=loop, **kwargs)
        LifecycleNodeMixin.__init__(self)
        self.owner = owner = TimeOwner(self, 'cia402_driver', self._on_force_cmd,
                                       self.WATCHDOG_PERIOD_S)
        self.settings = s = DriverSettings.from_values(self.values, self.lockstep,
                                                       self.intra_process is not None)
        self.config = load_config(s.units_file)
        # lock-step: only the command of sample k; free-running: one up to the command
        # watchdog's age; never one that is not later than the last one taken
        owner.command_gate = CommandGate(
            0 if self.lockstep else self.config.safety.watchdog_cycles * self.dt_ns)
        self.rate_hz = float(self.scenario.rate_hz)
        self.hardware = Cia402Hardware(self.config, self.rate_hz, s.interface, s.channel,
                                       s.realtime)
        self.run = self.RUN(self.hardware, s, owner.n_steps, self.dt_ns, port=self,
                            record=owner)
        self.driver, self.supervisor = self.hardware.driver, self.hardware.supervisor
        self.transitions = DriverTransitions(self.run, self.get_logger(), self.counters)
        self.add_managed_entity(self.transitions)
        self.create_subscription(JointState, m.TOPIC_REFERENCE, self._on_ref, m.SAMPLED_QOS,
                                 raw=True)
        self.operator = OperatorInputs(self)
        self._ros_diag_pub = self.create_publisher(DiagnosticArray, TOPIC_ROS_DIAGNOSTICS, 10)
        self._cycle_timer = None

    # ---- start-up ----
    def graph_missing(self) -> List[str]:
        """What the graph lacks before the drives may be enabled (lock-step: every endpoint
        matched, as plant_sim checks: a sample published before a subscription matches is
        lost and the run stalls)."""
        missing = missing_endpoints(GRAPH_TOPICS, OWN_TOPICS, self.count_publishers,
                                    self.count_subscribers) \
            if self.lockstep and self.settings.wait_for_graph is GraphWait.LOCKSTEP else []
        return missing + self.owner.own_endpoints_missing(state_readers(self.scenario),
                                                          clock=self.lockstep)

    def begin(self) -> None:
        """The graph is complete (autostart): configure, then activate."""
        for name, trigger in (('configure', self.trigger_configure),
                              ('activate', self.trigger_activate)):
            if trigger() != TransitionCallbackReturn.SUCCESS:
                return self.finish(f'cia402_driver: {name} failed: {self.transitions.error}')

    # ---- the cycle's inputs ----
    def _on_force_cmd(self, data: bytes) -> None:
        if not self.context.ok():
            return
        if not self.owner.guard.sample_ok():
            return self.foreign_writer()
        reason, t_ns, u = self.owner.check_command(data)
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

    # ---- the DriverPort ----
    def publish_sample(self, fb) -> None:
        owner = self.owner
        owner.k = k = fb.k if fb is not None else self.driver.k
        t_ns = k * self.dt_ns
        owner.send(owner.publish_clock, t_ns)
        if fb is not None:
            owner.send(owner.pub_js.publish,
                       m.JOINT_STATES.encode(t_ns, *fb.position_m, *fb.velocity_m_s))
        self.run.published_at = time.monotonic()

    def start_timer(self) -> None:
        if self._cycle_timer is None:
            self._cycle_timer = self.create_timer(
                1.0 / self.rate_hz, self.run.cycle,
                clock=RosClock(clock_type=ClockType.STEADY_TIME))

    def cycle_started(self, grant) -> None:
        """``cycle: chain``: the chain's samples published on the cycle thread are delivered
        on it."""
        if self.settings.chain:
            self.intra_process.inline_here()
        self.get_logger().info(self.run.cycle_started_text(grant))

    def step_chain(self) -> None:
        self.intra_process.run_inline()

    def stop_cycle(self) -> None:
        self._stop_timer()
        self.hardware.stop_cycle()
        if self.settings.chain and self.intra_process is not None:
            self.intra_process.inline_off()

    def _stop_timer(self) -> None:
        if self._cycle_timer is not None:
            self._cycle_timer.cancel()
            self._cycle_timer = None

    def faults_changed(self, latched: Optional[str]) -> None:
        if latched:
            self.get_logger().error('FAULT latched: ' + latched)
        self.publish_diagnostics()

    def foreign_writer(self) -> None:
        """A sample while /hfd/force_cmd has more than one writer (:meth:`DriverRun.
        refuse_writer`)."""
        problem = self.owner.writer_problem_text()
        self.reject(m.TOPIC_FORCE_CMD, 'foreign_writer')
        self.run.refuse_writer(problem)

    def finish(self, error: Optional[str]) -> None:
        """End the run (the cycle stops; the drives stay as the last cycle left them)."""
        self.stop_cycle()
        self.owner.end(error)

    def watch(self, now: float) -> None:
        owner = self.owner
        self.run.watch(now, owner.watchdog_ticks, owner.since_command_s(now),
                       owner.guard.writer_problem)

    def publish_diagnostics(self) -> None:
        if self.context.ok():
            st = self.counters.status(self.get_name())
            message = self.run.fault_message()
            if message:
                st.level, st.message = DiagnosticStatus.ERROR, message
            st.values += key_values(self.owner.diagnostics() + self.hardware.status_values())
            self.owner.send(self._diag_pub.publish,
                            diagnostic_array([st], self.get_clock().now().to_msg()))

    def publish_cycle_diagnostics(self) -> None:
        """The cycle's window on /diagnostics and /hfd/diagnostics, as controller_manager
        reports its loop (periodicity, execution time, overruns)."""
        status = self.hardware.cycle_status()
        if status is not None and self.context.ok():
            array = diagnostic_array([status_of(f'{self.get_name()}: cycle', *status,
                                                hardware_id='cia402')],
                                     self.get_clock().now().to_msg())
            for pub in (self._ros_diag_pub, self._diag_pub):
                self.owner.send(pub.publish, array)

    def destroy_node(self) -> None:
        """Torque 0, drives disabled, bus closed (also after SIGINT/SIGTERM), then destroy."""
        try:
            self._stop_timer()
            self.run.shutdown()
            text = self.run.stopped_text(not (self.owner.finished.done() or self.context.ok()))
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
        self.owner.created -= process_age_s()


def _run(node: Cia402DriverNode, executor: Any) -> int:
    spin_until_done(executor, node.owner.finished, step_s=0.1)
    return 1 if node.owner.error else 0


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
