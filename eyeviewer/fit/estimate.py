"""Estimating the model's parameters from labelled recordings.

Each estimator measures one component from the events it concerns, the same
way :mod:`eyeviewer.analysis.measure` measures them, and is bootstrapped over
those events for a standard error.  Parameters a recording cannot determine
(too few events, or not separable from others with these data) keep the base
preset's value and are listed as such.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from typing import Any, Callable

import numpy as np

from ..analysis.measure import (BLINK, FIX, Labelled, after_swing, rank_correlation, runs,
                                saccades, velocity_pairs, window_rows)
from ..sim.params import COLOURED_RATIO, Params, field_info

#: saccades below this amplitude (deg) are microsaccades or corrective saccades
SMALL_DEG = 1.5
#: a saccade within this time (s) after one at least twice its size, in its direction,
#: corrects it
CORRECTIVE_WINDOW_S = 0.5
MIN_SACCADES = 20
#: the fixation windows of the persistent drift and the noise floor (the C2ST's)
WINDOW_S = 0.2
#: a noise floor whose log-log slope over 0.15-0.45 of the rate is within this of 0 is white
WHITE_SLOPE = 0.3


@dataclass
class Estimate:
    """One fitted parameter: value, bootstrap SE, events used, and how it was got."""
    value: Any
    se: float | None
    n: int
    how: str

    def interval(self) -> tuple[float, float] | None:
        if self.se is None or not isinstance(self.value, (int, float)):
            return None
        return (self.value - 1.96 * self.se, self.value + 1.96 * self.se)


@dataclass
class Estimates:
    values: dict[str, Estimate] = field(default_factory=dict)
    kept: dict[str, str] = field(default_factory=dict)     # dotted -> why kept at the base

    def set(self, dotted: str, value: Any, se: float | None, n: int, how: str) -> None:
        info = field_info(dotted)
        if "range" in info and isinstance(value, float):
            lo, hi = info["range"]
            if not math.isfinite(value):
                self.kept[dotted] = f"estimate not finite ({how})"
                return
            if not lo <= value <= hi:
                value = min(max(value, lo), hi)
                how += f"; clamped to the allowed {lo:g} to {hi:g}"
        self.values[dotted] = Estimate(value, se, n, how)

    def keep(self, dotted: str, why: str) -> None:
        self.kept[dotted] = why


def _boot(items: list[Any] | np.ndarray, fn: Callable[[Any], float], rng: np.random.Generator,
          n_boot: int = 100) -> tuple[float, float]:
    """``fn(items)`` and its bootstrap SE over resampled items."""
    arr = np.asarray(items, dtype=object) if not isinstance(items, np.ndarray) else items
    est = float(fn(arr))
    if len(arr) < 3:
        return est, float("nan")
    reps = [float(fn(arr[rng.integers(0, len(arr), len(arr))])) for _ in range(n_boot)]
    reps = [r for r in reps if math.isfinite(r)]
    return est, float(np.std(reps)) if len(reps) > 2 else float("nan")


@dataclass
class _Sac:
    rec: int
    start: int
    stop: int
    t0: float
    t1: float
    amp: float
    dx: float
    dy: float
    dur_ms: float
    vpk: float
    tpk: float
    pso_len: int
    overshoot: float
    kind: str = "primary"        # primary, corrective, micro


def _collect(recs: list[Labelled]) -> list[_Sac]:
    out = []
    for k, rec in enumerate(recs):
        fs = rec.rate_hz
        for m in saccades(rec):
            a, b = m.start, m.stop
            dx, dy = rec.x[b - 1] - rec.x[a], rec.y[b - 1] - rec.y[a]
            ov = float("nan")
            if m.pso_after:
                e = min(b + m.pso_after, rec.t.size) - 1
                u = (dx, dy) / np.hypot(dx, dy) if m.amplitude > 0 else (1.0, 0.0)
                ov = float((rec.x[b - 1] - rec.x[e]) * u[0] + (rec.y[b - 1] - rec.y[e]) * u[1])
            out.append(_Sac(k, a, b, float(rec.t[a]), float(rec.t[b - 1]) + 1 / fs, m.amplitude,
                            float(dx), float(dy), m.duration_s * 1e3, m.peak_velocity,
                            m.peak_time_frac, m.pso_after, ov))
    # classify: a saccade shortly after a larger one (at least twice its size), in
    # its direction, corrects it; other saccades under SMALL_DEG are microsaccades
    for i, s in enumerate(out):
        p = out[i - 1] if i > 0 else None
        if p is not None and p.rec == s.rec and s.t0 - p.t1 < CORRECTIVE_WINDOW_S \
                and s.amp <= 0.5 * p.amp and p.kind == "primary":
            cos = (s.dx * p.dx + s.dy * p.dy) / max(s.amp * p.amp, 1e-12)
            if cos > 0.5:
                s.kind = "corrective"
                continue
        if s.amp < SMALL_DEG:
            s.kind = "micro"
    return out


def _moments(x: np.ndarray) -> tuple[float, float]:
    return float(np.mean(x)), float(np.std(x))


def estimate(recs: list[Labelled], base: Params, seed: int = 0) -> tuple[Params, Estimates]:
    """Fit ``base``'s parameters to labelled recordings; return the params and the estimates."""
    rng = np.random.default_rng(seed)
    est = Estimates()
    total_s = float(sum(r.t[-1] - r.t[0] for r in recs))
    # ----- sampling clock
    dts = np.concatenate([np.diff(r.t) for r in recs])
    period = float(np.median(dts))
    est.set("sampling.rate_hz", float(round(1.0 / period, 6)), None, dts.size,
            "1 / median sample interval")
    # gaps in the timestamps are data losses (fitted below), not clock jitter
    dts = dts[dts < 1.5 * period]
    jit = float(1.4826 * np.median(np.abs(dts - period))) if dts.size else 0.0
    if jit == 0.0 and dts.size:
        jit = float(np.std(dts - period))
    if jit < 0.05 * period:
        est.set("sampling.clock", "grid", None, dts.size,
                f"intervals steady (SD {jit * 1e3:.3g} ms): a jittered grid")
        est.set("sampling.jitter_ms", min(jit / math.sqrt(2) * 1e3, 0.25 * period * 1e3),
                None, dts.size, "SD of the intervals / sqrt 2")
    else:
        est.set("sampling.clock", "chapter", None, dts.size, "irregular intervals")
        est.set("sampling.period_sd_ms", jit * 1e3, None, dts.size, "SD of the intervals")
    # ----- resolution: the step the reported gaze is rounded to (the smallest common
    # step of the sample-to-sample differences, if they all lie on one grid)
    diffs = np.concatenate([np.abs(np.diff(r.x[np.isfinite(r.x)])) for r in recs])
    diffs = diffs[(diffs > 1e-9) & (diffs < 0.5)]
    if diffs.size > 1000:
        step = float(np.percentile(diffs, 0.5))
        q = diffs / step
        if step > 1e-5 and np.mean(np.abs(q - np.round(q)) < 0.05) > 0.95:
            est.set("tracker.resolution_deg", float(np.median(diffs[np.round(q) == 1])), None,
                    diffs.size, "the step all sample-to-sample differences are multiples of")
    sacs = _collect(recs)
    prim = [s for s in sacs if s.kind == "primary"]
    micro = [s for s in sacs if s.kind == "micro"]
    # ----- main sequence and profile
    # the model's main sequence is in the amplitude without the PSO's overshoot (the
    # measured saccade ends at the overshoot's peak)
    ms = np.array([(s.amp - (s.overshoot if s.overshoot > 0 else 0.0), s.dur_ms)
                   for s in sacs if 0.3 <= s.amp <= 40]).reshape(-1, 2)
    if len(ms) >= MIN_SACCADES:

        def slope(a: np.ndarray) -> float:
            a = np.stack(list(a)) if a.dtype == object else a
            return float(np.polyfit(a[:, 0], a[:, 1], 1)[0])

        def icpt(a: np.ndarray) -> float:
            a = np.stack(list(a)) if a.dtype == object else a
            return float(np.polyfit(a[:, 0], a[:, 1], 1)[1])
        rows = np.empty(len(ms), dtype=object)
        rows[:] = list(ms)
        v, se = _boot(rows, slope, rng)
        est.set("saccade.d_ms_per_deg", v, se, len(ms), "least squares duration on amplitude")
        v, se = _boot(rows, icpt, rng)
        est.set("saccade.d0_ms", v, se, len(ms), "least squares duration on amplitude")
        est.set("saccade.main_sequence", "linear", None, len(ms), "duration law")
        d_, d0_ = np.polyfit(ms[:, 0], ms[:, 1], 1)
        pred = np.maximum(d_ * ms[:, 0] + d0_, 1e-3)
        resid = np.log(ms[:, 1] / pred)
        quant = np.mean((1e3 / recs[0].rate_hz / ms[:, 1]) ** 2) / 12   # rounding to samples
        v, se = _boot(resid, lambda a: math.sqrt(max(float(np.var(a.astype(float))) - quant,
                                                     0.0)), rng)
        est.set("saccade.duration_sd", v, se, len(ms),
                "SD of log duration about the main sequence, less sample rounding")
        tpk = np.array([s.tpk for s in sacs if s.amp > 3])
        if tpk.size >= 10:
            v, se = _boot(tpk, lambda a: float(np.median(a.astype(float))), rng)
            est.set("saccade.peak_time_large", v, se, tpk.size,
                    "median time of peak / duration of saccades over 3 deg (then calibrated)")
            est.set("saccade.profile", "skewed", None, tpk.size, "velocity profiles skewed"
                    if v < 0.47 else "kept skewed (near symmetric)")
        else:
            est.keep("saccade.peak_time_large", f"{tpk.size} saccades over 3 deg (need 10)")
        pf = np.array([s.vpk * s.dur_ms * 1e-3 / s.amp for s in sacs if s.amp > 3])
        if pf.size >= 10:
            # a + b of the beta velocity from its peak factor (Vpeak D / A); the
            # Savitzky-Golay speed under-reads sharp peaks, as it does in the data
            from ..sim.saccade import beta_peak_factor, skew_shape
            m = float(np.median(pf))
            shapes = np.linspace(3.0, 20.0, 69)
            tp = est.values.get("saccade.peak_time_large")
            tl = tp.value if tp else base.saccade.peak_time_large
            fac = np.array([beta_peak_factor(*skew_shape(20.0, tl, base.saccade.skew_scale_deg,
                                                         sh)) for sh in shapes])
            sh = float(np.interp(m, fac, shapes))
            est.set("saccade.profile_shape", sh, None, pf.size,
                    f"peak factor Vpeak D / A = {m:.2f} (median of saccades over 3 deg)")
    else:
        for key in ("saccade.d_ms_per_deg", "saccade.d0_ms", "saccade.peak_time_large"):
            est.keep(key, f"{len(ms)} saccades of 0.3 to 40 deg (need {MIN_SACCADES})")
    # ----- PSOs
    if len(sacs) >= MIN_SACCADES:
        flags = np.array([s.pso_len > 0 for s in sacs], dtype=float)
        v, se = _boot(flags, lambda a: float(np.mean(a.astype(float))), rng)
        est.set("pso.probability", v, se, flags.size, "share of saccades with a PSO after")
        withp = [s for s in sacs if s.pso_len > 0 and s.overshoot > 0.005]
        if len(withp) >= MIN_SACCADES:
            fs = recs[0].rate_hz
            dur = np.array([s.pso_len / fs * 1e3 for s in withp])
            v, se = _boot(dur, lambda a: float(np.median(a.astype(float))), rng)
            est.set("pso.duration_ms", v, se, dur.size, "median PSO length")
            # the law is in the amplitude without the overshoot (the measured run ends
            # at the overshoot's peak)
            la = np.log([max(s.amp - s.overshoot, 0.05) for s in withp])
            lo = np.log([s.overshoot for s in withp])
            pairs = np.empty(len(withp), dtype=object)
            pairs[:] = list(np.stack([la, lo], axis=1))

            def fitp(a: np.ndarray) -> np.ndarray:
                a = np.stack(list(a))
                return np.polyfit(a[:, 0], a[:, 1], 1)
            v, se = _boot(pairs, lambda a: float(fitp(a)[0]), rng)
            est.set("pso.overshoot_exponent", v, se, len(withp),
                    "log overshoot on log amplitude: slope")
            v, se = _boot(pairs, lambda a: float(np.exp(fitp(a)[1])), rng)
            est.set("pso.overshoot_deg", v, se, len(withp),
                    "log overshoot on log amplitude: overshoot at 1 deg")
            c = fitp(pairs)
            resid = lo - np.polyval(c, la)
            est.set("pso.overshoot_sd", float(np.std(resid)), None, len(withp),
                    "residual SD (log units)")
            est.values["pso.enabled"] = Estimate(True, None, len(withp), "PSOs present")
        sw = after_swing(recs)
        if math.isfinite(sw["after_min_ms"]) and math.isfinite(sw["after_rebound_ratio"]):
            # an oscillator released from its overshoot is lowest half a period later,
            # and each half cycle keeps exp(-pi zeta / sqrt(1 - zeta^2)) of the swing
            n_sw = sum(1 for s_ in sacs if s_.amp >= 2)
            est.set("pso.freq_hz", 1e3 / (2.0 * max(sw["after_min_ms"], 1.0)), None, n_sw,
                    "half a period: the time from the saccade's end to the swing's lowest "
                    "point (median, saccades over 2 deg); no bootstrap SE")
            keep = min(max(sw["after_rebound_ratio"], 0.02), 0.98)
            est.set("pso.damping", -math.log(keep) / math.hypot(math.pi, math.log(keep)),
                    None, n_sw,
                    "the rebound after the lowest point / the swing to it (medians); "
                    "no bootstrap SE")
        else:
            est.keep("pso.freq_hz", "too few saccades over 2 deg with 40 ms after them")
            est.keep("pso.damping", "too few saccades over 2 deg with 40 ms after them")
    # ----- fixational movements and tracker noise (structure function in fixations)
    fix = [(k, a, b) for k, r in enumerate(recs) for a, b, lab in runs(r.label) if lab == FIX]
    fs = recs[0].rate_hz
    long_fix = [f for f in fix if f[2] - f[1] >= int(0.15 * fs)]
    if len(long_fix) >= 10:
        lags = np.arange(1, int(0.1 * fs) + 1)
        # per fixation and lag: sum of squared increments and their count, so that
        # the bootstrap only re-adds rows
        acc = np.zeros((len(long_fix), lags.size))
        cnt = np.zeros((len(long_fix), lags.size))
        for i, (k, a, b) in enumerate(long_fix):
            r = recs[k]
            for axis in (r.x[a:b], r.y[a:b]):
                for j, lag in enumerate(lags[lags < b - a]):
                    d = axis[lag:] - axis[:-lag]
                    d = d[np.isfinite(d)]
                    acc[i, j] += np.sum(d * d)
                    cnt[i, j] += d.size
        dt = 1.0 / fs
        sel = lags * dt >= 0.02
        items = np.arange(len(long_fix))

        per_fix = acc / np.where(cnt > 0, cnt, np.nan)

        def line(idx: np.ndarray) -> tuple[float, float, float]:
            # the median over fixations: the model's noise level has median 1
            # (tracker.level_sd spreads it), and real fixations have heavy tails
            idx = idx.astype(int)
            sf = np.nanmedian(per_fix[idx], axis=0)
            slope_, icpt_ = np.polyfit(lags[sel] * dt, sf[sel], 1)
            return float(slope_), float(icpt_), float(sf[0])

        def drift_d(idx: np.ndarray) -> float:
            return line(idx)[0] / 2

        def noise_sd(idx: np.ndarray) -> float:
            return math.sqrt(max(line(idx)[1] / 2, 0.0))

        def s2s(idx: np.ndarray) -> float:
            slope_, _, s1 = line(idx)
            return math.sqrt(max(s1 - slope_ * dt, 0.0))
        v, se = _boot(items, drift_d, rng)
        est.set("drift.diffusion_deg2_s", v, se, len(long_fix),
                "structure function of fixations, 20-100 ms: slope / 2 (per axis)")
        est.values["drift.enabled"] = Estimate(True, None, len(long_fix), "drift present")
        sd, se_sd = _boot(items, noise_sd, rng)
        rms, se_rms = _boot(items, s2s, rng)
        ratio = rms / sd if sd > 0 else float("nan")
        how = "structure function of fixations: intercept (STD), lag 1 less drift (RMS-S2S)"
        if math.isfinite(ratio) and not COLOURED_RATIO[0] <= ratio <= COLOURED_RATIO[1]:
            sd = rms / min(max(ratio, COLOURED_RATIO[0]), COLOURED_RATIO[1])
            how += f"; ratio {ratio:.3g} outside what 1/f^alpha noise reaches, STD set from it"
        est.set("tracker.std_deg", sd, se_sd, len(long_fix), how)
        est.set("tracker.rms_s2s_deg", rms, se_rms, len(long_fix), how)
        est.set("tracker.noise", "coloured", None, len(long_fix), "level and colour fitted")
        # noise level spread: log RMS-S2S per fixation beyond its sampling spread
        per, nn, rec_of = [], [], []
        for k, a, b in long_fix:
            r = recs[k]
            d = np.hypot(np.diff(r.x[a:b]), np.diff(r.y[a:b]))
            d = d[np.isfinite(d)]
            if d.size > 20 and np.mean(d * d) > 0:
                per.append(math.log(math.sqrt(np.mean(d * d))))
                nn.append(d.size)
                rec_of.append(k)
        if len(per) >= 10:
            # sampling variance of the log of a 2-D RMS of n differenced white steps:
            # (1 + 2 rho^2) / (4 n), rho = -1/2 the increments' lag-1 correlation
            lv, noise_var, ks = np.array(per), 1.5 / (4.0 * np.array(nn)), np.array(rec_of)
            groups = [ks == k for k in np.unique(ks) if np.sum(ks == k) >= 5]
            # within a recording: the slowly varying level; between recordings: each
            # run's own level (a participant, a calibration)
            within = np.concatenate([lv[g] - lv[g].mean() for g in groups]) if groups else lv
            extra = float(np.var(within) - np.mean(noise_var))
            est.set("tracker.level_sd", math.sqrt(max(extra, 0.0)), None, len(per),
                    "SD of log RMS-S2S across fixations of a recording beyond sampling error")
            if len(groups) >= 3:
                means = np.array([lv[g].mean() for g in groups])
                spread = float(np.var(means, ddof=1)
                               - np.mean([np.var(lv[g]) / g.sum() for g in groups]))
                est.set("tracker.session_level_sd", math.sqrt(max(spread, 0.0)), None,
                        len(groups), "SD of the recordings' mean log RMS-S2S beyond their "
                        "sampling error")
            else:
                est.keep("tracker.session_level_sd",
                         f"{len(groups)} recordings with 5 fixations of 150 ms (need 3)")
        est.keep("drift.tau_s", "fixations too short to see the walk relax")
        est.keep("tremor.rms_deg", "not separable from tracker noise at this rate")
    else:
        est.keep("drift.diffusion_deg2_s", f"{len(long_fix)} fixations of 150 ms (need 10)")
    # ----- persistent drift and the tracker's noise floor, from 200 ms fixation windows
    _windows(recs, est, rng)
    # ----- microsaccades
    fix_s = sum((b - a) / fs for _, a, b in fix)
    if len(micro) >= 10 and fix_s > 0:
        amps = np.array([s.amp for s in micro])
        est.set("microsaccade.rate_hz", len(micro) / fix_s, math.sqrt(len(micro)) / fix_s,
                len(micro), f"small saccades (< {SMALL_DEG:g} deg, not corrective) per s of "
                "fixation")
        v, se = _boot(amps, lambda a: float(np.median(a.astype(float))), rng)
        est.set("microsaccade.amplitude_median_deg", v, se, amps.size, "median amplitude")
        est.set("microsaccade.amplitude_sd", float(np.std(np.log(amps))), None, amps.size,
                "SD of log amplitude")
        est.values["microsaccade.enabled"] = Estimate(True, None, len(micro), "present")
        gaps = []
        for i, s_ in enumerate(sacs):
            if s_.kind == "micro" and i > 0 and sacs[i - 1].rec == s_.rec:
                p_ = sacs[i - 1]     # the refractory time runs from the end of its PSO
                gaps.append(s_.t0 - p_.t1 - p_.pso_len / recs[p_.rec].rate_hz)
        if len(gaps) >= 10:
            mi = float(np.percentile(gaps, 5))
            mi = min(mi, 0.9 / est.values["microsaccade.rate_hz"].value)
            est.set("microsaccade.min_interval_s", max(mi, 0.0), None, len(gaps),
                    "5th percentile of the time from the saccade before (its PSO included)")
    else:
        est.keep("microsaccade.rate_hz", f"{len(micro)} microsaccades (need 10)")
    # ----- corrective saccades
    big = [s for s in prim if s.amp > 3]
    if len(big) >= 10:
        after = {id(p): None for p in big}
        gaps, gains = [], []
        for i, s in enumerate(sacs):
            if s.kind == "corrective" and i > 0 and id(sacs[i - 1]) in after:
                p = sacs[i - 1]
                gaps.append((s.t0 - p.t1) * 1e3 - p.pso_len / recs[p.rec].rate_hz * 1e3)
                gains.append(p.amp / max(math.hypot(p.dx + s.dx, p.dy + s.dy), 1e-9))
        if len(gaps) >= 5:
            est.set("corrective.probability", len(gaps) / len(big),
                    math.sqrt(len(gaps) * (1 - len(gaps) / len(big))) / len(big), len(big),
                    "share of primary saccades over 3 deg followed by a corrective one")
            g = np.array(gains)
            v, se = _boot(g, lambda a: float(np.mean(a.astype(float))), rng)
            est.set("corrective.gain_mean", v, se, g.size, "primary / (primary + corrective)")
            est.set("corrective.gain_sd", float(np.std(g)), None, g.size, "SD of the gain")
            mu, sd_ = _moments(np.array(gaps))
            est.set("corrective.latency_mean_ms", mu, sd_ / math.sqrt(len(gaps)), len(gaps),
                    "mean time from the end of the primary's PSO to the corrective")
            est.set("corrective.latency_sd_ms", sd_, None, len(gaps), "SD of that time")
            est.values["corrective.enabled"] = Estimate(True, None, len(gaps), "present")
        else:
            est.keep("corrective.probability", f"{len(gaps)} corrective saccades (need 5)")
    # ----- fixation episodes: from the landing of one look point's saccades to the next
    episodes = []
    for i in range(1, len(prim)):
        p0, p1 = prim[i - 1], prim[i]
        if p0.rec != p1.rec:
            continue
        landing = p0.t1
        for s in sacs:
            if s.rec == p0.rec and s.kind == "corrective" and p0.t1 <= s.t0 < p1.t0:
                landing = max(landing, s.t1)
        episodes.append(p1.t0 - landing)
    episodes = [e for e in episodes if e > 0]
    if len(episodes) >= 10:
        from scipy import stats
        e = np.array(episodes)
        fits = {"gamma": stats.gamma.fit(e, floc=0), "lognormal": stats.lognorm.fit(e, floc=0)}
        aic = {k: -2 * np.sum(getattr(stats, "gamma" if k == "gamma" else "lognorm").logpdf(
            e, *v)) for k, v in fits.items()}
        fam = min(aic, key=aic.__getitem__)
        est.set("fixation.family", fam, None, e.size,
                "lower AIC of gamma and lognormal (" + ", ".join(f"{k} {v:.1f}" for k, v in
                                                                 aic.items()) + ")")
        v, se = _boot(e, lambda a: float(np.mean(a.astype(float))), rng)
        est.set("fixation.mean_s", v, se, e.size, "mean time between look points' saccades")
        v, se = _boot(e, lambda a: float(np.std(a.astype(float))), rng)
        est.set("fixation.sd_s", v, se, e.size, "its SD")
        est.set("fixation.min_s", float(max(min(e.min(), base.fixation.min_s), 0.03)), None,
                e.size, "shortest observed (at most the base's)")
    else:
        est.keep("fixation.mean_s", f"{len(episodes)} fixation episodes (need 10)")
    # ----- free viewing: the primary saccades
    if len(big) >= 10:
        from scipy import stats
        from scipy.special import iv
        from scipy.optimize import brentq
        amps = np.array([s.amp for s in prim if s.amp >= SMALL_DEG])
        k, _, scale = stats.gamma.fit(amps, floc=0)
        est.set("freeview.amplitude_shape", float(k), None, amps.size, "gamma ML fit")
        v, se = _boot(amps, lambda a: float(np.median(a.astype(float))), rng)
        est.set("freeview.amplitude_median_deg", v, se, amps.size, "median primary amplitude")
        c2 = float(np.mean([math.cos(2 * math.atan2(s.dy, s.dx)) for s in prim]))
        if c2 > 0.01:
            kap = brentq(lambda q: iv(2, q) / iv(0, q) - c2, 1e-3, 50.0) \
                if c2 < iv(2, 50.0) / iv(0, 50.0) else 50.0
        else:
            kap = 0.0
        est.set("freeview.horizontal_bias", float(kap), None, len(prim),
                "von Mises kappa from E cos 2 theta = I2 / I0")
        xs = np.concatenate([r.x[np.isfinite(r.x)] for r in recs])
        ys = np.concatenate([r.y[np.isfinite(r.y)] for r in recs])
        est.set("freeview.extent_x_deg", float(np.percentile(np.abs(xs), 99.9)), None,
                xs.size, "99.9th percentile of |x|")
        est.set("freeview.extent_y_deg", float(np.percentile(np.abs(ys), 99.9)), None,
                ys.size, "99.9th percentile of |y|")
        est.values["freeview.enabled"] = Estimate(True, None, len(prim), "free viewing source")
    # ----- blinks and data loss
    bl: list[float] = []
    loss: list[float] = []
    for r in recs:
        for a, b, lab in runs(r.label):
            d_ms = (b - a) / r.rate_hz * 1e3
            if lab == BLINK:
                (bl if d_ms >= 50 else loss).append(d_ms)
    if len(bl) >= 3:
        est.set("blink.rate_per_min", len(bl) / total_s * 60, math.sqrt(len(bl)) / total_s * 60,
                len(bl), "blinks (losses of 50 ms or more) per minute")
        mu, sd_ = _moments(np.array(bl))
        est.set("blink.duration_family", "lognormal", None, len(bl), "right-skewed durations")
        est.set("blink.duration_mean_ms", mu, sd_ / math.sqrt(len(bl)), len(bl), "mean duration")
        est.set("blink.duration_sd_ms", max(sd_, 1.0), None, len(bl), "SD of the durations")
    else:
        est.keep("blink.rate_per_min", f"{len(bl)} blinks (need 3)")
    est.set("tracker.dropout_rate_per_min", len(loss) / total_s * 60, None, len(loss),
            "losses under 50 ms per minute")
    if len(loss) >= 3:
        est.set("tracker.dropout_median_ms", float(np.median(loss)), None, len(loss),
                "median length")
    # ----- assemble: every estimate on top of the base; refuse nothing silently
    changes = {k: e.value for k, e in est.values.items()}
    params = _apply(base, changes, est)
    params = _calibrate(params, recs, est)
    return params, est


