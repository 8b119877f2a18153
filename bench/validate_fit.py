"""Parameter recovery of eyeviewer fit: fit(simulate(P)) against P, over random draws of P.

    python bench/validate_fit.py [--draws 5] [--duration 100] [--recordings 4]

Each draw varies six parameters of the `human` preset (main-sequence slope, drift
walk and persistent drift, tracker noise, PSO overshoot, microsaccade amplitude),
simulates `--recordings` recordings of `--duration` s (ground-truth labels), fits them
together over the `human` preset, and checks whether each true value lies in the estimate's 95 %
bootstrap interval.  Prints the coverage per parameter (target: 90 %), and the
C2ST of simulate(P) against simulate(fit(simulate(P))) over the draws.
"""

from __future__ import annotations

import argparse
import time

import numpy as np

from eyeviewer.analysis.c2st import compare
from eyeviewer.analysis.measure import Labelled
from eyeviewer.fit import fit
from eyeviewer.io.presets import load_preset
from eyeviewer.sim import simulate

KEYS = ("saccade.d_ms_per_deg", "saccade.d0_ms", "saccade.duration_sd",
        "saccade.peak_time_large", "pso.probability", "pso.overshoot_deg",
        "pso.overshoot_exponent", "microsaccade.amplitude_median_deg", "microsaccade.rate_hz",
        "drift.diffusion_deg2_s", "drift.velocity_rms_deg_s", "drift.velocity_tau_s",
        "tracker.sigma_deg", "tracker.session_level_sd", "pso.freq_hz", "pso.damping",
        "blink.rate_per_min", "corrective.gain_mean", "corrective.probability",
        "corrective.latency_mean_ms", "fixation.mean_s", "freeview.amplitude_median_deg")


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--draws", type=int, default=5)
    ap.add_argument("--duration", type=float, default=100.0)
    ap.add_argument("--recordings", type=int, default=4)
    a = ap.parse_args()
    human = load_preset("human")
    rng = np.random.default_rng(0)
    hits = {k: 0 for k in KEYS}
    with_iv = {k: 0 for k in KEYS}
    rel = {k: [] for k in KEYS}
    times = []
    c2st_fix: list[float] = []
    c2st_sac: list[float] = []
    for d in range(a.draws):
        p = human.replace(**{
            "saccade.d_ms_per_deg": float(rng.uniform(2.0, 3.0)),
            "drift.diffusion_deg2_s": float(rng.uniform(0.01, 0.05)),
            "tracker.sigma_deg": float(rng.uniform(0.015, 0.03)),
            "drift.velocity_rms_deg_s": float(rng.uniform(0.2, 0.6)),
            "pso.overshoot_deg": float(rng.uniform(0.1, 0.3)),
            "microsaccade.amplitude_median_deg": float(rng.uniform(0.3, 0.7))})
        recs = [Labelled.from_recording(simulate(a.duration, seed=1000 * d + i, params=p))
                for i in range(a.recordings)]
        t0 = time.perf_counter()
        res = fit(recs, base=human)
        times.append(time.perf_counter() - t0)
        synth = [Labelled.from_recording(simulate(a.duration, seed=50_000 + 100 * d + i,
                                                  params=res.params))
                 for i in range(a.recordings)]
        c = compare(recs, synth)
        c2st_fix.append(c["fixation"].accuracy)
        c2st_sac.append(c["saccade"].accuracy)
        for k in KEYS:
            e = res.estimates.values.get(k)
            g, f = k.split(".")
            true = getattr(getattr(p, g), f)
            if e is None:
                continue
            iv = e.interval()
            with_iv[k] += iv is not None
            hits[k] += bool(iv is not None and iv[0] <= true <= iv[1])
            rel[k].append((e.value - true) / true)
    print(f"{a.draws} draws x {a.recordings} x {a.duration:g} s; fit median "
          f"{np.median(times):.1f} s")
    print(f"{'parameter':38s} {'coverage':>9s} {'median rel. error':>18s}")
    for k in KEYS:
        r = rel[k]
        cov = f"{hits[k]:4d}/{a.draws:<4d}" if with_iv[k] else f"{'no SE':>9s}"
        med = np.median(r) * 100 if r else float("nan")
        print(f"{k:38s} {cov} {med:+17.1f}%")
    print(f"C2ST simulate(P) vs simulate(fit(simulate(P))) over the draws: fixation windows "
          f"median {np.median(c2st_fix):.3f} (range {min(c2st_fix):.3f} to {max(c2st_fix):.3f}), "
          f"saccades median {np.median(c2st_sac):.3f} ({min(c2st_sac):.3f} to "
          f"{max(c2st_sac):.3f}); target <= 0.55")


if __name__ == "__main__":
    main()
