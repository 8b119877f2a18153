"""I-DT and I-VT on synthetic gaze with known fixations and saccades."""

from __future__ import annotations

import numpy as np
import pytest

from eyeviewer.sim.detect import (DetectionError, Fixation, detect, idt, ivt, merge_fixations,
                                  velocity)
from eyeviewer.sim.saccade import quintic

FS = 1000.0
# (x, y, duration s) fixations separated by 40 ms quintic saccades
PLAN = [(0.0, 0.0, 0.40), (10.0, 0.0, 0.30), (10.0, -8.0, 0.50), (-5.0, 4.0, 0.25)]
SAC_S = 0.04


def _scene(noise_deg: float = 0.0, seed: int = 0):
    """Gaze at 1 kHz; returns t, x, y and the true (onset, duration) of fixations/saccades."""
    xs, ys, fix, sac = [], [], [], []
    t0 = 0.0
    for k, (x, y, d) in enumerate(PLAN):
        n = int(round(d * FS))
        fix.append((t0, d, x, y))
        xs.append(np.full(n, x))
        ys.append(np.full(n, y))
        t0 += d
        if k + 1 < len(PLAN):
            x1, y1, _ = PLAN[k + 1]
            m = int(round(SAC_S * FS))
            u = quintic((np.arange(m) + 0.5) / m)
            xs.append(x + u * (x1 - x))
            ys.append(y + u * (y1 - y))
            sac.append((t0, SAC_S))
            t0 += SAC_S
    x = np.concatenate(xs)
    y = np.concatenate(ys)
    t = np.arange(x.size) / FS
    if noise_deg:
        rng = np.random.default_rng(seed)
        x = x + noise_deg * rng.standard_normal(x.size)
        y = y + noise_deg * rng.standard_normal(x.size)
    return t, x, y, fix, sac


@pytest.mark.parametrize("method", ["idt", "ivt"])
@pytest.mark.parametrize("noise", [0.0, 0.05])
def test_recovers_known_fixations_and_saccades(method, noise):
    t, x, y, fix, sac = _scene(noise)
    det = detect(t, x, y, method)
    # I-DT is greedy: a window that starts on a saccade's slow tail spends part of
    # its dispersion budget there and a noise extreme can then cut the fixation in
    # two adjacent pieces; joining adjacent, coincident pieces is the standard fix.
    det.fixations = merge_fixations(det.fixations, max_gap_s=1e-6, max_distance_deg=0.5)
    got = det.fixation_array()
    assert got.shape == (len(fix), 4)
    want = np.array(fix)
    # positions: mean of the samples; with noise 0.05 deg and >= 200 samples, the
    # error of the mean is < 0.01 deg; saccade flanks inside the window add a bit
    assert np.allclose(got[:, 2:], want[:, 2:], atol=0.15)
    # onsets/durations within the part of the saccade that is slow (< ~12 ms)
    assert np.allclose(got[:, 0], want[:, 0], atol=0.015)
    assert np.allclose(got[:, 1], want[:, 1], atol=0.025)
    s = det.saccade_array()
    assert s.shape == (len(sac), 2)
    assert np.allclose(s[:, 0], np.array(sac)[:, 0], atol=0.015)
    assert np.allclose(s[:, 1], np.array(sac)[:, 1], atol=0.025)


def test_ivt_saccade_fields():
    t, x, y, fix, sac = _scene(0.0)
    det = ivt(t, x, y)
    s = det.saccades[0]
    assert s.x0_deg == pytest.approx(0.0, abs=0.05) and s.x1_deg == pytest.approx(10.0, abs=0.05)
    assert s.amplitude_deg == pytest.approx(10.0, abs=0.1)
    # quintic peak 1.875 * 10 / 0.04 = 469 deg/s, lowered by the 20 ms line fit
    assert 250 < s.peak_velocity_deg_s < 470


def test_velocity_of_a_ramp_with_irregular_sampling():
    rng = np.random.default_rng(1)
    t = np.cumsum(np.clip(rng.normal(1e-3, 0.5e-3, 2000), 1e-4, None))
    vx, vy = velocity(t, 3.0 * t, -2.0 * t)
    ok = np.isfinite(vx)
    assert ok.sum() > 1900
    assert np.allclose(vx[ok], 3.0) and np.allclose(vy[ok], -2.0)


@pytest.mark.parametrize("method", ["idt", "ivt"])
def test_nan_gap_splits_fixation_and_no_event_spans_it(method):
    t, x, y, fix, sac = _scene(0.0)
    gap = (t >= 0.10) & (t < 0.25)        # data loss inside the first fixation
    x[gap] = np.nan
    y[gap] = np.nan
    det = detect(t, x, y, method)
    f = det.fixation_array()
    assert len(f) == len(fix) + 1
    for on, du, *_ in f:   # no fixation overlaps the gap [0.10, 0.25)
        assert on + du <= 0.10 + 1e-9 or on >= 0.25 - 1e-9
    assert not any(s.onset_s < 0.25 and s.offset_s > 0.10 for s in det.saccades)
    assert len(det.saccades) == len(sac)
    merged = merge_fixations(det.fixations, max_gap_s=0.2, max_distance_deg=0.5)
    assert len(merged) == len(fix)
    # I-VT loses the 10 samples at the recording's start (half the 20 ms velocity window)
    assert merged[0].onset_s == pytest.approx(0.0, abs=0.011)
    assert merged[0].x_deg == pytest.approx(0.0, abs=0.02)


def test_idt_dispersion_threshold_respected():
    t, x, y, *_ = _scene(0.05, seed=3)
    for f_ in idt(t, x, y, dispersion_deg=0.8).fixations:
        sel = (t >= f_.onset_s - 1e-9) & (t < f_.offset_s - 1e-9)
        assert np.ptp(x[sel]) + np.ptp(y[sel]) <= 0.8 + 1e-12


def test_short_runs_and_all_nan():
    t = np.arange(50) / FS
    assert idt(t, np.zeros(50), np.zeros(50)).fixations == []     # 50 ms < 100 ms
    assert ivt(t, np.full(50, np.nan), np.zeros(50)).fixations == []


def test_merge_keeps_distant_fixations():
    a = Fixation(0.0, 0.2, 0.0, 0.0, 200)
    b = Fixation(0.25, 0.2, 3.0, 0.0, 200)
    assert merge_fixations([a, b], max_gap_s=0.1, max_distance_deg=1.0) == [a, b]


def test_bad_input_messages():
    with pytest.raises(DetectionError, match="dispersion_deg"):
        idt([0, 1], [0, 0], [0, 0], dispersion_deg=-1)
    with pytest.raises(DetectionError, match="strictly increase"):
        ivt([0, 1, 1], [0, 0, 0], [0, 0, 0])
    with pytest.raises(DetectionError, match="allowed: idt, ivt"):
        detect([0], [0], [0], "hmm")
