"""``eyeviewer export`` end to end: MP4 and PNG frames decoded back and checked."""

from __future__ import annotations

import json
from pathlib import Path
from typing import Any

import numpy as np
import pytest

from eyeviewer.cli import main
from eyeviewer.io import video
from eyeviewer.pipelines import export
from eyeviewer.sim import Params, Simulator

pytestmark = pytest.mark.gl

SIZE = (160, 90)


@pytest.fixture(autouse=True)
def _own_environment(monkeypatch: Any) -> None:
    """``eyeviewer export`` sets its environment defaults (export.EXPORT_ENV) in
    ``os.environ``; run in-process here, they are undone after each test."""
    for key in export.EXPORT_ENV:
        monkeypatch.delenv(key, raising=False)


def reference_frames(n: int, fps: int, seed: int, dot: bool = False) -> list[np.ndarray]:
    """The frames export should produce, rendered directly (look point dot only
    with --look-point)."""
    from eyeviewer.render import OffscreenRenderer
    sim = Simulator(Params(), seed=seed)
    with OffscreenRenderer(SIZE) as r:
        return [r.render(s, show_look_point=dot) for s in video.iter_states(sim, n, fps)]


def test_export_png_sequence_matches_direct_render(tmp_path: Path, ctx: Any) -> None:
    out = tmp_path / "frames"
    rc = main(["export", "--duration", "0.5", "--fps", "10", "--size", "160x90",
               "--seed", "3", "--source", "random", "--out", f"{out}/"])
    assert rc == 0
    names = sorted(p.name for p in out.iterdir())
    assert names == [f"frame_{k:06d}.png" for k in range(5)]
    from PIL import Image
    want = reference_frames(5, 10, seed=3)
    for name, ref in zip(names, want):
        img = np.asarray(Image.open(out / name).convert("RGB"))
        assert img.shape == (90, 160, 3)
        assert np.array_equal(img, ref), name
    assert not any(p.name.startswith(".") for p in out.iterdir())

    dots = tmp_path / "dots"
    assert main(["export", "--duration", "0.2", "--fps", "10", "--size", "160x90",
                 "--seed", "3", "--source", "random", "--look-point", "--out", f"{dots}/"]) == 0
    want = reference_frames(2, 10, seed=3, dot=True)
    got = [np.asarray(Image.open(dots / f"frame_{k:06d}.png").convert("RGB")) for k in range(2)]
    assert all(np.array_equal(g, w) for g, w in zip(got, want))
    assert not np.array_equal(got[0], reference_frames(1, 10, seed=3)[0])   # the dot shows


def test_export_mp4_decodes_back(tmp_path: Path, ctx: Any) -> None:
    import av
    out = tmp_path / "eye.mp4"
    rc = main(["export", "--duration", "0.6", "--fps", "10", "--size", "160x90",
               "--seed", "3", "--out", str(out), "--gaze"])
    assert rc == 0 and out.is_file()
    with av.open(str(out)) as c:
        s = c.streams.video[0]
        assert s.codec_context.name == "h264"
        assert s.codec_context.pix_fmt == "yuv420p"
        assert (s.codec_context.width, s.codec_context.height) == SIZE
        assert float(s.average_rate) == pytest.approx(10.0)
        frames = [f.to_ndarray(format="rgb24") for f in c.decode(video=0)]
    assert len(frames) == 6
    ref = reference_frames(6, 10, seed=3)
    for got, want in zip(frames, ref):
        err = np.abs(got.astype(np.int16) - want.astype(np.int16)).mean()
        assert err < 6.0, err
    # --gaze: BIDS physio beside the video, named after it, covering the whole duration
    assert sorted(p.name for p in tmp_path.iterdir()) == [
        "eye.mp4", "eye_physio.json", "eye_physio.tsv.gz", "eye_physioevents.json",
        "eye_physioevents.tsv.gz"]
    meta = json.loads((tmp_path / "eye_physio.json").read_text())
    assert meta["PhysioType"] == "eyetrack" and meta["EyeviewerDuration"] == 0.6


@pytest.mark.parametrize("out, why", [
    ("eye.avi", "unknown output type"),
    ("afile/eye.mp4", "not a folder"),
])
def test_bad_output_paths_exit_2(tmp_path: Path, capsys: Any, out: str, why: str) -> None:
    (tmp_path / "afile").write_text("x")
    rc = main(["export", "--duration", "0.2", "--size", "160x90", "--out", str(tmp_path / out)])
    err = capsys.readouterr().err
    assert rc == 2
    assert why in err and len(err.strip().splitlines()) == 1
    assert sorted(p.name for p in tmp_path.iterdir()) == ["afile"]


def test_odd_size_for_h264_exits_2(tmp_path: Path, capsys: Any) -> None:
    rc = main(["export", "--duration", "0.2", "--size", "161x90",
               "--out", str(tmp_path / "eye.mp4")])
    assert rc == 2 and "even" in capsys.readouterr().err
    assert list(tmp_path.iterdir()) == []


