"""The `human` preset (or any preset) against lookAtPoint_EL: summary table and C2ST.

    python bench/validate_human.py [--preset human] [--data ../shared/data/lookAtPoint_EL]
    python bench/validate_human.py --per-subject

With --per-subject, each real recording is fitted on its own (eyeviewer fit, over
the preset) and resynthesised: one synthetic person per real one, as a user who
fits their participants would do.

Simulates 20 runs of 81 s at 1000 Hz (seeds 101-120: not the seeds 1-5 that the
fit's calibration by resynthesis used, and enough runs to show the spread between
runs that a preset draws, e.g. tracker.session_level_sd, against the real set's five
people), measures both with eyeviewer.analysis (the same code for both), prints
the table of summary statistics with the relative difference, and the classifier
two-sample test on 200 ms fixation windows and on saccades (+40 ms).
"""

from __future__ import annotations

import argparse
import time
from pathlib import Path

from eyeviewer.analysis.c2st import compare
from eyeviewer.analysis.datasets import lookatpoint_set
from eyeviewer.analysis.measure import Labelled, summary
from eyeviewer.io.presets import load_preset
from eyeviewer.sim import simulate

ROWS = [
    ("fix_dur_median_ms", "fixation duration median (ms)"),
    ("fix_dur_q25_ms", "fixation duration 25th pct (ms)"),
    ("fix_dur_q75_ms", "fixation duration 75th pct (ms)"),
    ("sac_amp_median_deg", "saccade amplitude median (deg)"),
    ("sac_under_1deg", "share of saccades under 1 deg"),
    ("sac_dur_median_ms", "saccade duration median (ms)"),
    ("pso_per_saccade", "PSOs per saccade"),
    ("pso_dur_median_ms", "PSO duration median (ms)"),
    ("pso_sample_share", "share of PSO samples"),
    ("peak_time_frac", "time of peak velocity / duration (> 3 deg)"),
    ("ms_gain", "main sequence Vpeak = g A^e: g (deg/s)"),
    ("ms_exponent", "main sequence: e"),
    ("rms_s2s_deg", "RMS sample-to-sample in fixations (deg)"),
    ("std_deg", "STD, central 100 ms of fixations (deg)"),
    ("disp_200ms_deg", "displacement over 200 ms of fixation (deg)"),
    ("psd_slope_2_20", "fixation PSD slope 2-20 Hz"),
    ("psd_slope_20_100", "fixation PSD slope 20-100 Hz"),
    ("blink_per_min", "blinks per minute"),
    ("blink_dur_median_ms", "blink duration median (ms)"),
    ("min_interval_ms", "minimum sample interval (ms)"),
    ("small_sac_per_min", "saccades under 1.5 deg per minute"),
    ("large_sac_per_min", "saccades of 1.5 deg or more per minute"),
    ("small_sac_amp_median", "median amplitude under 1.5 deg"),
    ("after_peak_speed", "peak speed 40 ms after saccades > 2 deg (deg/s)"),
    ("after_back_deg", "swing back 40 ms after saccades > 2 deg (deg)"),
    ("large_sac_amp_median", "median amplitude from 1.5 deg"),
]


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--preset", default="human")
    ap.add_argument("--data", default=str(Path(__file__).resolve().parents[2] / "shared" / "data"
                                          / "lookAtPoint_EL"))
    ap.add_argument("--seeds", type=int, default=20, help="synthetic runs (seeds 101, 102, ...)")
    ap.add_argument("--duration", type=float, default=81.0)
    ap.add_argument("--markdown", action="store_true", help="print the table as Markdown")
    ap.add_argument("--per-subject", action="store_true",
                    help="fit each recording on its own and resynthesise it")
    args = ap.parse_args()
    t0 = time.perf_counter()
    real = lookatpoint_set(args.data)
    params = load_preset(args.preset)
    if args.per_subject:
        from eyeviewer.fit import fit
        synth = [Labelled.from_recording(simulate(float(r.t[-1] - r.t[0]), seed=100 + i * 5 + j,
                                                  params=fp))
                 for i, r in enumerate(real) for fp in [fit([r], params).params]
                 for j in range(1, max(args.seeds // len(real), 1) + 1)]
        args.preset += ", fitted per subject"
    else:
        synth = [Labelled.from_recording(simulate(args.duration, seed=100 + s, params=params))
                 for s in range(1, args.seeds + 1)]
    sr, ss = summary(real), summary(synth)
    print(f"preset {args.preset}: {args.seeds} x {args.duration:g} s against "
          f"{len(real)} lookAtPoint_EL recordings")
    if args.markdown:
        print("| statistic | real | model | difference |\n|---|---|---|---|")
    else:
        print(f"{'statistic':50s} {'real':>9s} {'model':>9s} {'diff':>7s}")
    for key, name in ROWS:
        a, b = sr[key], ss[key]
        rel = (b - a) / abs(a) * 100 if a else float("nan")
        if args.markdown:
            print(f"| {name} | {a:.4g} | {b:.4g} | {rel:+.0f} % |")
        else:
            print(f"{name:50s} {a:9.4g} {b:9.4g} {rel:+6.0f}%")
    res = compare(real, synth)
    for k, r in res.items():
        print(f"C2ST accuracy, {k:9s}: {r}")
    print(f"({time.perf_counter() - t0:.1f} s)")


if __name__ == "__main__":
    main()
