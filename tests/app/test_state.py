"""The viewer's state and actions without a display: clocks, history, PSD, compare."""

from __future__ import annotations

import numpy as np
import pytest

from eyeviewer.app import state as st
from eyeviewer.sim import InteractiveSource, Params, Simulator
from eyeviewer.sim.sources import RandomSource

NS = 1_000_000_000


class FakeNow:
    def __init__(self):
        self.t = 123_456_789

    def __call__(self):
        return self.t


def test_wall_clock_has_no_drift_over_ten_minutes():
    now = FakeNow()
    clock = st.WallClock(now)
    app = st.make_app_state(Params(), InteractiveSource(), clock=clock)
    rng = np.random.default_rng(0)
    total = 0
    # 10 minutes of irregular frames (7-40 ms), with a pause in the middle
    while total < 600 * NS:
        step = int(rng.integers(7_000_000, 40_000_000))
        now.t += step
        total += step
        clock_ns = clock.sim_ns()
        assert clock_ns == total
    app.paused = False
    st.set_paused(app, True)
    app.t_ns = total
    now.t += 5 * NS                       # 5 s paused: simulated time stands still
    st.set_paused(app, False)
    now.t += NS
    assert clock.sim_ns() == total + NS


def test_ticks_follow_the_clock_exactly():
    now = FakeNow()
    app = st.make_app_state(Params(), InteractiveSource(), clock=st.WallClock(now))
    for ms in (16, 17, 16, 33, 1, 250):
        now.t += ms * 1_000_000
        st.tick(app)
    assert app.t_ns == 333 * 1_000_000
    assert app.sides[0].sim.time_s == pytest.approx(0.333, abs=1e-12)
    app.sides[0].sync_probe()                     # the jitter probe follows lazily
    assert app.sides[0].probe.time_s == app.sides[0].sim.time_s


def test_probe_is_the_clean_jitter_of_the_simulator():
    p = Params().replace(**{"tracker.enabled": False, "blink.enabled": False})
    app = st.make_app_state(p, InteractiveSource(), seed=4, clock=st.FixedClock())
    for _ in range(30):
        st.tick(app)
    side = app.sides[0]
    x, _ = side.jitter_window(10.0)
    # main simulator: a still look point, so x_clean is the jitter alone
    ref = Simulator(p.replace(**{"sampling.period_sd_ms": 0.0}), seed=4,
                    source=InteractiveSource())
    ref.advance_to_ns(app.t_ns)
    xr = ref.pop_samples()["x_clean"]
    n = min(x.size, xr.size)
    assert n > 400
    np.testing.assert_allclose(x[:n], xr[:n], atol=1e-12)


@pytest.mark.parametrize("alpha", [0.6, 1.2])
def test_psd_slope_tracks_minus_alpha(alpha):
    p = Params().replace(**{"jitter.alpha": alpha})
    sim = Simulator(st.jitter_probe_params(p), seed=2, source=InteractiveSource())
    sim.advance_to_ns(60 * NS)
    s = sim.pop_samples()
    psd = st.compute_psd(s["x_clean"], s["y_clean"], 1000.0, p)
    assert psd is not None and psd.slope is not None
    assert psd.slope == pytest.approx(-alpha, abs=0.25)


def test_history_window_is_recent_and_decimated():
    h = st.History(capacity=4096)
    for k in range(20):
        t = np.arange(k * 1000, (k + 1) * 1000, dtype=np.int64) * 1_000_000
        h.append({key: (t if key == "t_ns" else t / NS) for key in st.HISTORY_KEYS})
    w = h.window(2.0, max_points=500)
    assert w["t_s"][-1] == 0.0 and w["t_s"][0] >= -2.0
    assert len(w["t_s"]) <= 500
    assert w["x"][-1] == pytest.approx(19.999)


def test_compare_sides_share_seed_clock_and_look_points():
    app = st.make_app_state(Params(), RandomSource(), seed=3, compare=True,
                            clock=st.FixedClock())
    for _ in range(240):
        st.tick(app)
    a, b = app.sides
    assert a.params.jitter.enabled and not b.params.jitter.enabled
    ta = a.sim.events()
    tb = b.sim.events()
    assert ta and [e[0] for e in ta] == [e[0] for e in tb]
    assert a.state.target_x_deg == b.state.target_x_deg
    app.edit = 1
    st.apply_param(app, "jitter.alpha", 1.5)
    assert b.params.jitter.alpha == 1.5 and a.params.jitter.alpha == 0.6
    app.edit = 2
    st.apply_param(app, "blink.rate_per_min", 30.0)
    assert a.params.blink.rate_per_min == b.params.blink.rate_per_min == 30.0
    st.set_compare(app, False)
    assert len(app.sides) == 1


