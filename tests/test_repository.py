"""What a checkout ships beside the code: the documents the README points to, a LICENSE."""

from __future__ import annotations

import re
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[1]

pytestmark = pytest.mark.skipif(not (ROOT / "pyproject.toml").exists(),
                                reason="not run from a checkout")


def test_readme_links_to_files_that_exist():
    text = (ROOT / "README.md").read_text(encoding="utf-8")
    links = [t for t in re.findall(r"\]\(([^)#\s]+)", text) if "://" not in t]
    assert "docs/MODEL.md" in links and "LICENSE" in links
    missing = [t for t in links if not (ROOT / t).exists()]
    assert not missing, f"README links to files not in the repository: {missing}"
    # a bare mention of a document names one that is there (MODEL.md once was not)
    for name in set(re.findall(r"\b([A-Z]+\.md)\b", text)):
        assert (ROOT / name).exists() or (ROOT / "docs" / name).exists(), name


def test_license_is_mit_as_pyproject_says():
    lic = (ROOT / "LICENSE").read_text(encoding="utf-8")
    assert lic.startswith("MIT License") and "the eyeviewer developers" in lic
    assert 'license = { text = "MIT" }' in (ROOT / "pyproject.toml").read_text()


def test_model_md_points_nowhere_outside_the_repository():
    text = (ROOT / "docs" / "MODEL.md").read_text(encoding="utf-8")
    assert "../" not in text


def test_tests_mirror_the_package_layers():
    """Each layer of the package (a subpackage, and the command line) has its folder
    of tests, so a layer's tests are found where its code is."""
    layers = sorted(p.parent.name for p in (ROOT / "eyeviewer").glob("*/__init__.py"))
    assert {"sim", "io", "render", "app", "pipelines"} <= set(layers), layers
    missing = [name for name in [*layers, "cli"]
               if not any((ROOT / "tests" / name).glob("test_*.py"))]
    assert not missing, f"layers without a tests/<layer>/ folder of tests: {missing}"
