"""Benchmark: eyeviewer.simulate over 1 h of 1000 Hz gaze, against a numpy floor.

The floor is drawing 6 standard normals per output sample with numpy (jitter x,
jitter y, pupil, period, tracker x, tracker y: the random numbers the model
needs).  Both are timed side by side in one run, repeated; medians are printed, and the
ratio of the fastest runs (the floor's time varies most: it allocates 170 MB/h).
Targets: the chapter model <= 3x the floor (issue 2), the ``human`` preset <= 4x
(issue 10).  Also times a streaming ``advance(1/60)`` (target < 1 ms), with the
chapter model and with every component of ``human`` on.

    python bench/bench_sim.py [--repeat 5] [--hours 1]
"""

from __future__ import annotations

import argparse
import statistics
import time

import numpy as np

import eyeviewer
from eyeviewer.io.presets import load_preset
from eyeviewer.sim import InteractiveSource, Simulator


def main() -> None:
    ap = argparse.ArgumentParser()
    ap.add_argument("--repeat", type=int, default=9)
    ap.add_argument("--hours", type=float, default=1.0)
    a = ap.parse_args()
    duration = 3600.0 * a.hours
    n_samples = int(duration * 1000)
    human = load_preset("human")
    sim_t: dict[str, list[float]] = {"chapter": [], "human": []}
    floor_t = []
    eyeviewer.simulate(10.0)  # warm-up (imports, first allocations)
    eyeviewer.simulate(10.0, params=human)
    for i in range(a.repeat):
        rng = np.random.default_rng(i)
        t0 = time.perf_counter()
        z = rng.standard_normal(6 * n_samples)
        floor_t.append(time.perf_counter() - t0)
        del z
        for name, params in (("chapter", None), ("human", human)):
            t0 = time.perf_counter()
            rec = eyeviewer.simulate(duration, seed=i, params=params)
            sim_t[name].append(time.perf_counter() - t0)
            n = len(rec)
            del rec
    mf = statistics.median(floor_t)
    print(f"floor, 6 numpy normals per sample ({6 * n_samples} draws): median {mf:.3f} s "
          f"(min {min(floor_t):.3f}, max {max(floor_t):.3f})")
    for name, target in (("chapter", 3), ("human", 4)):
        ts = sim_t[name]
        ms = statistics.median(ts)
        pair = statistics.median(s / f for s, f in zip(ts, floor_t))
        print(f"simulate {a.hours:g} h at 1000 Hz ({n} samples), {name}: median {ms:.3f} s over "
              f"{a.repeat} runs (min {min(ts):.3f}, max {max(ts):.3f}); ratio to the floor "
              f"{ms / mf:.2f} of the medians, {pair:.2f} median of the pairs, "
              f"{min(ts) / min(floor_t):.2f} of the fastest runs (target <= {target})")

    for name, src, params in (("random", None, None), ("interactive", InteractiveSource(), None),
                              ("human, free viewing", None, human)):
        sim = Simulator(params, seed=1, source=src)
        steps = []
        for k in range(20000):          # 333 s of frames
            if src is not None and k % 30 == 0:
                sim.set_target(float(np.sin(k)) * 10, float(np.cos(k)) * 5)
            t0 = time.perf_counter_ns()
            sim.advance(1 / 60)
            sim.pop_samples()
            steps.append(time.perf_counter_ns() - t0)
        st = np.array(steps) / 1e6
        print(f"streaming advance(1/60) + pop_samples, {name} source: "
              f"median {np.median(st):.3f} ms, p99 {np.percentile(st, 99):.3f} ms, "
              f"max {st.max():.3f} ms (target < 1 ms)")


if __name__ == "__main__":
    main()