def test_source_switch_and_errors(tmp_path):
    app = st.make_app_state(Params(), InteractiveSource(), clock=st.FixedClock())
    assert st.set_source(app, "calibration")
    assert app.sides[0].sim.source.name == "calibration"
    assert not st.set_source(app, "script", "")
    assert "script" in app.message
    f = tmp_path / "s.csv"
    f.write_text("x_deg,y_deg\n5,0\n-5,0\n")
    assert st.set_source(app, "script", str(f))
    assert app.sides[0].sim.source.name == "script"
    st.set_target(app, 3.0, 1.0)          # a drag switches back to interactive
    assert app.source == "interactive"


def test_preset_round_trip(tmp_path):
    app = st.make_app_state(Params(), InteractiveSource(), clock=st.FixedClock())
    st.apply_param(app, "jitter.alpha", 1.3)
    path = str(tmp_path / "p.toml")
    st.save_preset(app, path)
    assert "saved" in app.message, app.message
    st.apply_param(app, "jitter.alpha", 0.2)
    st.load_preset(app, path)
    assert "loaded" in app.message, app.message
    assert app.sides[0].sim.params.jitter.alpha == pytest.approx(1.3)
    st.load_preset(app, str(tmp_path / "missing.toml"))
    assert "cannot load" in app.message


def test_png_encoder_round_trip():
    import zlib
    from eyeviewer.app.png import encode_png
    img = (np.arange(5 * 7 * 3) % 256).astype(np.uint8).reshape(5, 7, 3)
    data = encode_png(img)
    assert data[:8] == b"\x89PNG\r\n\x1a\n"
    idat = data[data.index(b"IDAT") + 4:data.index(b"IEND") - 8]
    raw = np.frombuffer(zlib.decompress(idat), np.uint8).reshape(5, 1 + 21)
    np.testing.assert_array_equal(raw[:, 1:].reshape(5, 7, 3), img)


@pytest.mark.parametrize("name, magic", [("a.png", b"\x89PNG\r\n\x1a\n"),
                                         ("a.JPG", b"\xff\xd8\xff"),
                                         ("a.jpeg", b"\xff\xd8\xff")])
def test_screenshot_format_follows_the_suffix(tmp_path, name, magic):
    from PIL import Image

    from eyeviewer.app.png import write_image
    img = np.zeros((40, 60, 3), np.uint8)
    img[:, 30:] = (200, 40, 10)
    path = tmp_path / name
    write_image(path, img)
    data = path.read_bytes()
    assert data.startswith(magic)
    with Image.open(path) as im:
        assert im.format == ("PNG" if name.endswith("png") else "JPEG")
        got = np.asarray(im.convert("RGB"), dtype=np.int16)
    assert got.shape == img.shape
    err = np.abs(got - img)
    if name.endswith("png"):
        assert err.max() == 0
    else:                     # lossy: exact away from the colour edge, close on average
        assert err[:, :24].max() <= 2 and err[:, 36:].max() <= 2 and err.mean() < 2
    assert sorted(p.name for p in tmp_path.iterdir()) == [name]          # no temporary left


@pytest.mark.parametrize("name", ["a.bmp", "a.gif", "a", "a.png.txt"])
def test_screenshot_with_another_suffix_writes_nothing(tmp_path, name):
    from eyeviewer.app.png import write_image
    with pytest.raises(ValueError, match=r"must be one of \.png, \.jpg, \.jpeg"):
        write_image(tmp_path / name, np.zeros((4, 4, 3), np.uint8))
    assert list(tmp_path.iterdir()) == []


def test_jitter_buffer_holds_the_psd_window_and_no_more():
    app = st.make_app_state(Params(), InteractiveSource(), clock=st.FixedClock())
    for _ in range(60 * 20):                    # 20 s at 60 frames/s
        st.tick(app)
    side = app.sides[0]
    x, y = side.jitter_window(app.psd_window_s)
    assert x.size == y.size == int(app.psd_window_s * 1000)
    # whole blocks are dropped: at most one PSD interval (0.5 s) more than the window
    assert sum(b[0].size for b in side.jitter) <= (app.psd_window_s + app.psd_every_s) * 1000 + 20
    assert side.psd is not None and side.psd.slope == pytest.approx(-0.6, abs=0.25)
