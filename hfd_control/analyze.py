"""Metrics and figures of recorded runs, from their bags alone.

``python -m hfd_control.analyze BAG [BAG...] [--json] [--plot DIR]``

Each bag recorded by ``python -m hfd_sim.run --record DIR`` carries its run description
(:mod:`hfd_control.bag.run_data`); the signals are read back by sample index ``k = stamp / dt``
from ``/hfd/reference`` (y_d), ``/hfd/joint_states`` (z), ``/hfd/nominal_force`` (u0),
``/hfd/force_cmd`` (u), ``/hfd/allocation`` and ``/hfd/allocation_applied`` (v, v̂),
``/hfd/proxy`` (u_D0, u_D) and ``/hfd/disturbance`` (d), and the metrics are computed by the same
function as the run's own JSON (:func:`hfd_control.core.simulation.run_metrics`), so they agree
to rounding. Keys that are not signals: ``wall_s`` is the span of the receive times of
``/hfd/force_cmd`` [s]; ``K_AL`` comes from the scenario's allocator design;
``infeasible_samples`` and the raw-limit counters from the saturation node's last
``/hfd/diagnostics`` status, else the run description (an offline bag), else ``None``.

``--plot DIR`` writes ``fig_3_7_error_forces.png`` (tracking error, u1, u2 over time, one line per
bag; like thesis Fig. 3.7) and ``fig_3_8_force_spectra.png`` (amplitude spectra of u1 and u2;
like Fig. 3.8).

Topics, channels and codecs come from :mod:`hfd_control.contract`: reading a bag needs no rclpy
(a message the contract's codec does not take as is is decoded by
:func:`hfd_control.bag.reader.deserialize`).
"""
from __future__ import annotations

import argparse
import json
import math
import sys
import time
from pathlib import Path
from typing import Any, NamedTuple, TextIO

import numpy as np

from hfd_control import contract as c
from hfd_control.bag.errors import BagError, BagReadError
from hfd_control.bag.reader import BagReader, deserialize
from hfd_control.bag.run_data import scenario_from_run_data

#: topic -> (SampleLog array, column offset) of each signal read back
_ARRAYS: dict[str, tuple[str, int]] = {
    c.TOPIC_REFERENCE: ('y_d', 0),
    c.TOPIC_JOINT_STATES: ('z', 0),
    c.TOPIC_NOMINAL_FORCE: ('u0', 0),
    c.TOPIC_FORCE_CMD: ('u', 0),
    c.TOPIC_ALLOCATION: ('v', 0),
    c.TOPIC_ALLOCATION_APPLIED: ('v', 1),
    c.TOPIC_PROXY: ('proxy', 0),
    c.TOPIC_DISTURBANCE: ('d', 0),
}
#: topic -> (first JointState field of the contract, number of values, SampleLog array, column)
SIGNALS: dict[str, tuple[str, int, str, int]] = {
    topic: (next(iter(c.TOPICS[topic].fields)), len(c.TOPICS[topic].names), name, col)
    for topic, (name, col) in _ARRAYS.items()}
#: topic -> (contract codec, SampleLog array, first column): no message objects
_FAST: dict[str, tuple[c.JointStateCodec, str, int]] = {
    topic: (c.CODECS[topic], name, col) for topic, (name, col) in _ARRAYS.items()}
REQUIRED = (c.TOPIC_REFERENCE, c.TOPIC_JOINT_STATES, c.TOPIC_FORCE_CMD)


class Progress:
    """A one-line progress bar on stderr, shown only once a task runs longer than ``after_s``."""

    def __init__(self, total: int, label: str, stream: TextIO = sys.stderr,
                 after_s: float = 2.0, every_s: float = 0.5) -> None:
        self.total, self.label, self.stream = max(total, 1), label, stream
        self.t0 = time.monotonic()
        self.after_s, self.every_s = after_s, every_s
        self._next = self.t0 + after_s
        self._shown = False

    def update(self, done: int) -> None:
        now = time.monotonic()
        if now < self._next:
            return
        self._next = now + self.every_s
        frac = min(done / self.total, 1.0)
        bar = '#' * int(30 * frac)
        self.stream.write(f'\r{self.label} [{bar:<30}] {100 * frac:5.1f} % '
                          f'({now - self.t0:.0f} s)')
        self.stream.flush()
        self._shown = True

    def close(self) -> None:
        if self._shown:
            self.stream.write(f'\r{self.label} [{"#" * 30}] 100.0 % '
                              f'({time.monotonic() - self.t0:.0f} s)\n')
            self.stream.flush()


class BagRun(NamedTuple):
    """One run read back from its bag."""

    path: Path
    scenario: Any
    log: Any                 # hfd_control.core.simulation.SampleLog
    wall_s: float | None     # receive-time span of /hfd/force_cmd [s]
    counters: dict[str, Any]   # the saturation handler's: core.simulation.SATURATION_COUNTERS

    @property
    def label(self) -> str:
        limit = self.scenario.saturation.force_limit
        return self.scenario.allocator + ('' if limit is None else f' ±{limit:g} N')


