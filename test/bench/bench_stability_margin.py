"""Benchmark: stability margins of the allocators against the machine (issue 18). Figures, not
assertions.

Per allocator (none = the nominal loop itself, pb, optimal; designed on the model, thesis
Table 2.1) and per plant parameter: the smallest relative decrease and increase of the
*machine's* parameter that makes the loop diverge (core.robust.stability_margin: bisection on
the log of the scale, 5 steps, runs of the reference scenario cut to 2.5 s, cut on, raw limits
off (a clamped unstable loop only rings); divergence: |e| > 0.25 mm or |u| > 1e5 N). ``>``
marks a margin beyond the range searched (-98 % / x50). A figure is the largest change seen
stable; in brackets the change at which the bisection saw it diverge.

Run: ``.venv/bin/python test/bench/bench_stability_margin.py [ALLOCATOR ...]`` (~2-4 min each).
"""
import sys
import time

from hfd_control.core.robust import MARGIN_PARAMS, stability_margin
from hfd_control.core.scenario import load_scenario

LO, HI, STEPS, SECONDS = 0.02, 50.0, 5, 2.5


def main(allocators) -> None:
    print(f'{"allocator":9s} ' + ' '.join(f'{p:>25s}' for p in MARGIN_PARAMS))
    for alloc in allocators:
        t0 = time.perf_counter()
        sc = load_scenario(allocator=alloc, duration_s=SECONDS)
        res = stability_margin(sc, lo=LO, hi=HI, steps=STEPS)
        cells = []
        for p in MARGIN_PARAMS:
            dec, inc = res[p]['decrease'], res[p]['increase']
            # stable to the figure shown; [..] where it diverged (the bisection's other end)
            d = f'>-{(1 - LO) * 100:.0f}%' if dec is None else \
                f'-{dec * 100:.0f}%[{res[p]["decrease_diverges"] * 100:.0f}]'
            i = f'>+{(HI - 1) * 100:.0f}%' if inc is None else \
                f'+{inc * 100:.0f}%[{res[p]["increase_diverges"] * 100:.0f}]'
            cells.append(f'{d:>12s}/{i:>12s}')
        print(f'{alloc:9s} ' + ' '.join(cells) + f'   ({time.perf_counter() - t0:.0f} s)',
              flush=True)


if __name__ == '__main__':
    main(sys.argv[1:] or ['none', 'pb', 'optimal'])