def _windows(recs: list[Labelled], est: Estimates, rng: np.random.Generator) -> None:
    rows = window_rows(recs, WINDOW_S)
    if len(rows) < 20:
        est.keep("drift.velocity_rms_deg_s", f"{len(rows)} fixation windows of 200 ms (need 20)")
        return
    pairs = velocity_pairs(rows)
    items = np.arange(len(rows))

    def v_rms(idx: np.ndarray) -> float:
        # median speed of a 2-D Gaussian velocity: 1.177 x its per-axis SD
        return float(np.median(np.hypot(rows[idx.astype(int), 0], rows[idx.astype(int), 1]))
                     / math.sqrt(2 * math.log(2)))
    v, se = _boot(items, v_rms, rng)
    est.set("drift.velocity_rms_deg_s", v, se, len(rows),
            "straight-line fits to 200 ms fixation windows: median speed / 1.177")
    if len(pairs) >= 20:
        def tau_v(idx: np.ndarray) -> float:
            r = rank_correlation(pairs[idx.astype(int)])
            return -WINDOW_S / math.log(min(max(r, 0.02), 0.98))
        v, se = _boot(np.arange(len(pairs)), tau_v, rng)
        est.set("drift.velocity_tau_s", v, se, len(pairs),
                "rank correlation of the line's velocity between consecutive windows r: "
                "-0.2 s / ln r")
    else:
        est.keep("drift.velocity_tau_s", f"{len(pairs)} pairs of consecutive windows (need 20)")
    floor, upper = rows[:, 4], rows[:, 6]
    if not (np.isfinite(floor).all() and np.isfinite(upper).all()):
        return
    fs = recs[0].rate_hz
    n = int(round(WINDOW_S * fs))
    slope = float((np.median(floor) - np.median(upper)) / math.log10(0.375 / 0.225))
    if abs(slope) < WHITE_SLOPE:
        w2 = float(np.sum(np.hanning(n) ** 2))

        def sigma(idx: np.ndarray) -> float:
            return math.sqrt(10 ** float(np.median(floor[idx.astype(int)])) / (2 * w2))
        v, se = _boot(items, sigma, rng)
        how = "periodogram of fixation windows over 0.3-0.45 of the rate"
        sess = est.values.get("tracker.session_level_sd")
        if sess is not None and sess.value > 0:
            # the recordings' own levels: their mean is known to sd / sqrt(recordings)
            se = math.hypot(se, v * sess.value / math.sqrt(len(recs)))
            how += "; SE includes the spread between recordings"
        est.set("tracker.noise", "white", None, len(rows),
                f"the noise floor is flat (log-log slope {slope:+.2f} over 0.15-0.45 of the rate)")
        est.set("tracker.sigma_deg", v, se, len(rows), how)
        for k in ("tracker.rms_s2s_deg", "tracker.std_deg"):
            est.values.pop(k, None)
            est.keep(k, "the noise is white (tracker.sigma_deg)")


