"""The wheel ships shaders/ and assets/, and code finds them through the package."""

import subprocess
import sys
import zipfile
from pathlib import Path

import eyeviewer
from eyeviewer.resources import asset_dir, shader_dir

ROOT = Path(__file__).resolve().parents[2]


def test_resources_are_found():
    assert (shader_dir() / "eye.frag").is_file()
    assert (asset_dir() / "presets" / "chapter.toml").is_file()
    pkg = Path(eyeviewer.__file__).resolve().parent
    if not (pkg.parent / "pyproject.toml").exists():     # installed, not a checkout
        assert shader_dir().is_relative_to(pkg) and asset_dir().is_relative_to(pkg)


def test_wheel_contains_shaders_assets_and_py_typed(tmp_path):
    if not (ROOT / "pyproject.toml").exists():
        import pytest
        pytest.skip("not run from a checkout")
    r = subprocess.run([sys.executable, "-m", "pip", "wheel", "--no-deps", "-q", "-w",
                        str(tmp_path), str(ROOT)], capture_output=True, text=True)
    assert r.returncode == 0, r.stderr
    wheel = next(tmp_path.glob("eyeviewer-*.whl"))
    names = set(zipfile.ZipFile(wheel).namelist())
    shaders = {p.name for p in (ROOT / "shaders").iterdir() if p.is_file()}
    assert shaders and all(f"eyeviewer/_data/shaders/{s}" in names for s in shaders)
    assert "eyeviewer/_data/assets/presets/chapter.toml" in names
    assert "eyeviewer/py.typed" in names
    assert "eyeviewer/sim/simulator.py" in names
