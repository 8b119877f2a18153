"""SIGINT and SIGTERM sent to real ``eyeviewer`` processes (``python -m eyeviewer.cli``).

Each command runs in its own session, so that afterwards the process table
(``/proc/*/stat``) tells whether any process of it (a stimulus worker, an ffmpeg
encoder) outlived it.  Checked: the exit status (130 / 143), one line on stderr
and no traceback, the time from the signal to the exit, the output folder
(no temporary ``.part`` file, nothing half-written; a stimulus set keeps its
complete trials, listed in its manifest, and a rerun resumes).
"""

from __future__ import annotations

import csv
import os
import signal
import subprocess
import sys
import time
from pathlib import Path
from typing import Any

import pytest

#: the most seconds from the signal to the command's exit
STOP_WITHIN_S = 1.0
EXIT = {signal.SIGINT: 130, signal.SIGTERM: 143}
NAME = {signal.SIGINT: "SIGINT", signal.SIGTERM: "SIGTERM"}


def _start(args: list[str], cwd: Path) -> subprocess.Popen[str]:
    env = dict(os.environ, PYTHONUNBUFFERED="1")
    return subprocess.Popen([sys.executable, "-m", "eyeviewer.cli", *args], cwd=cwd, env=env,
                            stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True,
                            start_new_session=True)


def session_processes(sid: int) -> dict[int, str]:
    """Live (not zombie) processes of session ``sid``: pid -> command name."""
    found: dict[int, str] = {}
    for entry in Path("/proc").iterdir():
        if not entry.name.isdigit():
            continue
        try:
            text = (entry / "stat").read_text()
        except OSError:
            continue                       # gone meanwhile
        comm = text[text.index("(") + 1:text.rindex(")")]
        fields = text[text.rindex(")") + 2:].split()
        state, session = fields[0], int(fields[3])
        if session == sid and state != "Z":
            found[int(entry.name)] = comm
    return found


def _wait_for(pred: Any, proc: subprocess.Popen[str], timeout: float, what: str) -> None:
    end = time.monotonic() + timeout
    while not pred():
        if proc.poll() is not None:
            out, err = proc.communicate()
            pytest.fail(f"exited ({proc.returncode}) before {what}: {err[-2000:]}")
        if time.monotonic() > end:
            proc.kill()
            pytest.fail(f"no {what} within {timeout} s")
        time.sleep(0.02)


def _interrupt(proc: subprocess.Popen[str], sig: int, group: bool) -> tuple[float, str, str]:
    """Send ``sig`` (to the process group, as a terminal's Ctrl-C does, or to the
    process alone, as ``kill`` does); the seconds to exit, stdout and stderr."""
    t0 = time.monotonic()
    if group:
        os.killpg(proc.pid, sig)
    else:
        os.kill(proc.pid, sig)
    try:
        out, err = proc.communicate(timeout=20)
    except subprocess.TimeoutExpired:
        os.killpg(proc.pid, signal.SIGKILL)
        out, err = proc.communicate()
        pytest.fail(f"still running 20 s after {NAME[sig]}: {err[-2000:]}")
    return time.monotonic() - t0, out, err


def _no_process_left(sid: int) -> None:
    left: dict[int, str] = {}
    for _ in range(10):      # an orphan that is exiting may need a moment to be reaped
        left = session_processes(sid)
        if not left:
            return
        time.sleep(0.05)
    for pid in left:
        try:
            os.kill(pid, signal.SIGKILL)
        except OSError:
            pass
    pytest.fail(f"processes outlived the command: {left}")


def _one_line(err: str, prog: str, sig: int) -> None:
    assert "Traceback" not in err, err
    lines = err.strip().splitlines()
    assert len(lines) == 1 and lines[0].startswith(f"{prog}: interrupted ({NAME[sig]})"), err


def _partials(folder: Path) -> list[str]:
    return sorted(p.relative_to(folder).as_posix() for p in folder.rglob("*") if ".part" in p.name)


# ------------------------------------------------------------------ export
@pytest.mark.gl
@pytest.mark.parametrize("sig, group", [(signal.SIGTERM, False), (signal.SIGINT, True)])
def test_export_stops_with_its_encoder_and_leaves_nothing(tmp_path: Path, sig: int,
                                                          group: bool) -> None:
    """Mid-way through encoding: ffmpeg is stopped too, the temporary MP4 removed."""
    proc = _start(["export", "--duration", "60", "--fps", "30", "--size", "320x180",
                   "--out", "eye.mp4", "--gaze"], tmp_path)

    def encoding() -> bool:
        return any(p.name.endswith(".part.mp4") and p.stat().st_size > 0
                   for p in tmp_path.iterdir()) and len(session_processes(proc.pid)) >= 2
    _wait_for(encoding, proc, 60, "encoded bytes")
    assert "ffmpeg" in " ".join(session_processes(proc.pid).values())
    dt, out, err = _interrupt(proc, sig, group)
    assert proc.returncode == EXIT[sig], err
    _one_line(err, "eyeviewer export", sig)
    assert out == ""
    assert dt < STOP_WITHIN_S, f"took {dt:.2f} s to stop"
    assert list(tmp_path.iterdir()) == []
    _no_process_left(proc.pid)