#: (parameter, summary statistic, update, exponent): estimates whose
#: measurement is biased by the measuring itself (smoothing, overlap of components) are
#: corrected by simulation: resynthesise, measure the same way, move the parameter by
#: the difference (indirect inference, two rounds).  Updates: ``add`` the difference,
#: ``mul`` by the ratio to the exponent, ``log10`` by 10 to the difference times the
#: exponent (for log powers), ``lag`` by the ratio of log correlations (or decay
#: ratios) to the exponent
CALIBRATED = (
    ("saccade.peak_time_large", "peak_time_frac", "add", 1.0),
    ("tracker.rms_s2s_deg", "rms_s2s_deg", "mul", 1.0),
    ("tracker.std_deg", "std_deg", "mul", 1.0),
    # the walk's share of fixational motion: what is left about the straight line
    ("drift.diffusion_deg2_s", "resid_pow_5_20", "log10", 1.0),
    ("drift.velocity_rms_deg_s", "trend_speed", "mul", 1.0),
    ("drift.velocity_tau_s", "trend_lag1", "lag", 1.0),
    ("tracker.sigma_deg", "pow_floor", "log10", 0.5),
    # episodes cut short by the next look point leave less time for microsaccades
    ("microsaccade.rate_hz", "small_sac_per_min", "mul", 1.0),
    ("fixation.mean_s", "large_sac_per_min", "mul", -1.0),
    # measured amplitudes include the PSO's overshoot and screen-edge redraws
    ("microsaccade.amplitude_median_deg", "small_sac_amp_median", "mul", 1.0),
    ("freeview.amplitude_median_deg", "large_sac_amp_median", "mul", 0.5),
    # the PSO's swing back sets its size
    ("pso.overshoot_deg", "after_back_deg", "mul", 1.0),
    # the swing's timing and its rebound: the oscillation's frequency and damping
    ("pso.freq_hz", "after_min_ms", "mul", -1.0),
    ("pso.damping", "after_rebound_ratio", "lag", -1.0),
)