@pytest.mark.parametrize("target", ["eye.mp4", "frames/"])
def test_interrupted_export_leaves_nothing(tmp_path: Path, ctx: Any, monkeypatch: Any,
                                           capsys: Any, target: str) -> None:
    """Ctrl-C mid-way: no file under the final name, no temporary left behind."""
    from eyeviewer.render import OffscreenRenderer
    calls = {"n": 0}
    real = OffscreenRenderer.render

    def render(self: Any, state: Any, **kw: Any) -> np.ndarray:
        calls["n"] += 1
        if calls["n"] == 4:
            raise KeyboardInterrupt
        return real(self, state, **kw)

    monkeypatch.setattr(OffscreenRenderer, "render", render)
    rc = main(["export", "--duration", "1", "--fps", "10", "--size", "160x90",
               "--out", f"{tmp_path}/{target}"])
    assert rc == 130
    err = capsys.readouterr().err
    assert err == "eyeviewer export: interrupted (SIGINT); no partial output was kept\n"
    assert list(tmp_path.iterdir()) == []


def test_frame_times_and_counts() -> None:
    assert video.frame_count(5.0, 30) == 150
    assert video.frame_count(0.01, 30) == 1
    sim = Simulator(Params(), seed=1)
    times = [s.t_s for s in video.iter_states(sim, 4, 25)]
    assert times == pytest.approx([0.0, 0.04, 0.08, 0.12])


def test_export_environment_defaults_yield_to_the_user() -> None:
    env = {"LP_NUM_THREADS": "3"}
    export.apply_export_env(env)
    assert env == {"LP_NUM_THREADS": "3"}            # the user's setting stands
    env = {}
    export.apply_export_env(env)
    assert env == {"LP_NUM_THREADS": "0"}            # else llvmpipe draws in our thread


@pytest.mark.parametrize("size", [(160, 90), (166, 94)])
def test_incremental_yuv_equals_whole_frame_conversion(ctx: Any, size: tuple[int, int]) -> None:
    """The export converts to yuv420p only what changed since the last frame; the
    planes must equal converting each whole frame (swscale, as the encoder would)
    bit for bit: through saccades, a blink and a moving look point (seed 1 has
    both in 3 s), at a size whose half height is odd (chroma rows not aligned)."""
    import av

    from eyeviewer.render import OffscreenRenderer
    sim = Simulator(Params(), seed=1)
    conv = video.Yuv420Frames(size)
    labels, partial = set(), 0
    with OffscreenRenderer(size) as r:
        for state in video.iter_states(sim, 90, 30):
            labels.add(state.label)
            rgb = r.render(state, show_look_point=True, copy=False)
            partial += r.last_changed[2:] != size
            got = conv(rgb, r.last_changed)
            want = av.VideoFrame.from_ndarray(rgb.copy(), format="rgb24").reformat(
                format="yuv420p").to_ndarray()
            assert np.array_equal(got, want), state.t_s
    assert {"saccade", "blink"} <= labels
    assert partial >= 80                     # the patched path was the one tested


def test_patched_export_encodes_the_same_video_as_whole_frames(tmp_path: Path, ctx: Any) -> None:
    """What `eyeviewer export` hands the encoder (patches of what changed, turned
    into yuv420p in the writer thread) gives the same video, bit for bit, as
    handing it the whole RGB frames (converted by the encoder itself)."""
    from eyeviewer.render import OffscreenRenderer
    n, fps = 24, 30
    with OffscreenRenderer(SIZE) as r:
        states = list(video.iter_states(Simulator(Params(), seed=1), n, fps))
        whole = [r.render(s, show_look_point=True) for s in states]
    with OffscreenRenderer(SIZE) as r:
        patches = list(video.rendered_frames(r, iter(states), "mp4", show_look_point=True))
    assert all(isinstance(p, video.Patch) for p in patches)
    assert sum(p.box != (0, 0, *SIZE) for p in patches) == n - 1
    video.export_frames(iter(whole), tmp_path / "whole.mp4", "mp4", SIZE, fps, n)
    video.export_frames(iter(patches), tmp_path / "patched.mp4", "mp4", SIZE, fps, n)
    assert (tmp_path / "whole.mp4").read_bytes() == (tmp_path / "patched.mp4").read_bytes()


def test_encoder_failure_exits_1_and_leaves_nothing(tmp_path: Path, capsys: Any,
                                                     monkeypatch: Any, ctx: Any) -> None:
    """An encoder that fails (here: a preset libx264 does not know) is reported in
    one line naming the output and ffmpeg's reason (exit 1: the job failed part
    way); no file is left behind."""
    monkeypatch.setitem(video.H264_OPTIONS, "preset", "no-such-preset")
    out = tmp_path / "eye.mp4"
    assert main(["export", "--duration", "0.5", "--fps", "10", "--size", "160x90",
                 "--out", str(out)]) == 1
    err = capsys.readouterr().err.strip()
    assert err.startswith(f"eyeviewer export: error: --out {out}: the video encoder failed: ")
    assert "no-such-preset" in err and len(err.splitlines()) == 1
    assert list(tmp_path.iterdir()) == []


def test_missing_encoder_exits_1_and_leaves_nothing(tmp_path: Path, capsys: Any,
                                                     monkeypatch: Any, ctx: Any) -> None:
    """No runnable ffmpeg binary: one line saying so, exit 1, no file."""
    import imageio_ffmpeg
    monkeypatch.setattr(imageio_ffmpeg, "get_ffmpeg_exe", lambda: str(tmp_path / "no-ffmpeg"))
    out = tmp_path / "eye.mp4"
    assert main(["export", "--duration", "0.5", "--fps", "10", "--size", "160x90",
                 "--out", str(out)]) == 1
    err = capsys.readouterr().err.strip()
    assert err.startswith(f"eyeviewer export: error: --out {out}: the video encoder failed: "
                          "cannot start ffmpeg: ")
    assert len(err.splitlines()) == 1
    assert list(tmp_path.iterdir()) == []
