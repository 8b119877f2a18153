"""The fit's HTML report: real against resynthesised, side by side, self-contained."""

from __future__ import annotations

import base64
import html
import io
from pathlib import Path
from typing import TYPE_CHECKING

import numpy as np

from ..analysis.measure import (FIX, PSO, SAC, Labelled, fixation_psd, runs, saccades, summary,
                                velocity)

if TYPE_CHECKING:
    from .api import FitResult


def _png(fig: object) -> str:
    buf = io.BytesIO()
    fig.savefig(buf, format="png", dpi=90, bbox_inches="tight")  # type: ignore[attr-defined]
    return base64.b64encode(buf.getvalue()).decode("ascii")


def resynthesise(result: "FitResult", seed: int = 1) -> list[Labelled]:
    """As many recordings as were fitted, of the same lengths, from the fitted params."""
    from ..sim import simulate
    return [Labelled.from_recording(simulate(float(r.t[-1] - r.t[0]), seed=seed + i,
                                             params=result.params))
            for i, r in enumerate(result.recordings)]


def figures(real: list[Labelled], synth: list[Labelled]) -> dict[str, str]:
    """PNG (base64) of each comparison figure."""
    import matplotlib
    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    out = {}
    sets = (("real", real, "tab:blue"), ("resynthesised", synth, "tab:orange"))
    # main sequence
    fig, ax = plt.subplots(1, 2, figsize=(9, 3.4))
    for name, recs, col in sets:
        s = [x for r in recs for x in saccades(r)]
        a = np.array([x.amplitude for x in s])
        ax[0].loglog(a, [x.peak_velocity for x in s], ".", ms=3, color=col, label=name, alpha=.6)
        ax[1].plot(a, [x.duration_s * 1e3 for x in s], ".", ms=3, color=col, alpha=.6)
    ax[0].set(xlabel="amplitude (deg)", ylabel="peak velocity (deg/s)", title="main sequence")
    ax[1].set(xlabel="amplitude (deg)", ylabel="duration (ms)", xscale="log")
    ax[0].legend()
    out["Main sequence"] = _png(fig)
    plt.close(fig)
    # velocity profiles of saccades of 8-20 deg, normalised
    fig, ax = plt.subplots(1, 2, figsize=(9, 3.2), sharey=True)
    for k, (name, recs, col) in enumerate(sets):
        for r in recs:
            vx, vy = velocity(r)
            sp = np.hypot(vx, vy)
            for x in saccades(r, sp):
                if 8 <= x.amplitude <= 20:
                    seg = sp[x.start:x.stop + 40]
                    t = (np.arange(seg.size)) / max(x.stop - x.start, 1)
                    ax[k].plot(t, seg / x.peak_velocity, color=col, lw=.5, alpha=.4)
        ax[k].set(title=f"{name}: speed / peak (8-20 deg)", xlabel="time / saccade duration")
    out["Velocity profiles (40 samples after the saccade included)"] = _png(fig)
    plt.close(fig)
    # fixation durations and amplitudes
    fig, ax = plt.subplots(1, 2, figsize=(9, 3.2))
    for name, recs, col in sets:
        fd = [(b - a) / r.rate_hz * 1e3 for r in recs for a, b, k in runs(r.label) if k == FIX]
        ax[0].hist(fd, bins=np.geomspace(10, 10000, 40), histtype="step", color=col, label=name,
                   density=True)
        am = [x.amplitude for r in recs for x in saccades(r)]
        ax[1].hist(am, bins=np.geomspace(0.05, 50, 40), histtype="step", color=col, density=True)
    ax[0].set(xscale="log", xlabel="fixation duration (ms)", title="fixation durations")
    ax[1].set(xscale="log", xlabel="saccade amplitude (deg)", title="saccade amplitudes")
    ax[0].legend()
    out["Fixation durations and saccade amplitudes"] = _png(fig)
    plt.close(fig)
    # fixation PSD
    fig, ax = plt.subplots(figsize=(5, 3.4))
    for name, recs, col in sets:
        f, p = fixation_psd(recs)
        if f.size:
            ax.loglog(f[1:], p[1:], color=col, label=name)
    ax.set(xlabel="f (Hz)", ylabel="PSD (deg^2/Hz)", title="fixation PSD (500 ms stretches)")
    ax.legend()
    out["Fixation power spectrum"] = _png(fig)
    plt.close(fig)
    # traces
    fig, ax = plt.subplots(2, 1, figsize=(9, 4.2), sharex=True)
    for k, (name, recs, col) in enumerate(sets):
        r = recs[0]
        n = min(int(4 * r.rate_hz), r.t.size)
        t = r.t[:n] - r.t[0]
        ax[k].plot(t, r.x[:n], color=col, lw=.8, label="x")
        ax[k].plot(t, r.y[:n], color="0.4", lw=.8, label="y")
        for code, c in ((SAC, "red"), (PSO, "gold")):
            m = r.label[:n] == code
            ax[k].plot(t[m], r.x[:n][m], ".", ms=1.5, color=c)
        ax[k].set(ylabel="deg", title=f"{name}: first 4 s (saccades red, PSOs gold)")
    ax[1].set(xlabel="t (s)")
    out["Traces"] = _png(fig)
    plt.close(fig)
    return out


def write_report(result: "FitResult", path: Path, seed: int = 1) -> Path:
    """Write the report (atomically) and return its path."""
    from ..analysis.c2st import compare
    from ..io.atomic import atomic_file
    real = result.recordings
    synth = resynthesise(result, seed)
    sr, ss = summary(real), summary(synth)
    c2 = compare(real, synth)
    figs = figures(real, synth)
    rows = "".join(f"<tr><td>{html.escape(k)}</td><td>{sr[k]:.4g}</td><td>{ss[k]:.4g}</td></tr>"
                   for k in sr)
    est = "".join(f"<li><code>{html.escape(line)}</code></li>" for line in result.summary_lines())
    det = "".join(f"<li>{html.escape(Path(n).name)}: "
                  f"{html.escape(str(d) if d else 'labels from the file')}</li>"
                  for n, d in zip(result.names, result.detection))
    imgs = "".join(f"<h3>{html.escape(t)}</h3><img src='data:image/png;base64,{b}'>"
                   for t, b in figs.items())
    text = f"""<!doctype html><html><head><meta charset="utf-8"><title>eyeviewer fit</title>
<style>body{{font-family:sans-serif;max-width:60em;margin:auto}}td{{padding:0 1em}}
code{{font-size:90%}}</style></head><body>
<h1>eyeviewer fit</h1>
<p>{len(real)} recording(s), {sum(float(r.t[-1] - r.t[0]) for r in real):.0f} s; base preset:
{html.escape(result.base_name)}.</p>
<h2>Segmentation</h2><ul>{det}</ul>
<h2>Classifier two-sample test (real against resynthesised)</h2>
<p>Gradient boosting, 5-fold cross-validation, balanced classes; 0.5 is chance.</p>
<ul><li>200 ms fixation windows: {c2['fixation']}</li>
<li>saccades (+40 ms): {c2['saccade']}</li></ul>
<h2>Summary statistics</h2><table><tr><th>statistic</th><th>real</th><th>resynthesised</th></tr>
{rows}</table>
<h2>Estimates (95 % bootstrap intervals)</h2><ul>{est}</ul>
<h2>Figures</h2>{imgs}
</body></html>
"""
    with atomic_file(path) as tmp:
        tmp.write_text(text, encoding="utf-8")
    return path