def handles_sigterm(pid: int) -> bool:
    """Whether process ``pid`` has a handler for SIGTERM (``SigCgt`` in /proc)."""
    try:
        status = Path(f"/proc/{pid}/status").read_text()
    except OSError:
        return False
    caught = next(int(line.split()[1], 16) for line in status.splitlines()
                  if line.startswith("SigCgt:"))
    return bool(caught >> (signal.SIGTERM - 1) & 1)


@pytest.mark.parametrize("sig", [signal.SIGINT, signal.SIGTERM])
@pytest.mark.parametrize("delay_s", [0.0, 0.05, 0.1, 0.2, 0.35, 0.5])
def test_a_signal_during_start_up_exits_in_one_line(tmp_path: Path, sig: int,
                                                    delay_s: float) -> None:
    """Signals in the first half second after eyeviewer's first line of code ran
    (the handlers are set first thing: then the imports, parsing, the start of
    the simulation) exit with the signal's status and one line, no traceback.
    (Before that, within Python's own start-up, Python's defaults apply.)"""
    proc = _start(["export", "--duration", "30", "--size", "64x36", "--out", "eye.mp4"],
                  tmp_path)
    t0 = time.monotonic()
    _wait_for(lambda: handles_sigterm(proc.pid), proc, 10, "the signal handlers")
    assert time.monotonic() - t0 < 0.5        # Python's own start-up, before main()
    time.sleep(delay_s)
    assert proc.poll() is None
    dt, out, err = _interrupt(proc, sig, group=False)
    assert proc.returncode == EXIT[sig], err
    _one_line(err, "eyeviewer export", sig)
    assert "no partial output was kept" in err
    assert dt < STOP_WITHIN_S, f"took {dt:.2f} s to stop"
    assert list(tmp_path.iterdir()) == []
    _no_process_left(proc.pid)


# ----------------------------------------------------------------- stimuli
def _manifest_trials(folder: Path) -> list[int]:
    with open(folder / "manifest.csv", newline="") as fh:
        return sorted({int(r["trial"]) for r in csv.DictReader(fh)})


def _markers(folder: Path) -> list[int]:
    return sorted(int(p.stem.split("-")[1]) for p in (folder / ".trials").glob("trial-*.json"))


STIMULI = ["stimuli", "--trials", "6", "--out", "set", "--duration", "4", "--fps", "15",
           "--size", "96x54", "--workers", "2", "--seed", "5"]


@pytest.mark.slow
@pytest.mark.gl
@pytest.mark.parametrize("sig, group", [(signal.SIGINT, True), (signal.SIGTERM, False)])
def test_stimuli_keeps_complete_trials_in_its_manifest_and_resumes(tmp_path: Path, sig: int,
                                                                   group: bool) -> None:
    """Interrupted after its first trial: the workers and their encoders stop, the
    complete trials stay, manifest.csv lists exactly them, and a rerun renders
    only the others."""
    out = tmp_path / "set"
    proc = _start(STIMULI, tmp_path)
    _wait_for(lambda: (out / ".trials").is_dir() and _markers(out), proc, 120,
              "a complete trial")
    assert len(session_processes(proc.pid)) >= 3        # the CLI and its two workers
    dt, _, err = _interrupt(proc, sig, group)
    assert proc.returncode == EXIT[sig], err
    _one_line(err, "eyeviewer stimuli", sig)
    assert "complete trials are kept" in err
    assert dt < STOP_WITHIN_S, f"took {dt:.2f} s to stop"
    _no_process_left(proc.pid)
    assert _partials(out) == []
    done = _markers(out)
    assert 1 <= len(done) < 6
    assert _manifest_trials(out) == done
    for t in done:
        for cond in ("jitter", "nojitter"):
            assert (out / f"trial-{t:03d}_{cond}.mp4").stat().st_size > 0
    # the videos of trials that did not complete are not there (or not listed)
    mtimes = {p.name: p.stat().st_mtime_ns for p in out.glob("trial-*.mp4")
              if int(p.name[6:9]) in done}

    rerun = subprocess.run([sys.executable, "-m", "eyeviewer.cli", *STIMULI], cwd=tmp_path,
                           capture_output=True, text=True, timeout=300)
    assert rerun.returncode == 0, rerun.stderr
    assert f"6 of 6 trials complete ({len(done)} already done, {6 - len(done)} rendered" \
        in rerun.stderr
    assert _manifest_trials(out) == [1, 2, 3, 4, 5, 6]
    assert {n: (out / n).stat().st_mtime_ns for n in mtimes} == mtimes


@pytest.mark.parametrize("delay_s", [0.3, 1.0, 2.0])
def test_stimuli_stopped_while_its_workers_start(tmp_path: Path, delay_s: float) -> None:
    """SIGTERM while the workers are still being spawned or importing: nothing
    outlives the command and the folder holds no partial file."""
    proc = _start(STIMULI, tmp_path)
    time.sleep(delay_s)
    assert proc.poll() is None
    dt, _, err = _interrupt(proc, signal.SIGTERM, group=False)
    assert proc.returncode == 143, err
    _one_line(err, "eyeviewer stimuli", signal.SIGTERM)
    assert dt < STOP_WITHIN_S, f"took {dt:.2f} s to stop"
    _no_process_left(proc.pid)
    out = tmp_path / "set"
    if out.exists():
        assert _partials(out) == []
        if (out / "manifest.csv").exists():
            assert _manifest_trials(out) == _markers(out)
