"""Benchmark: eyeviewer.simulate over 1 h of 1000 Hz gaze, against a numpy floor.

The floor is drawing 6 standard normals per output sample with numpy (jitter x,
jitter y, pupil, period, tracker x, tracker y: the random numbers the model
needs).  Both are timed side by side in one run, repeated; medians are printed.
Target (issue 2): simulate <= 3x the floor.  Also times a streaming
``advance(1/60)`` (target < 1 ms).

    python bench/bench_sim.py [--repeat 5] [--hours 1]
"""

from __future__ import annotations

import argparse
import statistics
import time

import numpy as np

import eyeviewer
from eyeviewer.sim import InteractiveSource, Simulator


def main() -> None:
    ap = argparse.ArgumentParser()
    ap.add_argument("--repeat", type=int, default=9)
    ap.add_argument("--hours", type=float, default=1.0)
    a = ap.parse_args()
    duration = 3600.0 * a.hours
    n_samples = int(duration * 1000)
    sim_t, floor_t = [], []
    eyeviewer.simulate(10.0)  # warm-up (imports, first allocations)
    for i in range(a.repeat):
        rng = np.random.default_rng(i)
        t0 = time.perf_counter()
        z = rng.standard_normal(6 * n_samples)
        floor_t.append(time.perf_counter() - t0)
        del z
        t0 = time.perf_counter()
        rec = eyeviewer.simulate(duration, seed=i)
        sim_t.append(time.perf_counter() - t0)
        n = len(rec)
        del rec
    ms, mf = statistics.median(sim_t), statistics.median(floor_t)
    pair = statistics.median(s / f for s, f in zip(sim_t, floor_t))
    print(f"simulate {a.hours:g} h at 1000 Hz ({n} samples), full model: "
          f"median {ms:.3f} s over {a.repeat} runs (min {min(sim_t):.3f}, max {max(sim_t):.3f})")
    print(f"floor, 6 numpy normals per sample ({6 * n_samples} draws): median {mf:.3f} s "
          f"(min {min(floor_t):.3f}, max {max(floor_t):.3f})")
    print(f"ratio simulate / floor: {ms / mf:.2f} of the medians, {pair:.2f} median of the "
          f"paired runs  (target <= 3)")

    for name, src in (("random", None), ("interactive", InteractiveSource())):
        sim = Simulator(seed=1, source=src)
        steps = []
        for k in range(20000):          # 333 s of frames
            if src is not None and k % 30 == 0:
                sim.set_target(float(np.sin(k)) * 10, float(np.cos(k)) * 5)
            t0 = time.perf_counter_ns()
            sim.advance(1 / 60)
            sim.pop_samples()
            steps.append(time.perf_counter_ns() - t0)
        st = np.array(steps) / 1e6
        print(f"streaming advance(1/60) + pop_samples, {name} source: median {np.median(st):.3f} ms, "
              f"p99 {np.percentile(st, 99):.3f} ms, max {st.max():.3f} ms (target < 1 ms)")


if __name__ == "__main__":
    main()
