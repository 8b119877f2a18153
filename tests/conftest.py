"""Shared pytest fixtures.

``ctx``: the one GL context of the test session (made by
``eyeviewer.render.create_context``: headless EGL), checked to be Mesa llvmpipe
(so render tests cannot silently run elsewhere), with ``ctx.error`` asserted
clean before and after every test.  ``--regenerate-golden`` rewrites the golden
images of tests/render instead of comparing against them.

``display``: the X display of the GUI tests (marked ``gui``, in tests/app and
tests/cli).  With ``DISPLAY`` set they use it; otherwise they start ``Xvfb``
themselves.  Where no display can be had they are skipped, except when
``CI=true``: there they fail (the CI installs Xvfb).  ``cli_env``: the
environment for running ``eyeviewer`` from this checkout in a subprocess.

GL modules are imported lazily, so that collecting the simulation tests does
not load moderngl (tests assert that ``import eyeviewer.sim`` stays GL-free).
"""

from __future__ import annotations

import os
import shutil
import subprocess
import time
from pathlib import Path
from typing import Any, Iterator

import pytest

REPO = Path(__file__).resolve().parents[1]

#: substring the GL renderer string must contain (override for other drivers)
EXPECTED_RENDERER = os.environ.get("EYEVIEWER_EXPECT_RENDERER", "llvmpipe")


def pytest_addoption(parser: Any) -> None:
    parser.addoption("--regenerate-golden", action="store_true", default=False,
                     help="rewrite tests/render/golden/*.png from the current renderer")


@pytest.fixture(scope="session")
def regenerate_golden(request: Any) -> bool:
    return bool(request.config.getoption("--regenerate-golden"))


@pytest.fixture(scope="session")
def gl_session() -> Iterator[Any]:
    """The session's GL context (use ``ctx`` in tests; this one has no error checks)."""
    from eyeviewer.render import create_context
    context = create_context(standalone=True)
    renderer = context.info["GL_RENDERER"]
    assert EXPECTED_RENDERER.lower() in renderer.lower(), (
        f"render tests must run on {EXPECTED_RENDERER!r} (Mesa software GL through EGL), "
        f"got GL_RENDERER = {renderer!r}; set EYEVIEWER_EXPECT_RENDERER to override")
    yield context
    context.release()


@pytest.fixture
def ctx(gl_session: Any) -> Iterator[Any]:
    """The GL context, with ``ctx.error`` checked before and after the test."""
    before = gl_session.error          # reading the error also clears it
    assert before == "GL_NO_ERROR", f"GL error before the test: {before}"
    yield gl_session
    after = gl_session.error
    assert after == "GL_NO_ERROR", f"GL error after the test: {after}"


def _start_xvfb() -> tuple[subprocess.Popen | None, str | None, str]:
    exe = shutil.which("Xvfb")
    if exe is None:
        return None, None, "Xvfb is not installed (apt-get install -y xvfb)"
    r, w = os.pipe()
    # -terminate: the server exits when its last client (this test process) goes,
    # even if the process dies without running the fixture's teardown
    proc = subprocess.Popen([exe, "-displayfd", str(w), "-screen", "0", "1280x720x24",
                             "-nolisten", "tcp", "-terminate"], pass_fds=(w,),
                            stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)
    os.close(w)
    deadline = time.monotonic() + 20
    buf = b""
    os.set_blocking(r, False)
    while time.monotonic() < deadline and b"\n" not in buf:
        try:
            chunk = os.read(r, 64)
            if not chunk and proc.poll() is not None:
                break
            buf += chunk
        except BlockingIOError:
            time.sleep(0.05)
    os.close(r)
    if b"\n" not in buf:
        proc.kill()
        return None, None, "Xvfb did not start"
    return proc, ":" + buf.decode().strip(), ""


@pytest.fixture(scope="session")
def display():
    """The X display the GUI tests run on (its name, e.g. ':99')."""
    ci = os.environ.get("CI", "").lower() == "true"
    proc = None
    name = os.environ.get("DISPLAY")
    if not name:
        proc, name, why = _start_xvfb()
        if name is None:
            if ci:
                pytest.fail(f"CI=true but no X display for the GUI tests: {why}")
            pytest.skip(f"no X display for the GUI tests: {why}")
        os.environ["DISPLAY"] = name
    from eyeviewer.app.viewer import display_problem
    why = display_problem()
    if why is not None:
        if proc is not None:
            proc.terminate()
            proc.wait(10)
            os.environ.pop("DISPLAY", None)
        if ci:
            pytest.fail(f"CI=true but the viewer cannot use display {name}: {why}")
        pytest.skip(f"the viewer cannot use display {name}: {why}")
    yield name
    import glfw
    glfw.terminate()
    if proc is not None:
        proc.terminate()
        proc.wait(10)
        os.environ.pop("DISPLAY", None)


@pytest.fixture
def cli_env():
    """``cli_env(**extra)``: the environment for running ``eyeviewer`` from this checkout."""
    def make(**extra: str) -> dict[str, str]:
        env = dict(os.environ)
        env["PYTHONPATH"] = os.pathsep.join([str(REPO), env.get("PYTHONPATH", "")]).rstrip(
            os.pathsep)
        env.update(extra)
        return env
    return make
