"""The string choices of scenarios, ROS parameters and command lines: one table each.

Every choice is a :class:`enum.StrEnum`: a member *is* its string (``AllocatorKind.PB == 'pb'``,
``f'{AllocatorKind.PB}'`` is ``pb``), so scenario YAML values, ROS parameter values and CLI
spellings are the values below, unchanged. Scenario fields keep the plain string (their
``repr`` goes into bags); code compares against the members. :meth:`Choice.check` is the one
validation, and its message lists the allowed values from the table::

    allocator.kind must be one of none, smb, pb, optimal, got 'lqr'

* :class:`AllocatorKind` — ``allocator.kind``, the ``allocator`` parameter, ``--allocator``;
  :data:`NULL_SPACE_ALLOCATORS` the ones with a dynamic null space (the constraint handler can
  correct them);
* :class:`ForecastKind` — ``allocator.optimal.forecast`` (:mod:`.optimal`);
* :class:`PlanSource` — ``allocator.optimal.plan``, the ``plan`` parameter, ``--plan``
  (:mod:`.optimal`);
* :class:`SaturationObjective` — ``saturation.objective`` (:mod:`.saturation`);
* :class:`BoundMethod` — ``saturation.bound``, ``--bound`` (:mod:`.optimal_bound`);
* :class:`FeedforwardKind`, :class:`FeedbackKind`, :class:`GainSet` — ``controller.feedforward``,
  ``controller.feedback``, ``controller.gains`` (thesis Ch. 2, :mod:`.nominal_ch2`);
  :data:`CONTROLLER_CHOICES` the ``--controller`` / ``controller`` parameter values (the PID or a
  state-feedback gain set);
* :class:`PlantKind`, :class:`Backend`, :class:`Handoff` — ``--plant``, ``--backend`` and
  ``--handoff`` of ``hfd_sim.run``.
"""
from __future__ import annotations

from enum import StrEnum
from typing import Any, Tuple

from .errors import ConfigError


class Choice(StrEnum):
    """Base of the choice tables: the allowed values and the check that names them."""

    @classmethod
    def values(cls) -> Tuple[str, ...]:
        """The allowed values, in table order."""
        return tuple(m.value for m in cls)

    @classmethod
    def check(cls, value: Any, where: str) -> str:
        """``value`` as a plain ``str`` if it is one of the table's, else
        :class:`~.errors.ConfigError` naming ``where`` and the allowed values."""
        if isinstance(value, str) and value in cls.values():
            return str.__str__(value)
        raise ConfigError(f'{where} must be one of {", ".join(cls.values())}, got {value!r}')


class AllocatorKind(Choice):
    """Control allocators (:mod:`.allocators`, :mod:`.optimal`)."""

    NONE = 'none'          # u = u0
    SMB = 'smb'            # static-model-based, eq. (1.15)
    PB = 'pb'              # proxy-based, §3.3-3.4
    OPTIMAL = 'optimal'    # causal LQ preview (beyond the thesis)


#: allocators with a dynamic null space, i.e. the ones the constraint handler can correct
NULL_SPACE_ALLOCATORS: Tuple[AllocatorKind, ...] = (AllocatorKind.PB, AllocatorKind.OPTIMAL)
#: The allocators that read the plant state of every sample (``needs_state``: the plant waits
#: for them on ``/hfd/joint_states``, nodes.time_owner.state_readers).
STATE_ALLOCATORS: Tuple[AllocatorKind, ...] = (AllocatorKind.OPTIMAL,)
#: The allocators that publish a proxy (``u_D0``, ``u_D`` on ``/hfd/proxy``; its energy is a
#: metric of the run).
PROXY_ALLOCATORS: Tuple[AllocatorKind, ...] = (AllocatorKind.PB,)
#: the allocator values as a tuple (``Scenario.allocator``, ``--allocator``)
ALLOCATORS: Tuple[str, ...] = AllocatorKind.values()


class ForecastKind(Choice):
    """How the optimal allocator forecasts u0 (``allocator.optimal.forecast``, :mod:`.optimal`)."""

    AGNOSTIC = 'agnostic'  # the nominal controller identified from its data (any controller)
    MODEL = 'model'        # a model of the Table 3.1 controller (the scenario's controller:)


class PlanSource(Choice):
    """Where the optimal allocator takes the planned move it previews from
    (``allocator.optimal.plan``, :mod:`.optimal`; docs/allocator_node.md)."""

    SCENARIO = 'scenario'  # the scenario's trajectory: (the same run as before the choice)
    TOPIC = 'topic'        # the whole plan, published once on /hfd/plan (latched)
    HOLD = 'hold'          # no plan: r[k] of /hfd/reference, extrapolated (hold_order)


class SaturationObjective(Choice):
    """What the receding-horizon correction minimises (:mod:`.saturation`)."""

    BOUND = 'bound'        # the heat of the correction N δ only
    ENERGY = 'energy'      # the heat of the whole low-passed force


class BoundMethod(Choice):
    """Where the low-passed force bound is held (``saturation.bound``)."""

    HANDLER = 'handler'    # the saturation handler's correction (:mod:`.saturation`, §3.3.3)
    QP = 'qp'              # the optimal allocator's own receding-horizon QP (.optimal_bound)


class FeedforwardKind(Choice):
    """Nominal feedforward of thesis Ch. 2 (:mod:`.feedforward`)."""

    RB = 'rb'              # rigid body, eq. (2.46)
    NEO = 'neo'            # near-energy-optimal, eq. (2.26)


class FeedbackKind(Choice):
    """Nominal feedback of thesis Ch. 2 (:mod:`.nominal_ch2`)."""

    PID = 'pid'            # Table 3.1 PID on z2, eq. (3.38)
    STATE = 'state'        # state feedback on the extended state, eq. (2.30)-(2.31)


class GainSet(Choice):
    """Designed state-feedback gain sets (:mod:`.feedback`, thesis Table 2.4)."""

    FULL = 'full'
    EE_DIRECT = 'ee_direct'
    EE_INDIRECT = 'ee_indirect'


#: ``--controller`` / the ``controller`` parameter: the PID or a state-feedback gain set
CONTROLLER_CHOICES: Tuple[str, ...] = (FeedbackKind.PID.value,) + GainSet.values()


class PlantKind(Choice):
    """The plant of a ROS graph run (``hfd_sim.run --plant``)."""

    SIM = 'sim'            # the plant_sim node
    CIA402 = 'cia402'      # the cia402_driver node with simulated CiA 402 drives


class PlantModel(Choice):
    """The plant a scenario file describes (its ``plant.kind``; the registry of what each kind
    loads, runs, publishes and reads back is :mod:`hfd_control.plant_kinds`)."""

    TWO_MASS = 'two_mass'  # the hybrid feed drive (core.scenario; the files give no plant.kind)
    LTI = 'lti'            # a generic over-actuated LTI plant (core.mimo.scenario, thesis §4.4)


class Backend(Choice):
    """Where a run executes (``hfd_sim.run --backend``)."""

    OFFLINE = 'offline'    # the core loop (core.simulation)
    ROS = 'ros'            # the ROS 2 node graph, lock-step


class Handoff(Choice):
    """How the nodes of one process pass samples (``hfd_sim.run --handoff``,
    docs/realtime_chain.md)."""

    INTRA = 'intra'        # intra-process bus (nodes.intra_process); DDS for other readers
    DDS = 'dds'            # every hop over DDS (as between processes)
