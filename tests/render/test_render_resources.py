"""Shader and asset lookup by name (checkout or wheel), include expansion, errors."""

from __future__ import annotations

import numpy as np
import pytest

from eyeviewer.render import resources


def test_shader_folder_and_sources() -> None:
    names = resources.shader_files()
    for vert, frag in resources.PROGRAMS.values():
        assert vert in names and frag in names
    src = resources.shader_source("eye.frag")
    assert "#include" not in src                       # includes expanded
    assert "lid_margins" in src and "R_CORNEA" in src
    assert resources.shader_source("eye.frag") is src  # cached


def test_missing_shader_and_program_and_asset() -> None:
    with pytest.raises(resources.ResourceError, match="nope.frag"):
        resources.shader_source("nope.frag")
    with pytest.raises(resources.ResourceError, match="no program"):
        resources.load_program(None, "nope")
    with pytest.raises(resources.ResourceError, match="asset"):
        resources.asset_path("nope.png")
    assert resources.asset_path("readme/frame.png").is_file()


def test_mesh_constants_match_the_shaders() -> None:
    from eyeviewer.render import meshes
    src = resources.shader_source("common.glsl")
    consts = {line.split()[1]: float(line.split()[2]) for line in src.splitlines()
              if line.startswith("#define") and len(line.split()) == 3
              and line.split()[2][0].isdigit()}
    for name in ("R_EYE", "R_CORNEA", "R_LIMBUS", "Z_LIMBUS", "Z_CORNEA"):
        assert consts[name] == pytest.approx(getattr(meshes, name), abs=1e-5), name
    lids = {line.split()[1]: float(line.split()[2]) for line in
            resources.shader_source("lids.glsl").splitlines() if line.startswith("#define")}
    for name in ("W_MED", "W_LAT", "U_TOP", "L_BOT", "C_MID"):
        assert lids[name] == getattr(meshes, f"LID_{name}"), name
    assert meshes.R_LID > meshes.Z_APEX        # the lid shell encloses the cornea


def test_eyeball_proxy_encloses_the_globe() -> None:
    """The eye shader ray-casts the analytic globe from the proxy mesh's pixels, so
    the mesh must enclose it: every point of the surface (random points on the
    corneal cap and the scleral sphere out to 110 deg, not the construction's own
    samples) lies inside the convex mesh; and it stays a coarse proxy."""
    from eyeviewer.render import meshes
    m = meshes.eyeball_mesh()
    assert m.is_convex and m.is_watertight
    rng = np.random.default_rng(7)
    n = 20000
    phi = rng.uniform(0, 2 * np.pi, n)
    a = rng.uniform(0, np.arcsin(meshes.R_LIMBUS / meshes.R_CORNEA), n)        # cornea
    b = rng.uniform(np.arcsin(meshes.R_LIMBUS / meshes.R_EYE), np.radians(110), n)
    cornea = np.c_[meshes.R_CORNEA * np.sin(a) * np.cos(phi),
                   meshes.R_CORNEA * np.sin(a) * np.sin(phi),
                   meshes.Z_CORNEA + meshes.R_CORNEA * np.cos(a)]
    sclera = meshes.R_EYE * np.c_[np.sin(b) * np.cos(phi), np.sin(b) * np.sin(phi), np.cos(b)]
    pts = np.concatenate([cornea, sclera])
    d = np.einsum("ij,ij->i", m.face_normals, m.vertices[m.faces[:, 0]])
    assert (pts @ m.face_normals.T - d).max() < 0.0
    assert m.vertices[:, 2].max() > meshes.Z_APEX          # (the apex too)
    assert len(m.faces) <= 200
