"""Benchmark: one million samples through ``Engine.process``.

Run from a virtual environment where ins-py is installed (a release build, as
``pip install ./crates/ins-py`` makes):

    python crates/ins-py/bench/bench_process.py [--samples 1000000] [--repeat 5]

The input is the embedded foot-mounted walk (``data/xio_short_walk_excerpt.csv``)
tiled to the requested length with a continuous time axis. Reported: wall time
of ``Engine.process`` including input checks and the conversion of every output
to numpy arrays (the issue's target is at most 1.5 s for 10^6 samples), the
engine-only time of ``ins-cli``-style stepping for comparison is in
``cargo bench --bench pipeline``; and the wall time of two threads processing
one million samples each at once, against one after the other.
"""

from __future__ import annotations

import argparse
import statistics
import threading
import time
from pathlib import Path

import numpy as np

import ins_py

EXCERPT = Path(__file__).resolve().parents[3] / "data" / "xio_short_walk_excerpt.csv"


def inputs(n: int):
    rec = ins_py.read(EXCERPT)
    reps = -(-n // len(rec))
    dt = float(np.median(np.diff(rec.time)))
    t = np.arange(n) * dt
    g = np.ascontiguousarray(np.tile(rec.gyroscope, (reps, 1))[:n])
    a = np.ascontiguousarray(np.tile(rec.accelerometer, (reps, 1))[:n])
    return t, g, a


def once(t, g, a) -> float:
    e = ins_py.Engine()
    t0 = time.perf_counter()
    traj = e.process(time=t, gyroscope=g, accelerometer=a)
    wall = time.perf_counter() - t0
    assert len(traj) == len(t)
    return wall


def main() -> None:
    p = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    p.add_argument("--samples", type=int, default=1_000_000)
    p.add_argument("--repeat", type=int, default=5)
    args = p.parse_args()
    t, g, a = inputs(args.samples)
    walls = [once(t, g, a) for _ in range(args.repeat)]
    n = args.samples
    best, median = min(walls), statistics.median(walls)
    print(f"Engine.process, {n:,} samples: best {best:.3f} s, median {median:.3f} s "
          f"({n / median / 1e6:.2f} M samples/s), target <= 1.5 s: {'met' if median <= 1.5 else 'MISSED'}")

    spans: list[tuple[float, float]] = [(0.0, 0.0), (0.0, 0.0)]

    def work(k: int) -> None:
        t0 = time.perf_counter()
        once(t, g, a)
        spans[k] = (t0, time.perf_counter())

    t0 = time.perf_counter()
    threads = [threading.Thread(target=work, args=(k,)) for k in (0, 1)]
    for th in threads:
        th.start()
    for th in threads:
        th.join()
    both = time.perf_counter() - t0
    overlap = min(e for _, e in spans) - max(s for s, _ in spans)
    print(f"two threads x {n:,} samples: {both:.3f} s wall together vs {2 * median:.3f} s one after the other; "
          f"calls overlapped for {overlap:.3f} s")


if __name__ == "__main__":
    main()