def _calibrate(params: Params, recs: list[Labelled], est: Estimates, rounds: int = 3
               ) -> Params:
    from ..analysis.measure import summary
    from ..sim import simulate
    todo = [c for c in CALIBRATED if c[0] in est.values]
    if not todo:
        return params
    target = summary(recs)
    for _ in range(rounds):
        # a typical run: the summary statistics are medians over runs, and a few runs'
        # own noise levels would pull the calibration their way
        typical = params.replace(**{"tracker.session_level_sd": 0.0})
        synth = [Labelled.from_recording(simulate(float(r.t[-1] - r.t[0]), seed=i + 1,
                                                  params=typical)) for i, r in enumerate(recs)]
        got = summary(synth)
        changes = {}
        for dotted, stat, how, power in todo:
            g, t = got[stat], target[stat]
            if not (math.isfinite(g) and math.isfinite(t)) or (how == "mul" and g == 0):
                continue
            cur = est.values[dotted].value
            if how == "add":
                new = cur + (t - g)
            elif how == "log10":
                new = cur * 10 ** ((t - g) * power)
            elif how == "lag":      # a correlation r ~ exp(-lag / tau)
                lg, lt = (math.log(min(max(v, 0.02), 0.98)) for v in (g, t))
                new = cur * (lg / lt) ** power
            else:
                new = cur * (t / g) ** power
            changes[dotted] = new
        refused = Estimates()
        trial = _apply(params, changes, refused)
        for dotted, v in changes.items():
            e = est.values[dotted]
            if dotted in refused.kept:
                if "calibration stopped" not in e.how:
                    e.how += f"; calibration stopped: {refused.kept[dotted]}"
            else:
                e.value = v
        params = trial
    for dotted, stat, _, _ in todo:
        e = est.values[dotted]
        e.how += f"; calibrated by resynthesis to the data's {stat}"
    return params


def _apply(base: Params, changes: dict[str, Any], est: Estimates) -> Params:
    """``base`` with the changes, one group at a time (cross-field checks see the
    whole group); a change the model refuses is kept at the base and reported."""
    params = base
    groups: dict[str, dict[str, Any]] = {}
    for k, v in changes.items():
        groups.setdefault(k.split(".")[0], {})[k] = v
    for g in sorted(groups, key=lambda g: g == "pso"):     # pso checks fixation.min_s
        try:
            params = params.replace(**groups[g])
            continue
        except Exception:  # fall back to one change at a time
            pass
        for k, v in groups[g].items():
            try:
                params = params.replace(**{k: v})
            except Exception as e:  # a combination the model refuses
                est.kept[k] = f"estimate {v!r} refused by the model ({e})"
                est.values.pop(k, None)
    return params
