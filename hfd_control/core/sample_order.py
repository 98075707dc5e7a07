"""The offline sample loop: the reference sample order that the ROS node graph reproduces bit
for bit (:mod:`.simulation` documents one sample, runs and measures it).

Below :mod:`.factory` (whose calibration runs this loop) and :mod:`.simulation`: it reads the
blocks of a loop by attribute and imports no block module, so nothing here closes an import
circle.
"""
from __future__ import annotations

from dataclasses import dataclass
from typing import Any, Callable, Optional

import numpy as np


@dataclass
class SampleLog:
    """Signals of one run, one row per sample (SI units)."""

    t: np.ndarray
    y_d: np.ndarray
    z: np.ndarray        # (n, 4): z1, z2, ż1, ż2
    u0: np.ndarray       # (n, 2)
    u: np.ndarray        # (n, 2)
    v: np.ndarray        # (n, 2): v, v̂
    proxy: np.ndarray    # (n, 2): u_D0, u_D
    d: np.ndarray


def run_loop(loop: Any, progress: Optional[Callable[[int, int], None]] = None) -> SampleLog:
    """Run every sample of ``loop`` (a :class:`~.factory.Loop`, or anything with its blocks) in
    the reference order; returns the log."""
    n = loop.n_steps
    t = np.arange(n) * loop.dt
    y_d, z, u0, u, v, proxy = [], [], [], [], [], []
    plant, traj, ctrl = loop.plant, loop.trajectory, loop.controller
    alloc, sat = loop.allocator, loop.saturation
    d = loop.disturbance
    d_list = d.tolist()
    chunk = max(1, n // 20)
    full_state = getattr(ctrl, 'full_state', False)     # Ch. 2 state feedback needs all of z
    applied = getattr(ctrl, 'null_motion', None) is not None and ctrl.applied
    # the optimal allocator's plan source (allocator.optimal.plan): topic takes the
    # trajectory's whole plan before sample 0 (the graph: /hfd/plan), hold r[k] per sample
    if getattr(alloc, 'needs_plan', False):
        alloc.set_plan(traj.plan())
    needs_reference = getattr(alloc, 'needs_reference', False)
    for k in range(n):
        zk = plant.output()
        yd, vd, ad = traj.sample(k)
        if full_state:
            u01, u02 = ctrl.step_z(yd, vd, ad, zk)
        else:
            u01, u02 = ctrl.step(yd, vd, ad, zk[1])
        vk = alloc.output(zk, (yd, vd, ad)) if needs_reference else alloc.output(zk)
        u1, u2, va = sat.step(u01, u02, vk)
        if applied:
            applied(u1, u2)
        alloc.update(u01, u02, u1, u2, va, zk)
        plant.update(u1, u2, d_list[k])
        y_d.append(yd)
        z.append(zk)
        u0.append((u01, u02))
        u.append((u1, u2))
        v.append((vk, va))
        proxy.append(alloc.proxy)
        if progress is not None and (k + 1) % chunk == 0:
            progress(k + 1, n)
    return SampleLog(t=t, y_d=np.array(y_d), z=np.array(z).reshape(-1, 4),
                     u0=np.array(u0).reshape(-1, 2), u=np.array(u).reshape(-1, 2),
                     v=np.array(v).reshape(-1, 2), proxy=np.array(proxy).reshape(-1, 2),
                     d=d.copy())
