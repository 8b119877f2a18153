"""The wheel ships shaders/ and assets/, and code finds them through the package."""

import subprocess
import sys
import zipfile
from pathlib import Path

import eyeviewer
from eyeviewer.resources import asset_dir, shader_dir

ROOT = Path(__file__).resolve().parents[1]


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
    assert any(n.endswith(".dist-info/licenses/LICENSE") for n in names)   # MIT, as declared


def test_every_third_party_import_is_a_declared_dependency():
    """Each module eyeviewer imports (at any depth) comes from a distribution named
    in pyproject's dependencies, so a plain `pip install .` has it (pillow once came
    in only through the test extras)."""
    import ast
    import importlib.metadata as md
    import re
    import sys as _sys

    if not (ROOT / "pyproject.toml").exists():
        import pytest
        pytest.skip("not run from a checkout")
    text = (ROOT / "pyproject.toml").read_text()
    deps_block = text.split("dependencies = [", 1)[1].split("]", 1)[0]
    declared = {re.split(r"[<>=;\[ ]", d.strip().strip('",'))[0].lower().replace("_", "-")
                for d in deps_block.splitlines() if d.strip().strip('",')}
    dist_of = md.packages_distributions()
    std = set(_sys.stdlib_module_names)
    missing = {}
    for path in (ROOT / "eyeviewer").rglob("*.py"):
        for node in ast.walk(ast.parse(path.read_text())):
            names = []
            if isinstance(node, ast.Import):
                names = [a.name for a in node.names]
            elif isinstance(node, ast.ImportFrom) and node.level == 0 and node.module:
                names = [node.module]
            for name in names:
                top = name.split(".")[0]
                if top in std or top == "eyeviewer":
                    continue
                dists = {d.lower().replace("_", "-") for d in dist_of.get(top, [top])}
                if not dists & declared:
                    missing.setdefault(top, set()).add(str(path.relative_to(ROOT)))
    assert not missing, f"imported but not declared in pyproject dependencies: {missing}"
