"""Start-up stays light: the command line imports no scipy.signal, GL, GUI or plotting.

Run in a fresh interpreter (a subprocess): the test session itself has imported
everything long before.
"""

import json
import subprocess
import sys

import pytest

HEAVY = ("scipy.signal", "scipy", "moderngl", "imgui_bundle", "glfw", "matplotlib", "sklearn")


def _loaded(code: str) -> list[str]:
    probe = f"import sys, json\n{code}\nprint(json.dumps(sorted(sys.modules)))"
    out = subprocess.run([sys.executable, "-c", probe], capture_output=True, text=True,
                         check=True).stdout
    return json.loads(out.strip().splitlines()[-1])


@pytest.mark.parametrize("code", [
    "import eyeviewer",
    "import eyeviewer.cli",
    "import eyeviewer.cli as c; c.build_parser()",
    "import eyeviewer.sim.params, eyeviewer.sim.sources",
    "import eyeviewer.io.presets as p; p.bundled()",
])
def test_start_up_imports_nothing_heavy(code):
    mods = _loaded(code)
    heavy = [m for m in HEAVY if m in mods]
    assert not heavy, f"{code!r} imported {heavy}"


def test_version_and_presets_without_scipy():
    code = ("import eyeviewer.cli as c, contextlib, io\n"
            "with contextlib.redirect_stdout(io.StringIO()):\n"
            "    c.main(['presets'])\n"
            "    try:\n        c.main(['--version'])\n    except SystemExit:\n        pass")
    mods = _loaded(code)
    assert "scipy" not in mods and "moderngl" not in mods


def test_lazy_names_still_resolve():
    import eyeviewer
    import eyeviewer.sim as sim
    assert eyeviewer.Params is sim.Params and callable(eyeviewer.simulate)
    assert sim.Simulator.__module__ == "eyeviewer.sim.simulator"
    assert set(sim.__all__) <= set(dir(sim))
    with pytest.raises(AttributeError):
        sim.NoSuchName
    with pytest.raises(AttributeError):
        eyeviewer.NoSuchName


def test_asc_writer_does_not_import_the_gaze_module():
    """io/gaze uses io/asc; the other way round would be an import cycle."""
    mods = _loaded("import eyeviewer.io.asc")
    assert "eyeviewer.io.gaze" not in mods and "eyeviewer.io.bids" in mods
