"""Render tests on Mesa llvmpipe (EGL): shaders, analytic checks, goldens, determinism."""

from __future__ import annotations

import math
from pathlib import Path
from typing import Any, Iterator

import numpy as np
import pytest

from eyeviewer.render import EyeRenderer, read_rgb, rig
from eyeviewer.render.renderer import release_framebuffer
from eyeviewer.render.resources import PROGRAMS, load_program, shader_files
from eyeviewer.sim import EyeState, Params, Simulator

pytestmark = pytest.mark.gl

HERE = Path(__file__).parent
GOLDEN = HERE / "golden"
FAILURES = HERE / "_failures"

BLUE, RED, GREEN = (0, 0, 255), (255, 0, 0), (0, 255, 0)   # pupil, iris, sclera (ids mode)


def state(**kw: Any) -> EyeState:
    base = dict(t_s=0.0, x_deg=0.0, y_deg=0.0, target_x_deg=0.0, target_y_deg=0.0,
                pupil_mm=4.0, lid_openness=1.0, lid_follow_deg=0.0, label="fixation")
    base.update(kw)
    return EyeState(**base)


class Target:
    """An EyeRenderer drawing into an fbo of the session context."""

    def __init__(self, ctx: Any, size: tuple[int, int], **kw: Any) -> None:
        self.ctx = ctx
        self.size = size
        self.color = ctx.renderbuffer(size, 4)
        self.depth = ctx.depth_renderbuffer(size)
        self.fbo = ctx.framebuffer([self.color], self.depth)
        self.renderer = EyeRenderer(ctx, **kw)

    def render(self, s: EyeState, **kw: Any) -> np.ndarray:
        self.renderer.render(s, self.fbo, **kw)
        return read_rgb(self.fbo)

    def ids(self, s: EyeState) -> np.ndarray:
        return self.render(s, ids=True, show_look_point=False)

    def release(self) -> None:
        self.renderer.release()
        release_framebuffer(self.fbo)
        self.color.release()
        self.depth.release()


@pytest.fixture(scope="module")
def pair(gl_session: Any) -> Iterator[Target]:
    t = Target(gl_session, (480, 270))
    yield t
    t.release()


def mask(img: np.ndarray, rgb: tuple[int, int, int]) -> np.ndarray:
    return np.all(img == np.array(rgb, np.uint8), axis=-1)


def centroid(m: np.ndarray) -> tuple[float, float]:
    rows, cols = np.nonzero(m)
    assert rows.size > 0, "no pixels of that kind"
    return float(cols.mean()), float(rows.mean())


