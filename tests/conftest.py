"""Shared pytest fixtures.

``ctx``: the one GL context of the test session (made by
``eyeviewer.render.create_context``: headless EGL), checked to be Mesa llvmpipe
(so render tests cannot silently run elsewhere), with ``ctx.error`` asserted
clean before and after every test.  ``--regenerate-golden`` rewrites the golden
images of tests/render instead of comparing against them.

GL modules are imported lazily, so that collecting the simulation tests does
not load moderngl (tests assert that ``import eyeviewer.sim`` stays GL-free).
"""

from __future__ import annotations

import os
from typing import Any, Iterator

import pytest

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
