"""The per-sample interfaces of the loop's blocks (typing Protocols, checked at run time).

The offline loop (:mod:`.simulation`), the nodes and the runners' recording wrappers call the
blocks only through these methods; :mod:`.factory` builds one of each from a scenario. Units:
forces [N], positions [m], velocities [m/s], accelerations [m/s²], ``k`` the sample index.
"""
from __future__ import annotations

from typing import Optional, Protocol, Sequence, Tuple, runtime_checkable


@runtime_checkable
class Block(Protocol):
    """A block with state: ``reset()`` returns it to its state before sample 0."""

    def reset(self) -> None: ...


@runtime_checkable
class Plant(Block, Protocol):
    """``output()`` = ``z[k]`` = ``(z1, z2, ż1, ż2)``; ``update(u1, u2, d)`` integrates to k+1
    with the forces and the cut force ``d`` held over the sample."""

    def output(self) -> Tuple[float, float, float, float]: ...

    def update(self, u1: float, u2: float, d: float) -> None: ...


@runtime_checkable
class Trajectory(Protocol):
    """``sample(k)`` = ``(y_d, v_d, a_d)`` of sample k (at rest after the move)."""

    def sample(self, k: int) -> Tuple[float, float, float]: ...


@runtime_checkable
class Controller(Block, Protocol):
    """The nominal controller: ``step_z(y_d, v_d, a_d, z) -> (u0_1, u0_2)`` [N] with the whole
    ``z[k]``. Capabilities: ``full_state`` False means it reads only ``z2`` and also offers
    ``step(y_d, v_d, a_d, z2)`` (Table 3.1, the loop's per-sample call); True is a Ch. 2 state
    feedback, called through ``step_z``. ``null_motion`` (not None) tracks the motion the
    allocation adds and takes the applied ``u[k]`` in ``applied`` after each sample."""

    @property
    def full_state(self) -> bool: ...

    @property
    def null_motion(self) -> Optional[Plant]: ...

    def step_z(self, y_d: float, v_d: float, a_d: float,
               z: Sequence[float]) -> Tuple[float, float]: ...


@runtime_checkable
class Allocator(Block, Protocol):
    """``output(z)`` = ``v[k]`` from the state after sample k−1 (and, where ``needs_state``,
    the plant state ``z[k]``); ``update(...)`` advances with sample k; ``proxy`` = the last
    ``(u_D0, u_D)`` [√W]; ``kind`` one of the scenario's allocator names. ``needs_state``: the
    caller passes ``z[k]`` to ``output`` (and the plant waits for its ``/hfd/joint_states``)."""

    @property
    def kind(self) -> str: ...

    @property
    def proxy(self) -> Tuple[float, float]: ...

    @property
    def needs_state(self) -> bool: ...

    def output(self, z: Optional[Sequence[float]] = None) -> float: ...

    def update(self, u0_1: float, u0_2: float, u1: float, u2: float, v_applied: float,
               z: Optional[Sequence[float]] = None) -> None: ...


@runtime_checkable
class Saturation(Block, Protocol):
    """``step(u0_1, u0_2, v) -> (u1, u2, v_applied)``: the drive forces of sample k through
    the null-space map (and the force limits) and the ``v`` it applied."""

    def step(self, u0_1: float, u0_2: float, v: float) -> Tuple[float, float, float]: ...
