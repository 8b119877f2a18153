"""`eyeviewer view` as a command: scripted screenshot runs and the no-display exit."""

from __future__ import annotations

import struct
import subprocess
import sys

import pytest


def run_view(*args, env, cwd=None, timeout=300):
    r = subprocess.run([sys.executable, "-m", "eyeviewer.cli", "view", *args],
                       capture_output=True, text=True, env=env, cwd=cwd, timeout=timeout)
    return r.returncode, r.stdout, r.stderr


@pytest.mark.gui
def test_frames_and_screenshot_write_the_whole_window(display, tmp_path, cli_env):
    out = tmp_path / "shots" / "view.png"
    rc, stdout, stderr = run_view("--frames", "5", "--screenshot", str(out), "--size", "800x500",
                                  "--source", "calibration", env=cli_env(DISPLAY=display))
    assert rc == 0, stderr
    data = out.read_bytes()
    assert data[:8] == b"\x89PNG\r\n\x1a\n"
    w, h = struct.unpack(">II", data[16:24])
    assert (w, h) == (800, 500)                  # the whole window, panels included
    assert str(out) in stdout
    assert not list(out.parent.glob(".*part*"))  # no temporary file left


@pytest.mark.gui
def test_jpeg_screenshot_is_jpeg(display, tmp_path, cli_env):
    out = tmp_path / "view.jpg"
    rc, stdout, stderr = run_view("--frames", "2", "--screenshot", str(out), "--size", "640x400",
                                  env=cli_env(DISPLAY=display))
    assert rc == 0, stderr
    from PIL import Image
    with Image.open(out) as im:
        assert (im.format, im.size) == ("JPEG", (640, 400))


@pytest.mark.parametrize("name", ["a.bmp", "shot", "a.png.gz"])
def test_screenshot_suffix_other_than_png_or_jpeg_is_refused(tmp_path, cli_env, name):
    """Refused in one line before any window opens (so also without a display)."""
    env = cli_env()
    for k in ("DISPLAY", "WAYLAND_DISPLAY"):
        env.pop(k, None)
    out = tmp_path / name
    rc, stdout, stderr = run_view("--frames", "2", "--screenshot", str(out), env=env)
    assert rc == 2
    assert stderr.strip().splitlines() == [
        f"eyeviewer view: error: --screenshot {out}: the file name must end in one of "
        ".png, .jpg, .jpeg (the format follows the suffix)"]
    assert list(tmp_path.iterdir()) == []


@pytest.mark.gui
def test_compare_mode_from_the_command_line(display, tmp_path, cli_env):
    out = tmp_path / "cmp.png"
    rc, _, stderr = run_view("--frames", "3", "--compare", "--screenshot", str(out),
                             "--size", "640x400", env=cli_env(DISPLAY=display))
    assert rc == 0, stderr
    assert out.is_file()


def test_without_a_display_exit_2_with_one_sentence(tmp_path, cli_env):
    env = cli_env()
    for k in ("DISPLAY", "WAYLAND_DISPLAY"):
        env.pop(k, None)
    out = tmp_path / "x.png"
    rc, stdout, stderr = run_view("--frames", "2", "--screenshot", str(out), env=env)
    assert rc == 2
    lines = stderr.strip().splitlines()
    assert len(lines) == 1, stderr
    assert "eyeviewer export" in lines[0] and "eyeviewer simulate" in lines[0]
    assert "Traceback" not in stderr
    assert not out.exists()
    # the default command is the viewer too
    r = subprocess.run([sys.executable, "-m", "eyeviewer.cli"], capture_output=True, text=True,
                       env=env, timeout=120)
    assert r.returncode == 2 and len(r.stderr.strip().splitlines()) == 1


def test_unreachable_display_exit_2(tmp_path, cli_env):
    rc, _, stderr = run_view("--frames", "2", env=cli_env(DISPLAY=":987654"))
    assert rc == 2
    assert len(stderr.strip().splitlines()) == 1 and "eyeviewer export" in stderr
    assert "Traceback" not in stderr