def load_run(path: str | Path, progress: bool = True) -> BagRun:
    """Read the run of bag ``path`` into a ``SampleLog`` (one row per sample k).

    Raises:
        BagReadError: no run description, a required topic missing, or a sample missing or
            recorded twice.
    """
    from hfd_control.core.simulation import SampleLog

    with BagReader(path) as bag:
        sc = scenario_from_run_data(bag.run_data())
        n = sc.n_steps
        dt_ns = round(sc.dt * 1e9)
        arrays = {'y_d': np.full(n, np.nan), 'z': np.full((n, 4), np.nan),
                  'u0': np.full((n, 2), np.nan), 'u': np.full((n, 2), np.nan),
                  'v': np.full((n, 2), np.nan), 'proxy': np.full((n, 2), np.nan),
                  'd': np.full(n, np.nan)}
        counts = {t: np.zeros(n, dtype=np.int64) for t in SIGNALS}
        present = set(bag.topics())
        missing = [t for t in REQUIRED if t not in present]
        if missing:
            raise BagReadError(f'{path}: required topic(s) {missing} not in the bag')
        wanted = [t for t in SIGNALS if t in present] + [c.TOPIC_DIAGNOSTICS]
        bar = Progress(bag.message_count(wanted), f'reading {Path(path).name}') \
            if progress else None
        u_times: list[int] = []
        from hfd_control.core.simulation import counters_from_values
        counters = None
        for i, raw in enumerate(bag.messages(wanted)):
            if bar is not None and i % 2000 == 0:
                bar.update(i)
            if raw.topic in _FAST:                 # the nodes' codec: no message objects
                codec, name, col = _FAST[raw.topic]
                reason, stamp, values = codec.decode(raw.data)
                if reason is None:
                    k, rest = divmod(stamp, dt_ns)
                    if rest or not 0 <= k < n:
                        continue
                    target = arrays[name]
                    if target.ndim == 1:
                        target[k] = values[0]
                    else:
                        target[k, col:col + len(values)] = values
                    if raw.topic == c.TOPIC_FORCE_CMD:
                        u_times.append(raw.log_time)
                    counts[raw.topic][k] += 1
                    continue
            msg = deserialize(raw)                 # anything the codec does not take as is
            if raw.topic == c.TOPIC_DIAGNOSTICS:
                for status in msg.status:
                    if status.name == c.status_name('saturation'):
                        counters = counters_from_values(c.parse_status(status))
                continue
            stamp = msg.header.stamp.sec * 1_000_000_000 + msg.header.stamp.nanosec
            k, rest = divmod(stamp, dt_ns)
            if rest or not 0 <= k < n:
                continue
            field, width, name, col = SIGNALS[raw.topic]
            values = getattr(msg, field)
            target = arrays[name]
            if target.ndim == 1:
                target[k] = values[0]
            else:
                target[k, col:col + width] = values[:width]
            if raw.topic == c.TOPIC_JOINT_STATES:
                target[k, 2:4] = msg.velocity[:2]
            if raw.topic == c.TOPIC_FORCE_CMD:
                u_times.append(raw.log_time)
            counts[raw.topic][k] += 1
        if bar is not None:
            bar.close()
        if counters is None:                       # an offline bag: stored with the run
            stored = bag.run_data()
            counters = counters_from_values({k[4:]: v for k, v in stored.items()
                                             if k.startswith('hfd.')})
    for topic in REQUIRED:
        bad = np.flatnonzero(counts[topic] != 1)
        if bad.size:
            raise BagReadError(f'{path}: {topic} has {counts[topic][bad[0]]} message(s) for '
                               f'sample {bad[0]} ({bad.size} samples not exactly once)')
    log = SampleLog(t=np.arange(n) * sc.dt, **arrays)
    wall = (max(u_times) - min(u_times)) * 1e-9 if u_times else None
    return BagRun(Path(path), sc, log, wall, counters)


def run_metrics(run: BagRun) -> dict[str, Any]:
    """The run's JSON metrics from its bag (same keys as ``hfd_sim.run``'s JSON, assembled by
    the same :func:`hfd_control.core.simulation.run_metrics`; no allocator counters)."""
    from hfd_control.core.allocator_design import design_pb
    from hfd_control.core.choices import AllocatorKind
    from hfd_control.core.simulation import run_metrics as assemble

    sc = run.scenario
    k_al = design_pb(sc.plant, sc.motors, sc.pb).k_al if sc.allocator == AllocatorKind.PB else None
    return assemble(sc, run.log, run.wall_s, run.counters, k_al=k_al)


