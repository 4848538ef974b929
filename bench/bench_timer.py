"""How late a sub-millisecond asyncio timer fires: the default epoll loop against
``spacetime.event_loop``'s (``epoll_wait`` rounds a shorter timeout up to a millisecond).

Each loop sleeps ``--waits`` times for each of 0.1, 0.3 and 0.6 ms and prints the median and
p99 lateness (wall time past the wait), and the ratio default / precise of the medians.

    .venv/bin/python bench/bench_timer.py [--waits 2000]
"""

from __future__ import annotations

import argparse
import asyncio
import time

import numpy as np

from spacetime import event_loop

WAITS_S = (0.0001, 0.0003, 0.0006)


async def lateness(wait_s: float, n: int) -> np.ndarray:
    late = np.empty(n)
    for i in range(n):
        t0 = time.perf_counter()
        await asyncio.sleep(wait_s)
        late[i] = time.perf_counter() - t0 - wait_s
    return late


async def measure(n: int) -> dict[float, np.ndarray]:
    return {w: await lateness(w, n) for w in WAITS_S}


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--waits", type=int, default=2000)
    n = ap.parse_args().waits
    default = asyncio.run(measure(n))
    precise = event_loop.run(measure(n))
    print(f"sub-millisecond timers, {n} waits each (lateness in ms, median / p99):")
    for w in WAITS_S:
        d, p = default[w] * 1e3, precise[w] * 1e3
        print(
            f"  wait {w * 1e3:.1f} ms: default {np.median(d):.3f} / {np.percentile(d, 99):.3f},"
            f" precise {np.median(p):.3f} / {np.percentile(p, 99):.3f},"
            f" default/precise median {np.median(d) / max(np.median(p), 1e-6):.1f}x"
        )
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