def halves(m: np.ndarray) -> list[np.ndarray]:
    """The image's left half (eye 0) and right half (eye 1), zero outside."""
    w = m.shape[1]
    left, right = m.copy(), m.copy()
    left[:, w // 2:] = False
    right[:, :w // 2] = False
    return [left, right]


# ------------------------------------------------------------------ shaders
def test_every_shader_compiles(ctx: Any) -> None:
    used: set[str] = set()
    for name, files in PROGRAMS.items():
        prog = load_program(ctx, name)
        assert prog.glo > 0, name
        prog.release()
        used.update(files)
    stages = [f for f in shader_files() if f.endswith((".vert", ".frag"))]
    assert set(stages) <= used, f"shader files that no program compiles: {set(stages) - used}"


def test_context_is_llvmpipe(ctx: Any) -> None:
    assert "llvmpipe" in ctx.info["GL_RENDERER"].lower()


# ---------------------------------------------------------------- analytic
def test_pupil_centroid_follows_gaze(ctx: Any, pair: Target) -> None:
    """+x gaze moves both pupils to the viewer's right in the image, +y moves them up."""
    def pupils(x: float, y: float) -> list[tuple[float, float]]:
        img = pair.ids(state(x_deg=x, y_deg=y))
        return [centroid(h) for h in halves(mask(img, BLUE))]
    centre, right, left = pupils(0, 0), pupils(12, 0), pupils(-12, 0)
    up, down = pupils(0, 8), pupils(0, -8)
    for e in range(2):
        assert right[e][0] > centre[e][0] + 3 > left[e][0] + 6       # columns grow rightwards
        assert abs(right[e][1] - centre[e][1]) < 1.5
        assert up[e][1] < centre[e][1] - 2 < down[e][1] - 4          # rows grow downwards
    assert pair.renderer.eyes == 2


def test_pupil_area_grows_with_diameter(ctx: Any, pair: Target) -> None:
    sizes = [2.0, 3.0, 4.5, 6.0, 7.5]
    areas = [int(mask(pair.ids(state(pupil_mm=d)), BLUE).sum()) for d in sizes]
    assert all(b > a for a, b in zip(areas, areas[1:])), areas
    ratio = areas[-1] / areas[0]
    assert 0.6 * (7.5 / 2.0) ** 2 < ratio < 1.4 * (7.5 / 2.0) ** 2, (areas, ratio)
    # the iris ring shrinks as the pupil dilates (the iris stays the same size)
    iris = [int(mask(pair.ids(state(pupil_mm=d)), RED).sum()) for d in (2.0, 7.5)]
    assert iris[1] < iris[0]


@pytest.mark.parametrize("gaze", [(0, 0), (15, 10), (-15, -12), (10, -14), (-12, 12)])
def test_closed_lid_hides_every_iris_pixel(ctx: Any, pair: Target, gaze: tuple[int, int]) -> None:
    x, y = gaze
    follow = 0.8 * y
    opened = pair.ids(state(x_deg=x, y_deg=y, lid_follow_deg=follow, pupil_mm=7.0))
    assert mask(opened, RED).sum() > 500 and mask(opened, BLUE).sum() > 100
    shut = pair.ids(state(x_deg=x, y_deg=y, lid_follow_deg=follow, pupil_mm=7.0,
                          lid_openness=0.0))
    for colour in (RED, BLUE, GREEN):
        assert mask(shut, colour).sum() == 0, f"{colour} pixels visible through a closed lid"


def test_lid_closes_progressively(ctx: Any, pair: Target) -> None:
    visible = [int((mask(pair.ids(state(lid_openness=o)), RED)
                    | mask(pair.ids(state(lid_openness=o)), BLUE)).sum())
               for o in (1.0, 0.6, 0.3, 0.1)]
    assert all(b < a for a, b in zip(visible, visible[1:])), visible


def test_upper_lid_follows_vertical_gaze(ctx: Any, pair: Target) -> None:
    """Looking down with lid coupling covers more of the eye's top than without it."""
    coupled = pair.ids(state(y_deg=-15, lid_follow_deg=-12.0))
    fixed = pair.ids(state(y_deg=-15, lid_follow_deg=0.0))

    def top(img: Any) -> int:
        return int(np.nonzero(mask(img, GREEN) | mask(img, RED) | mask(img, BLUE))[0].min())

    assert top(coupled) > top(fixed) + 2


def test_listing_law_zero_torsion() -> None:
    for x in np.linspace(-30, 30, 7):
        for y in np.linspace(-25, 25, 6):
            for q, c in zip(rig.eye_quaternions(x, y, 0.6), rig.eye_centres_m(2)):
                assert abs(q[2]) < 1e-12, "rotation axis must lie in Listing's plane (z = 0)"
                assert abs(rig.torsion_deg(q)) < 1e-9
                sight = rig.rotate(q, rig.PRIMARY)
                want = rig.look_point_m(x, y, 0.6) - c
                np.testing.assert_allclose(sight, want / np.linalg.norm(want), atol=1e-12)
                m = rig.quaternion_to_matrix(q)
                np.testing.assert_allclose(m @ rig.PRIMARY, sight, atol=1e-6)
    # the check can fail: a Fick gimbal (yaw, then pitch about the turned axis) has torsion
    import pyrr
    yaw = pyrr.quaternion.create_from_axis_rotation(np.array([0.0, 1.0, 0.0]), 0.5)
    pitch = pyrr.quaternion.create_from_axis_rotation(np.array([1.0, 0.0, 0.0]), -0.4)
    assert abs(rig.torsion_deg(pyrr.quaternion.cross(yaw, pitch))) > 3.0


def test_vergence_converges_on_near_look_point() -> None:
    d = 0.25
    target = rig.look_point_m(3.0, -2.0, d)
    rays = [(c, rig.rotate(q, rig.PRIMARY))
            for q, c in zip(rig.eye_quaternions(3.0, -2.0, d), rig.eye_centres_m(2))]
    (p0, u), (p1, v) = rays
    # closest points of the two lines of sight coincide with the look point
    w0 = p0 - p1
    a, b, c, dd, e = u @ u, u @ v, v @ v, u @ w0, v @ w0
    s = (b * e - c * dd) / (a * c - b * b)
    t = (a * e - b * dd) / (a * c - b * b)
    np.testing.assert_allclose(p0 + s * u, target, atol=1e-9)
    np.testing.assert_allclose(p1 + t * v, target, atol=1e-9)
    # straight ahead: the vergence angle is 2 atan(IPD / 2 / D)
    q0, q1 = rig.eye_quaternions(0.0, 0.0, d)
    ang = math.degrees(math.acos(rig.rotate(q0, rig.PRIMARY) @ rig.rotate(q1, rig.PRIMARY)))
    assert ang == pytest.approx(2 * math.degrees(math.atan(rig.IPD_M / 2 / d)), rel=1e-9)


def test_rendered_pupils_converge_for_near_plane(ctx: Any) -> None:
    near, far = Target(ctx, (480, 270), plane_distance_m=0.2), Target(ctx, (480, 270),
                                                                      plane_distance_m=10.0)
    try:
        pn = [centroid(h) for h in halves(mask(near.ids(state()), BLUE))]
        pf = [centroid(h) for h in halves(mask(far.ids(state()), BLUE))]
    finally:
        near.release()
        far.release()
    assert pn[0][0] > pf[0][0] + 1.0      # the eye on the viewer's left turns right (nasal)
    assert pn[1][0] < pf[1][0] - 1.0      # the eye on the viewer's right turns left (nasal)


# ------------------------------------------------------- pixels and the dot
def test_look_point_pixel_round_trip_and_dot(ctx: Any, pair: Target) -> None:
    r = pair.renderer
    vp = (0, 0, 480, 270)
    assert r.look_point_to_pixel(0, 0, vp) == pytest.approx((240, 135))
    px, py = r.look_point_to_pixel(-10.0, 6.0, vp)
    assert px < 240 and py < 135                       # left and up: top-left quadrant
    assert r.pixel_to_look_point(px, py, vp) == pytest.approx((-10.0, 6.0))
    # a viewport in the right half of a 960-wide window, the top row is row 0
    vp2 = (480, 0, 480, 270)
    x, y = r.look_point_to_pixel(5.0, -3.0, vp2, target_height=270)
    assert r.pixel_to_look_point(x, y, vp2, target_height=270) == pytest.approx((5.0, -3.0))
    # the dot is drawn where look_point_to_pixel says (also checks read_rgb's orientation)
    img = pair.render(state(target_x_deg=-10.0, target_y_deg=6.0))
    plain = pair.render(state(target_x_deg=-10.0, target_y_deg=6.0), show_look_point=False)
    changed = np.any(img != plain, axis=-1)
    cx, cy = centroid(changed)
    assert (cx, cy) == pytest.approx((px - 0.5, py - 0.5), abs=1.0)


def test_viewport_renders_into_part_of_the_target(ctx: Any) -> None:
    t = Target(ctx, (320, 180))
    try:
        t.fbo.clear(1.0, 1.0, 1.0, 1.0)
        t.renderer.render(state(), t.fbo, viewport=(160, 0, 160, 180), clear=True)
        img = read_rgb(t.fbo)
    finally:
        t.release()
    assert np.all(img[:, :160] == 255)                     # left half untouched
    assert not np.all(img[:, 160:] == 255)


# ---------------------------------------------------------------- goldens
GOLDEN_STATES = {
    "pair_neutral": (2, state()),
    "pair_up_right_dilated": (2, state(x_deg=12, y_deg=8, target_x_deg=12, target_y_deg=8,
                                       lid_follow_deg=6.4, pupil_mm=6.5)),
    "pair_half_blink_down": (2, state(x_deg=-8, y_deg=-10, lid_follow_deg=-8.0,
                                      lid_openness=0.45, pupil_mm=3.0)),
    "single_eye": (1, state(x_deg=-6, y_deg=3, target_x_deg=-6, target_y_deg=3,
                            lid_follow_deg=2.4)),
}


@pytest.mark.parametrize("name", sorted(GOLDEN_STATES))
def test_golden_images(ctx: Any, name: str, regenerate_golden: bool) -> None:
    from PIL import Image
    eyes, s = GOLDEN_STATES[name]
    t = Target(ctx, (320, 180), eyes=eyes)
    try:
        img = t.render(s)
    finally:
        t.release()
    path = GOLDEN / f"{name}.png"
    if regenerate_golden or not path.exists():
        GOLDEN.mkdir(parents=True, exist_ok=True)
        Image.fromarray(img).save(path, optimize=True)
        if not regenerate_golden:
            pytest.fail(f"no golden image {path.name}; wrote one: inspect it and commit it")
        return
    want = np.asarray(Image.open(path).convert("RGB"))
    assert want.shape == img.shape
    diff = np.abs(img.astype(np.int16) - want.astype(np.int16))
    mean, bad = float(diff.mean()), float((diff.max(axis=-1) > 40).mean())
    if mean > 1.5 or bad > 0.003:
        FAILURES.mkdir(parents=True, exist_ok=True)
        Image.fromarray(img).save(FAILURES / f"{name}_actual.png")
        Image.fromarray(want).save(FAILURES / f"{name}_expected.png")
        Image.fromarray(np.clip(diff * 4, 0, 255).astype(np.uint8)).save(
            FAILURES / f"{name}_diff.png")
        pytest.fail(f"{name}: mean |diff| {mean:.2f} (max 1.5), {100 * bad:.2f}% pixels off by "
                    f"> 40 (max 0.3%); images in {FAILURES}")


# ------------------------------------------------------------- determinism
def frames(t: Target, seed: int, n: int = 8, fps: int = 30) -> list[np.ndarray]:
    params = Params()
    sim = Simulator(params, seed=seed)
    out = [t.render(sim.state())]
    for k in range(1, n):
        out.append(t.render(sim.advance_to_ns(round(k * 1e9 / fps))))
    return out


def test_identical_frames_for_identical_seeds(ctx: Any) -> None:
    t = Target(ctx, (160, 90))
    try:
        a, b, c = frames(t, 7), frames(t, 7), frames(t, 8)
    finally:
        t.release()
    for x, y in zip(a, b):
        assert np.array_equal(x, y)
    assert any(not np.array_equal(x, z) for x, z in zip(a, c))


def test_renderer_rejects_bad_arguments(ctx: Any) -> None:
    with pytest.raises(ValueError, match="eyes"):
        EyeRenderer(ctx, eyes=3)
    with pytest.raises(ValueError, match="plane_distance_m"):
        EyeRenderer(ctx, plane_distance_m=0.0)


def _incremental_sequence() -> list[EyeState]:
    sim = Simulator(Params(), seed=1)
    seq = [sim.state()] + [sim.advance_to_ns(k * 100_000_000) for k in range(1, 60)]
    return seq + [state(x_deg=x, y_deg=y, lid_openness=o, lid_follow_deg=f, pupil_mm=p,
                        target_x_deg=tx, target_y_deg=ty)
                  for x, y, o, f, p, tx, ty in [
                      (35, 0, 1, 0, 3, 19, 0), (-35, 25, 1, 14, 8, -19, 14),
                      (0, -30, 1, -14, 2, 0, -14), (10, 10, 0, 0, 4, 5, 5),
                      (0, 0, 0.3, 0, 4, 0, 0), (-20, -20, 0.6, -8, 9, 0, 0)]]


@pytest.mark.parametrize("restore", ["whole copy", "region copy"])
def test_incremental_frames_equal_full_frames(ctx: Any, restore: str) -> None:
    """Redrawing only the region a state can change (``reuse=True``) gives the
    very image of a full redraw, through saccades, blinks, extreme gaze and lid
    follow, and a dot that appears, moves away from the eyes and disappears;
    with the static skin restored by copying whole framebuffers, and by copying
    only the redrawn region (glCopyImageSubData, as OffscreenRenderer does)."""
    from eyeviewer.render.offscreen import egl_copy_image
    size = (320, 180)
    full, part = Target(ctx, size), Target(ctx, size)
    if restore == "region copy":
        part.renderer.copy_image = egl_copy_image()
        assert part.renderer.copy_image is not None and ctx.version_code >= 430
    dirty = []
    try:
        for i, s in enumerate(_incremental_sequence()):
            dot = i % 5 in (1, 2)
            want = full.render(s, show_look_point=dot)
            got = part.render(s, show_look_point=dot, reuse=True)
            dirty.append(part.renderer.last_dirty)
            assert np.array_equal(got, want), f"frame {i} differs from a full redraw"
        s = _incremental_sequence()[3]
        assert np.array_equal(part.render(s, ids=True, reuse=True), full.ids(s))
        assert np.array_equal(part.render(s, reuse=True), full.render(s))   # after ids
    finally:
        full.release()
        part.release()
    small = [d for d in dirty[1:] if d[2] * d[3] < 0.6 * size[0] * size[1]]
    assert len(small) >= len(dirty) // 2, "the incremental path was not exercised"


def test_offscreen_reads_back_only_what_changed(ctx: Any) -> None:
    """OffscreenRenderer reads back only the redrawn rectangle into its last
    image: every image it returns equals a full readback of its framebuffer."""
    from eyeviewer.render import OffscreenRenderer
    with OffscreenRenderer((320, 180)) as r:
        for i, s in enumerate(_incremental_sequence()):
            got = r.render(s, show_look_point=i % 5 in (1, 2))
            assert np.array_equal(got, read_rgb(r.fbo)), f"frame {i}"
            assert got.flags.writeable and got.flags.c_contiguous
        assert r.renderer.last_dirty[2] < 320


@pytest.mark.parametrize("eyes", [2, 1])
def test_lid_rectangles_lose_nothing(ctx: Any, eyes: int) -> None:
    """The lid passes draw only the triangles near this frame's margins and the
    eyes only in the fissures' rectangles (``EyeRenderer.lid_culling``);
    with those limits lifted (every lid triangle in both passes, the eyes
    unscissored) the images are the same, for
    open, half-closed and closed lids, lid follow at both ends of its range and
    gaze far off-centre.  The static-skin cache gives the same images too."""
    size = (320, 180)
    states = [state(x_deg=x, y_deg=y, lid_openness=o, lid_follow_deg=f, pupil_mm=p)
              for x, y, o, f, p in [(0, 0, 1, 0, 4), (35, 0, 1, 0, 3), (-35, 28, 1, 16, 8),
                                    (0, -30, 1, -16, 2), (20, 25, 0.5, 12, 5),
                                    (-10, -25, 0.2, -12, 5), (0, 0, 0, 0, 4),
                                    (0, 20, 0.05, 16, 4)]]
    t = Target(ctx, size, eyes=eyes)
    try:
        limited = [t.render(s, show_look_point=False) for s in states]
        uncached = []
        t.renderer.cache_static = False
        uncached = [t.render(s, show_look_point=False) for s in states]
        culled = sum(t.renderer.last_lid_triangles[:2])
        t.renderer.lid_culling = False
        free = [t.render(s, show_look_point=False) for s in states]
        assert sum(t.renderer.last_lid_triangles[:2]) > culled   # the switch does lift them
    finally:
        t.release()
    for i, (a, b, c) in enumerate(zip(limited, uncached, free)):
        assert np.array_equal(a, c), f"state {i}: the lid rectangles cut something off"
        assert np.array_equal(b, c), f"state {i}: the cached skin differs from drawing it"