def plot_runs(runs: list[BagRun], outdir: str | Path) -> list[Path]:
    """Write the Fig. 3.7- and Fig. 3.8-like PNGs of ``runs`` into ``outdir``; their paths."""
    import matplotlib
    matplotlib.use('Agg')
    import matplotlib.pyplot as plt

    outdir = Path(outdir)
    outdir.mkdir(parents=True, exist_ok=True)
    fig, axes = plt.subplots(3, 1, sharex=True, figsize=(8, 7))
    for run in runs:
        log = run.log
        axes[0].plot(log.t, (log.y_d - log.z[:, 1]) * 1e6, lw=0.6, label=run.label)
        axes[1].plot(log.t, log.u[:, 0], lw=0.6, label=run.label)
        axes[2].plot(log.t, log.u[:, 1], lw=0.6, label=run.label)
    for ax, ylabel in zip(axes, ('tracking error e [µm]', 'SD force u1 [N]',
                                 'LMD force u2 [N]')):
        ax.set_ylabel(ylabel)
        ax.grid(True, lw=0.3)
    axes[0].legend(loc='upper right', fontsize='small')
    axes[-1].set_xlabel('time t [s]')
    fig.suptitle('Tracking error and drive forces (cf. thesis Fig. 3.7)')
    fig.tight_layout()
    fig37 = outdir / 'fig_3_7_error_forces.png'
    fig.savefig(fig37, dpi=120)
    plt.close(fig)

    fig, axes = plt.subplots(2, 1, sharex=True, figsize=(8, 6))
    for run in runs:
        dt = run.scenario.dt
        n = len(run.log.t)
        freq = np.fft.rfftfreq(n, dt)[1:]
        for ax, col in zip(axes, (0, 1)):
            amp = 2.0 / n * np.abs(np.fft.rfft(run.log.u[:, col]))[1:]
            ax.loglog(freq, amp, lw=0.6, label=run.label)
    for ax, ylabel in zip(axes, ('|U1(f)| [N]', '|U2(f)| [N]')):
        ax.set_ylabel(ylabel)
        ax.grid(True, which='both', lw=0.3)
    axes[0].legend(loc='upper right', fontsize='small')
    axes[-1].set_xlabel('frequency f [Hz]')
    fig.suptitle('Amplitude spectra of the drive forces (cf. thesis Fig. 3.8)')
    fig.tight_layout()
    fig38 = outdir / 'fig_3_8_force_spectra.png'
    fig.savefig(fig38, dpi=120)
    plt.close(fig)
    return [fig37, fig38]


def _json_value(value: Any) -> Any:
    if isinstance(value, float) and not math.isfinite(value):
        return str(value)
    if isinstance(value, np.generic):
        return value.item()
    return value


def main(argv: list[str] | None = None) -> int:
    """Command line (see module doc); exit 1 on an unreadable bag."""
    parser = argparse.ArgumentParser(prog='python -m hfd_control.analyze',
                                     description='Metrics and figures of runs from their bags.')
    parser.add_argument('bags', nargs='+', help='bag directories (or .mcap files)')
    parser.add_argument('--json', action='store_true',
                        help='print the metrics as JSON (an object for one bag, else a list)')
    parser.add_argument('--plot', metavar='DIR', help='write the PNG figures into DIR')
    parser.add_argument('--no-progress', action='store_true', help='no progress bar')
    args = parser.parse_args(argv)
    from hfd_control.bag.lti_bag import is_lti_bag, lti_bag_metrics, load_lti_run
    runs, results, lti = [], [], []
    for bag in args.bags:
        try:
            if is_lti_bag(bag):            # a generic LTI plant (thesis §4.4): Table 4.1
                res = lti_bag_metrics(load_lti_run(bag))
                results.append(res)
                lti.append((bag, res))
                continue
            run = load_run(bag, progress=not args.no_progress)
        except (BagError, OSError) as exc:
            print(f'{bag}: {exc}', file=sys.stderr)
            return 1
        runs.append(run)
        results.append({k: _json_value(v) for k, v in run_metrics(run).items()})
    if args.json:
        print(json.dumps(results[0] if len(results) == 1 else results, indent=2))
    else:
        for bag, res in lti:
            print(f'{bag}: {res["scenario"]} (lti), {res["allocator"]}, {res["steps"]} samples '
                  f'at {1 / res["dt_s"]:g} Hz, {sum(res["messages"].values())} messages')
            print(f'  max|Δy| {res["max_dy"]:.3g} (vs the offline run without allocation), '
                  f'P̄_total {res["P_bar_total_W"]:.4g} W, '
                  + ', '.join(f'P{i + 1} {p:.4g} W' for i, p in enumerate(res['P_W']))
                  + f', P_total {res["P_total_W"]:.4g} W (steady state)')
        for run, res in zip(runs, results):
            print(f'{run.path}: {run.label}, {res["steps"]} samples at {res["rate_hz"]:g} Hz, '
                  f'seed {res["seed"]}')
            print(f'  max err {res["max_err_um"]:.4g} um, RMS err {res["rms_err_um"]:.4g} um, '
                  f'P1 {res["P1_W"]:.4g} W, P2 {res["P2_W"]:.4g} W, '
                  f'P_total {res["P_total_W"]:.4g} W, P_opt {res["P_opt_W"]:.4g} W')
    if args.plot and lti:
        print('--plot: the figures are of the feed drive; lti bags are not plotted '
              '(python -m hfd_control.mimo --plot draws Fig. 4.3-4.5)', file=sys.stderr)
    if args.plot and runs:
        for path in plot_runs(runs, args.plot):
            print(f'wrote {path}', file=sys.stderr)
    return 0


if __name__ == '__main__':
    sys.exit(main())
