"""The classifier two-sample test can tell what differs and not what does not."""

import numpy as np
import pytest

from eyeviewer.analysis.c2st import c2st, fixation_features, saccade_features
from eyeviewer.analysis.measure import Labelled, summary
from eyeviewer.io.presets import load_preset
from eyeviewer.sim import Params, simulate


def _set(params, seeds):
    return [Labelled.from_recording(simulate(60.0, seed=s, params=params)) for s in seeds]


@pytest.mark.slow
def test_same_model_is_at_chance_and_chapter_vs_human_is_not():
    # one run's noise level (tracker.session_level_sd draws one per seed: two runs a
    # side would be two pairs of people, rightly told apart)
    human = load_preset("human").replace(**{"tracker.session_level_sd": 0.0})
    a, b = _set(human, (1, 2)), _set(human, (3, 4))
    fa = np.vstack([fixation_features(r) for r in a])
    fb = np.vstack([fixation_features(r) for r in b])
    same = c2st(fa, fb)
    # under the null the accuracy is 0.5 with SE 0.5/sqrt(2n); 4 SE covers chance
    assert abs(same.accuracy - 0.5) < 4 * same.se, same
    ch = _set(Params(), (1, 2))
    fc = np.vstack([fixation_features(r) for r in ch])
    assert c2st(fa, fc).accuracy > 0.9
    sa = np.vstack([saccade_features(r) for r in a])
    sc = np.vstack([saccade_features(r) for r in ch])
    assert c2st(sa, sc).accuracy > 0.85


def test_summary_measures_what_the_model_was_given():
    p = Params().replace(**{"tracker.sigma_deg": 0.03, "jitter.enabled": False,
                            "blink.enabled": False})
    s = summary(_set(p, (5,)))
    # white noise of SD s per axis: 2-D RMS sample-to-sample = 2 s (within sampling error)
    assert abs(s["rms_s2s_deg"] - 0.06) < 0.003
    assert s["min_interval_ms"] > 0
