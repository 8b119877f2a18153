"""The eye renderer: one :class:`~eyeviewer.sim.EyeState` into one framebuffer.

All GL objects (programs, buffers, vertex arrays, textures) are created once
in :meth:`EyeRenderer.__init__` and released in :meth:`EyeRenderer.release`;
per frame only uniforms change.  The scene is in millimetres in the head frame
of :mod:`eyeviewer.render.rig`; a camera sits at 0.6 m in front of the face on
the primary axis (the viewer's place) and frames the eye pair.
"""

from __future__ import annotations

import math
from typing import Any

import numpy as np
from numpy.typing import NDArray

from . import meshes, rig, textures
from .meshes import CAMERA_MM, FILL_DIR, KEY_DIR
from .resources import PROGRAMS, load_program

#: the look point is drawn on a plane whose viewport half-width spans this gaze angle
LOOK_HALF_WIDTH_DEG = 20.0
#: the region that the camera keeps in view (mm, width x height) for 2 eyes / 1 eye
FRAME_MM = {2: (104.0, 44.0), 1: (44.0, 30.0)}
CLEAR_RGB = (0.06, 0.045, 0.04)
#: static-skin images kept, one per viewport size (the viewer's compare mode
#: shows two pairs whose sizes can differ by a pixel)
FAR_CACHE_SIZES = 2
#: per-size geometry kept (a resized window makes a new size every frame)
GEOMETRY_SIZES = 4

Viewport = tuple[int, int, int, int]


def _unit(v: NDArray[np.float64]) -> tuple[float, float, float]:
    v = np.asarray(v, float) / np.linalg.norm(v)
    return float(v[0]), float(v[1]), float(v[2])


def perspective(fovy_rad: float, aspect: float, near: float, far: float) -> NDArray[np.float32]:
    """OpenGL projection matrix (column vectors, row-major numpy array)."""
    f = 1.0 / math.tan(fovy_rad / 2.0)
    return np.array([[f / aspect, 0, 0, 0], [0, f, 0, 0],
                     [0, 0, (far + near) / (near - far), 2 * far * near / (near - far)],
                     [0, 0, -1, 0]], np.float32)


def release_framebuffer(fbo: Any) -> None:
    """Release ``fbo``, first binding framebuffer 0 if ``fbo`` is the bound one.

    (moderngl re-binds the "current" framebuffer after creating another; a
    released current one would then raise GL_INVALID_OPERATION.)
    """
    ctx = fbo.ctx
    if ctx.fbo is fbo:
        ctx.detect_framebuffer(0).use()
    fbo.release()


def _clip_rect(r: tuple[int, int, int, int], vp: Viewport) -> Viewport:
    """Corners ``(x0, y0, x1, y1)`` clipped to ``vp`` -> ``(x, y, w, h)``."""
    x0, y0 = max(int(r[0]), vp[0]), max(int(r[1]), vp[1])
    x1, y1 = min(int(r[2]), vp[0] + vp[2]), min(int(r[3]), vp[1] + vp[3])
    return (x0, y0, max(x1 - x0, 0), max(y1 - y0, 0))


def _union(*rects: Viewport | None) -> Viewport:
    """Bounding ``(x, y, w, h)`` of the non-empty rectangles given."""
    rs = [r for r in rects if r is not None and r[2] > 0 and r[3] > 0]
    if not rs:
        return (0, 0, 0, 0)
    x0, y0 = min(r[0] for r in rs), min(r[1] for r in rs)
    x1, y1 = max(r[0] + r[2] for r in rs), max(r[1] + r[3] for r in rs)
    return (x0, y0, x1 - x0, y1 - y0)


def _intersect(a: Viewport, b: Viewport) -> Viewport:
    """Intersection of two ``(x, y, w, h)`` rectangles (empty: zero size)."""
    return _clip_rect((a[0], a[1], a[0] + a[2], a[1] + a[3]), b)


def _image_target(obj: Any) -> int:
    """GL target of a moderngl texture or renderbuffer (for glCopyImageSubData)."""
    return 0x8D41 if type(obj).__name__ == "Renderbuffer" else 0x0DE1  # RENDERBUFFER, TEXTURE_2D


def _multisampled(target: Any) -> bool:
    return any(getattr(a, "samples", 0) for a in target.color_attachments)


class EyeRenderer:
    """Draws the eye pair (or a single eye) for one state into a framebuffer.

    Parameters
    ----------
    ctx : a ``moderngl.Context`` (see :func:`eyeviewer.render.create_context`).
    eyes : 2 (pair, default) or 1.
    plane_distance_m : distance of the look plane (m); the eyes converge on the
        gaze point at this distance.
    """

    def __init__(self, ctx: Any, *, eyes: int = 2, plane_distance_m: float = 0.6) -> None:
        if eyes not in (1, 2):
            raise ValueError(f"eyes = {eyes!r}; allowed: 1 or 2")
        if not (math.isfinite(plane_distance_m) and plane_distance_m > 0):
            raise ValueError(f"plane_distance_m = {plane_distance_m!r} must be > 0 m")
        self.ctx = ctx
        self.eyes = eyes
        self.plane_distance_m = float(plane_distance_m)
        self._fb_height: int | None = None
        self._res: list[Any] = []
        try:
            self._build()
        except BaseException:
            self.release()
            raise

    # ---------------------------------------------------------------- set-up
    def _keep(self, obj: Any) -> Any:
        self._res.append(obj)
        return obj

    def _texture(self, arr: NDArray[np.uint8], *, mipmaps: bool, repeat_y: bool) -> Any:
        h, w, c = arr.shape
        tex = self._keep(self.ctx.texture((w, h), c, np.ascontiguousarray(arr).tobytes()))
        tex.repeat_x = True
        tex.repeat_y = repeat_y
        if mipmaps:
            tex.build_mipmaps()
            tex.filter = (self.ctx.LINEAR_MIPMAP_LINEAR, self.ctx.LINEAR)
        else:
            tex.filter = (self.ctx.LINEAR, self.ctx.LINEAR)
        return tex

    def _build(self) -> None:
        ctx = self.ctx
        self.programs = {name: self._keep(load_program(ctx, name)) for name in PROGRAMS}
        eye = meshes.eyeball_mesh()
        ev = np.asarray(eye.vertices, np.float32)
        ef = np.asarray(eye.faces, np.int32)
        self._eye_vbo = self._keep(ctx.buffer(ev.tobytes()))
        self._eye_ibo = self._keep(ctx.buffer(ef.tobytes()))
        self._eye_vao = self._keep(ctx.vertex_array(
            self.programs["eye"], [(self._eye_vbo, "3f", "in_pos")], self._eye_ibo, 4))
        sv, far, near = meshes.skin_arrays(self.eyes)
        self._skin_vbo = self._keep(ctx.buffer(sv.tobytes()))
        self._skin_vaos = []
        box, ring = meshes.split_fissure(sv, near, self.eyes)
        self._box_points_idx = np.unique(box)
        # lid coordinates of each lid-skin triangle: which ones a frame's lid
        # passes need (:meth:`_lid_draws`)
        ls, lphi, leye = meshes.lid_coordinates(sv[:, :3].astype(np.float64), self.eyes)
        self._box_tris = box
        self._tri_s = (ls[box].min(axis=1), ls[box].max(axis=1))
        self._tri_phi = (lphi[box].min(axis=1), lphi[box].max(axis=1))
        self._tri_eye = leye[box[:, 0]]
        self._skin_xyz = sv[:, :3].astype(np.float64)
        #: per viewport size: skin vertices in pixels, lid-triangle pixel bounds,
        #: the lid region (:meth:`_geometry`); the last GEOMETRY_SIZES sizes kept
        self._sized: dict[tuple[int, int], dict[str, Any]] = {}
        # far: static (cached per size); ring: near the eyes but out of the lids'
        # reach (cheap shader, drawn for its depth); plain: the lid skin without
        # lids (cached, and under the fissures); the lid shader draws the lid
        # skin's triangles that a frame needs through the dynamic buffers below
        prog = self.programs["skin_far"]
        for tris in (far, ring, box):
            ibo = self._keep(ctx.buffer(tris.tobytes()))
            self._skin_vaos.append(self._keep(ctx.vertex_array(
                prog, [(self._skin_vbo, "3f 3f", "in_pos", "in_colour")], ibo, 4)))
        # per frame, the lid-skin triangles each lid pass needs (:meth:`_lid_draws`)
        # (pass 0, pass 1, and plain skin drawn for its depth only)
        self._dyn = []
        for name in ("skin", "skin", "skin_far"):
            ibo = self._keep(ctx.buffer(reserve=max(box.nbytes, 12), dynamic=True))
            self._dyn.append((ibo, self._keep(ctx.vertex_array(
                self.programs[name], [(self._skin_vbo, "3f 3f", "in_pos", "in_colour")],
                ibo, 4))))
        quad = np.array([-1, -1, 1, -1, -1, 1, 1, 1], np.float32)
        self._dot_vbo = self._keep(ctx.buffer(quad.tobytes()))
        self._dot_vao = self._keep(ctx.vertex_array(
            self.programs["dot"], [(self._dot_vbo, "2f", "in_corner")]))
        self._copy_vao = self._keep(ctx.vertex_array(self.programs["copy"], []))
        self._tex_iris = self._texture(textures.iris_texture(), mipmaps=False, repeat_y=False)
        self._tex_sclera = self._texture(textures.sclera_texture(), mipmaps=False, repeat_y=False)
        self._centres_mm = rig.eye_centres_m(self.eyes) * 1000.0
        self._far: dict[tuple[int, int], dict[str, Any]] = {}   # static skin per size
        #: cache the static skin for off-screen targets (False: draw it every frame)
        self.cache_static = True
        #: draw only the lid-skin triangles near this frame's margins and the eyes only
        #: in the fissures' rectangles (False: every lid triangle in both lid passes,
        #: the eyes unscissored; the same image, slower: the reference for tests)
        self.lid_culling = True
        #: lid-skin triangles the last frame drew: pass 0, pass 1, depth only
        self.last_lid_triangles: tuple[int, int, int] = (0, 0, 0)
        #: ``glCopyImageSubData`` for this context (set by OffscreenRenderer, whose
        #: EGL context provides it), or None: then frames drawn with ``reuse``
        #: restore the static skin by copying whole framebuffers
        self.copy_image: Any = None
        #: ((target glo, viewport), dot rect) of the last frame drawn with reuse
        self._drawn: tuple[Any, Viewport | None] | None = None
        self.last_dirty: Viewport = (0, 0, 0, 0)
        common = {"u_cam": (0.0, 0.0, CAMERA_MM), "u_key_dir": _unit(KEY_DIR),
                  "u_fill_dir": _unit(FILL_DIR), "u_ids": 0,
                  "u_n_eyes": self.eyes,
                  "u_eye_centre": [tuple(map(float, c)) for c in
                                   (list(self._centres_mm) * 2)[:2]]}
        for prog in (self.programs["eye"], self.programs["skin"], self.programs["skin_far"]):
            self._set(prog, common)
        self._set(self.programs["eye"], {"u_iris": 0, "u_sclera": 1})

    @staticmethod
    def _set(prog: Any, values: dict[str, Any]) -> None:
        for name, value in values.items():
            if name not in prog:           # optimised away by the GLSL compiler
                continue
            u = prog[name]
            if isinstance(value, list):
                u.value = value
            else:
                u.value = value

    # ---------------------------------------------------------------- camera
    def _half_height_mm(self, w: int, h: int) -> float:
        """Half the height (mm) the camera shows at the face, for a w x h view."""
        fw, fh = FRAME_MM[self.eyes]
        return max(fh / 2.0, fw / 2.0 * max(h, 1) / max(w, 1))

    def _viewproj(self, w: int, h: int) -> NDArray[np.float32]:
        aspect = w / max(h, 1)
        half_h = self._half_height_mm(w, h)
        dist = CAMERA_MM - 12.0                      # to the front of the face
        fovy = 2.0 * math.atan(half_h / dist)
        proj = perspective(fovy, aspect, CAMERA_MM - 200.0, CAMERA_MM + 200.0)
        view = np.eye(4, dtype=np.float32)
        view[2, 3] = -CAMERA_MM
        return proj @ view

    # --------------------------------------------------------------- drawing
    def _viewport(self, target: Any, viewport: Viewport | None) -> Viewport:
        if viewport is None:
            w, h = target.size
            return (0, 0, int(w), int(h))
        return tuple(int(v) for v in viewport)  # type: ignore[return-value]

    def render(self, state: Any, target: Any, viewport: Viewport | None = None, *,
               show_look_point: bool = True, clear: bool = True, ids: bool = False,
               reuse: bool = False) -> None:
        """Draw ``state`` into framebuffer ``target``.

        Parameters
        ----------
        state : :class:`eyeviewer.sim.EyeState` (gaze and look point in deg,
            pupil in mm, lid openness 0-1, lid follow in deg).
        target : ``moderngl.Framebuffer`` (with a depth attachment).
        viewport : ``(x, y, w, h)`` in GL pixels (origin bottom-left); default
            the whole framebuffer.
        show_look_point : draw the look point as a small dot.
        clear : clear colour and depth inside the viewport first.
        ids : flat id colours instead of shading (tests): pupil blue, iris red,
            sclera green, skin black, background as cleared.
        reuse : the caller promises that nothing but this renderer has drawn
            into ``target`` since this renderer's last frame there (an
            off-screen target it owns).  Then, if that frame had the same
            viewport, only the region that a state can change is redrawn
            (:attr:`last_dirty`); the result is the same image.
        """
        ctx = self.ctx
        vp = self._viewport(target, viewport)
        self._fb_height = int(target.size[1])
        target.use()
        vpm = self._viewproj(vp[2], vp[3])
        mvp = tuple(float(x) for x in vpm.T.ravel())    # column-major for GL
        cache = None if ids else self._far_cache(target, vp, mvp)
        # (a cache exists only for off-screen targets: the window's has no attachments)
        whole = (cache is not None and not _multisampled(target)
                 and tuple(vp) == (0, 0, *(int(v) for v in target.size)))
        key = (target.glo, tuple(vp))
        dot = (self._dot(state, vp, self._fb_height) if show_look_point and not ids
               else None)
        dot_rect = dot[1] if dot is not None else None
        incremental = (reuse and whole and self._drawn is not None
                       and self._drawn[0] == key)
        if incremental:
            # outside the eyes' region the target still holds the static skin
            # (and maybe last frame's dot): restore and redraw only the union
            assert self._drawn is not None          # incremental implies it
            x, y, w, h = self._geometry(vp, mvp)["lid_box"]
            lids_rect = _clip_rect((vp[0] + x, vp[1] + y, vp[0] + x + w, vp[1] + y + h), vp)
            rect = _union(lids_rect, dot_rect, self._drawn[1])
        else:
            rect = vp
        self.last_dirty = rect
        self._drawn = (key, dot_rect) if (reuse and whole) else None
        ctx.viewport = vp
        ctx.scissor = rect
        if clear and not whole:
            target.clear(*CLEAR_RGB, 1.0, depth=1.0, viewport=vp)
        ctx.enable(ctx.DEPTH_TEST)
        ctx.disable(ctx.CULL_FACE)
        ctx.disable(ctx.BLEND)

        quats = rig.eye_quaternions(state.x_deg, state.y_deg, self.plane_distance_m, self.eyes)
        openness = float(np.clip(state.lid_openness, 0.0, 1.0))
        follow = float(state.lid_follow_deg)
        lids = []
        for i, c in enumerate(self._centres_mm):
            side = 1.0 if (self.eyes == 1 or c[0] >= 0) else -1.0
            lids.append((openness, follow, side, 0.0))
        lids = (lids * 2)[:2]
        pupil_r = float(np.clip(state.pupil_mm, 0.5, 9.0)) / 2.0

        self._tex_iris.use(0)
        self._tex_sclera.use(1)
        far_vao, ring_vao, plain_vao = self._skin_vaos
        skin = self.programs["skin"]
        # what the lids reach this frame: the lid shader runs on the triangles
        # near the margins only (elsewhere the lid skin is plain, as cached, or
        # the eye shows), the eyes in the fissures' rectangles
        openings, n_draw = self._lid_draws(vp, mvp, openness, follow,
                                           plain_cached=cache is not None)
        self.last_lid_triangles = (n_draw[0], n_draw[1], n_draw[2])
        self._set(self.programs["skin_far"], {"u_viewproj": mvp, "u_ids": int(ids)})
        if whole:
            assert cache is not None                # whole implies a cache
            # the skin that never changes (all but the lid band) was drawn once
            # per size; copied in whole (on llvmpipe a plain copy is a memcpy,
            # 3x cheaper than a scissored one), colour and depth
            ctx.scissor = None
            if incremental and self.copy_image is not None and rect[2] and rect[3]:
                # only the region redrawn now (outside it the target holds the
                # static skin already): a third of a 1280x720 frame, 2.3 MB, not 7.4
                for src, dst in ((cache["color"], target.color_attachments[0]),
                                 (cache["depth"], target.depth_attachment)):
                    self.copy_image(src.glo, _image_target(src), 0, rect[0], rect[1], 0,
                                    dst.glo, _image_target(dst), 0, rect[0], rect[1], 0,
                                    rect[2], rect[3], 1)
            else:
                ctx.copy_framebuffer(target, cache["fbo"])
            target.use()
            ctx.viewport = vp
        elif cache is not None:         # a sub-viewport: colour copied, depth drawn
            ctx.disable(ctx.DEPTH_TEST)
            cache["color"].use(2)
            self._set(self.programs["copy"], {"u_image": 2, "u_offset": (vp[0], vp[1])})
            self._copy_vao.render(vertices=3)
            ctx.enable(ctx.DEPTH_TEST)
            # the skin around the eyes first: its depth culls the hidden
            # parts of the eyeballs before they are shaded
            ring_vao.render()
        else:
            far_vao.render()
            ring_vao.render()
            # the plain lid skin under the fissures (colour only), as the cached
            # image has it: seen at the few pixels of a canthus beyond the globe
            target.depth_mask = False
            ctx.scissor = _intersect(_union(*openings), rect)
            plain_vao.render()
            target.depth_mask = True
        ctx.scissor = rect
        self._set(skin, {"u_viewproj": mvp, "u_lid": lids, "u_ids": int(ids), "u_pass": 0})
        if n_draw[0]:
            self._dyn[0][1].render(vertices=3 * n_draw[0])
        if n_draw[2]:
            self._dyn[2][1].render(vertices=3 * n_draw[2])

        eye_prog = self.programs["eye"]
        self._set(eye_prog, {"u_viewproj": mvp, "u_lid": lids, "u_ids": int(ids),
                             "u_pupil_r": pupil_r})
        # the globe is convex: its far side never shows (and is never shaded)
        ctx.enable(ctx.CULL_FACE)
        ctx.cull_face = "back"
        for i, (q, c) in enumerate(zip(quats, self._centres_mm)):
            rot = rig.quaternion_to_matrix(q)
            self._set(eye_prog, {"u_rot": tuple(float(x) for x in rot.T.ravel()),
                                 "u_centre": tuple(map(float, c)), "u_eye": i})
            ctx.scissor = _intersect(openings[i], rect)
            self._eye_vao.render()
        ctx.disable(ctx.CULL_FACE)

        # then the anti-aliased fissure edges and the lashes, blended over the eyes
        ctx.enable(ctx.BLEND)
        ctx.blend_func = ctx.SRC_ALPHA, ctx.ONE_MINUS_SRC_ALPHA
        ctx.depth_func = "<"
        self._set(skin, {"u_pass": 1})
        ctx.scissor = rect
        if n_draw[1]:
            self._dyn[1][1].render(vertices=3 * n_draw[1])

        if dot is not None:
            ctx.disable(ctx.DEPTH_TEST)
            (px, py, r_px), _ = dot
            gx = px - vp[0]
            gy = (self._fb_height - py) - vp[1]      # GL y inside the viewport
            self._set(self.programs["dot"], {
                "u_centre_ndc": (2.0 * gx / vp[2] - 1.0, 2.0 * gy / vp[3] - 1.0),
                "u_radius_ndc": (2.0 * r_px / vp[2], 2.0 * r_px / vp[3]),
                "u_radius_px": r_px})
            self._dot_vao.render(ctx.TRIANGLE_STRIP)
        ctx.disable(ctx.BLEND)
        ctx.depth_func = "<"
        ctx.disable(ctx.DEPTH_TEST)
        ctx.scissor = None

    def _dot(self, state: Any, vp: Viewport, fb_height: int
             ) -> tuple[tuple[float, float, float], Viewport]:
        """The look-point dot: ``((px, py, radius), rect)``: its centre in window
        pixels (y down), its radius, and the GL-pixel rectangle its quad covers
        (plus a pixel)."""
        px, py = self.look_point_to_pixel(state.target_x_deg, state.target_y_deg, vp,
                                          target_height=fb_height)
        r_px = max(4.0, 0.011 * vp[2]) + 1.5
        gy = fb_height - py
        r = r_px + 1.0
        return (px, py, r_px), _clip_rect((math.floor(px - r), math.floor(gy - r),
                                           math.ceil(px + r), math.ceil(gy + r)), vp)

    @staticmethod
    def _bbox(px: NDArray[np.float64], vp: Viewport) -> Viewport:
        """Viewport rectangle around pixel positions ``px`` plus two pixels of
        margin (rasterization rules, anti-aliased edges), clipped to ``vp``."""
        if len(px) == 0:
            return (vp[0], vp[1], 0, 0)
        lo, hi = px.min(axis=0), px.max(axis=0)
        return _clip_rect((vp[0] + math.floor(lo[0]) - 2, vp[1] + math.floor(lo[1]) - 2,
                           vp[0] + math.ceil(hi[0]) + 2, vp[1] + math.ceil(hi[1]) + 2), vp)

    def _geometry(self, vp: Viewport, mvp: tuple[float, ...]) -> dict[str, Any]:
        """Per viewport size (the view-projection depends on nothing else):
        ``px`` the skin vertices in viewport pixels ``(N, 2)`` (x right, y up),
        ``tri_lo``/``tri_hi`` each lid-skin triangle's pixel bounds, and
        ``lid_box`` ``(x, y, w, h)`` in viewport pixels, holding everything a state
        can change: the projection of the lid skin (the box around each fissure).
        Outside it a frame is the static skin alone: the lid shell encloses each
        eyeball in every rotation (:mod:`eyeviewer.render.meshes`), so an eye is
        seen only through a fissure.
        """
        size = (int(vp[2]), int(vp[3]))
        g = self._sized.pop(size, None)
        if g is None:
            while len(self._sized) >= GEOMETRY_SIZES:
                self._sized.pop(next(iter(self._sized)))
            m = np.asarray(mvp, np.float64).reshape(4, 4).T
            h = np.c_[self._skin_xyz, np.ones(len(self._skin_xyz))] @ m.T
            px = (h[:, :2] / h[:, 3:4] + 1.0) / 2.0 * np.array(size, np.float64)
            tp = px[self._box_tris]                       # (T, 3, 2)
            g = {"px": px, "tri_lo": tp.min(axis=1), "tri_hi": tp.max(axis=1),
                 "lid_box": self._bbox(px[self._box_points_idx], (0, 0, *size))}
        self._sized[size] = g                             # (most recent last)
        return g

    def _lid_draws(self, vp: Viewport, mvp: tuple[float, ...], openness: float,
                   follow_deg: float, plain_cached: bool) -> tuple[list[Viewport], list[int]]:
        """Choose this frame's lid-skin triangles for the lid passes, write them to
        the dynamic index buffers and return ``(openings, counts)``: each eye's
        fissure rectangle (GL pixels: where an eye can show) and the triangle
        counts for pass 0, pass 1 and the plain skin drawn for depth only.

        Margins from :func:`eyeviewer.render.meshes.lid_margins_deg` at the ends
        of each triangle's lateral range (and the canthus, if inside it), with
        slack.  Pass 0 (opaque skin) skips triangles deep inside the opening
        (the eye shows there) and, when the plain lid skin is already in the
        target (``plain_cached``), those beyond the lashes and rims; pass 1
        (blended edge and lashes) takes the triangles that reach the opening
        but not its middle.
        """
        if not self.lid_culling:
            every = np.ascontiguousarray(self._box_tris, np.int32)
            for ibo, _ in self._dyn[:2]:
                ibo.write(every.tobytes())
            x, y, w, h = vp
            return [(x, y, w, h)] * self.eyes, [len(every)] * 2 + [0]
        s0, s1 = self._tri_s
        p0, p1 = self._tri_phi
        pts = [s0, s1]
        for edge in (-meshes.LID_W_MED * (1 - 1e-9), meshes.LID_W_LAT * (1 - 1e-9)):
            pts.append(np.where((s0 < edge) & (edge < s1), edge, s0))
        up, lo = meshes.lid_margins_deg(np.stack(pts), openness, follow_deg)
        u0, u1, l0, l1 = up.min(0), up.max(0), lo.min(0), lo.max(0)
        mm_px = 2.0 * self._half_height_mm(vp[2], vp[3]) / max(vp[3], 1)
        aa = 4.0 * math.degrees(mm_px / meshes.R_LID)   # the fissure edge's AA width, and more
        slack = 0.5
        reach = (p1 > l0 - slack) & (p0 < u1 + slack) & (u1 > l0)      # can show the eye
        deep = (p0 > l1 + slack) & (p1 < u0 - slack)                    # all of it does
        geo = self._geometry(vp, mvp)
        px = geo["px"]
        openings = [self._bbox(px[self._box_tris[reach & (self._tri_eye == i)].ravel()], vp)
                    for i in range(self.eyes)]
        draw0 = ~deep
        depth_only = np.zeros_like(deep)
        if plain_cached:
            # the rims and lash lines reach 1.6 deg below the lower margin, the
            # lashes 9 above the upper one; beyond, the lid skin is plain, but in
            # the fissures' rectangles its depth must still hide the eye (the
            # far-skin shader gives the same colour, cheaply)
            lo_px, hi_px = geo["tri_lo"] + vp[:2], geo["tri_hi"] + vp[:2]
            hides = np.zeros(len(lo_px), bool)
            for x, y, w, h in openings:
                hides |= ((hi_px[:, 0] >= x) & (lo_px[:, 0] <= x + w)
                          & (hi_px[:, 1] >= y) & (lo_px[:, 1] <= y + h))
            lids = ((p1 > np.minimum(l0 - 1.6, u0 - 5.5) - slack - aa)
                    & (p0 < u1 + 9.0 + slack + aa))
            depth_only = draw0 & hides & ~lids
            draw0 &= lids
        mid = (p0 > l1 + aa + slack) & (p1 < u0 - 5.5 - aa - slack)      # no edge, no lash
        draw1 = reach & ~mid
        counts = []
        for (ibo, _), sel in zip(self._dyn, (draw0, draw1, depth_only)):
            tris = np.ascontiguousarray(self._box_tris[sel], np.int32)
            if len(tris):
                ibo.write(tris.tobytes())
            counts.append(len(tris))
        return openings, counts

    def _far_cache(self, target: Any, vp: Viewport, mvp: tuple[float, ...]
                   ) -> dict[str, Any] | None:
        """A framebuffer (``fbo``, ``color``, ``depth``) holding the static skin for a
        viewport's size (the last :data:`FAR_CACHE_SIZES` sizes kept), or None:
        colour of all the skin (the lid skin plain, as outside the lid band),
        depth of all but the lid skin (the eyes must show through the fissures).

        The view-projection depends only on the viewport's size, so the image is
        made once per size (released with the renderer) and copied in: with a
        framebuffer copy when the viewport covers a plain target whole, else with
        a texel-for-texel copy pass (any offset, any target; colour only).
        """
        if not self.cache_static or not target.glo:
            # a window's own framebuffer gets no cache (nothing may be assumed
            # about its contents): measured under Xvfb, a copy pass into it was no
            # faster than drawing the far skin (12.4 vs 12.0 ms a frame).  The
            # viewer draws each pair into an off-screen buffer of its own instead.
            return None
        size = (int(vp[2]), int(vp[3]))
        if size not in self._far:
            while len(self._far) >= FAR_CACHE_SIZES:      # the oldest size goes
                old = self._far.pop(next(iter(self._far)))
                for key in ("fbo", "color", "depth"):
                    self._res.remove(old[key])
                    release_framebuffer(old[key]) if key == "fbo" else old[key].release()
            self._drawn = None
            ctx = self.ctx
            color = self._keep(ctx.texture(size, 4))
            color.filter = (ctx.NEAREST, ctx.NEAREST)
            depth = self._keep(ctx.depth_renderbuffer(size))
            fbo = self._keep(ctx.framebuffer([color], depth))
            fbo.use()
            ctx.viewport = (0, 0, *size)
            ctx.scissor = None
            fbo.clear(*CLEAR_RGB, 1.0, depth=1.0)
            ctx.enable(ctx.DEPTH_TEST)
            self._set(self.programs["skin_far"], {"u_viewproj": mvp, "u_ids": 0})
            far_vao, ring_vao, plain_vao = self._skin_vaos
            for vao in (far_vao, ring_vao, plain_vao):   # colour: all, the lid skin plain
                vao.render()
            fbo.color_mask = (False, False, False, False)     # (clear masks it too)
            fbo.clear(depth=1.0)
            for vao in (far_vao, ring_vao):   # depth: not the lid skin (eyes show there)
                vao.render()
            fbo.color_mask = (True, True, True, True)
            self._far[size] = {"fbo": fbo, "color": color, "depth": depth}
            target.use()
            ctx.viewport = vp
        return self._far[size]

    # ------------------------------------------------------- look point <-> px
    def _scale(self, viewport: Viewport) -> float:
        """Pixels per unit of ``tan(gaze)`` on the look plane."""
        return viewport[2] / 2.0 / math.tan(math.radians(LOOK_HALF_WIDTH_DEG))

    def _top(self, viewport: Viewport, target_height: int | None) -> float:
        h = target_height if target_height is not None else self._fb_height
        if h is None:
            h = viewport[1] + viewport[3]
        return float(h - (viewport[1] + viewport[3]))     # viewport top, in window px

    def look_point_to_pixel(self, x_deg: float, y_deg: float, viewport: Viewport, *,
                            target_height: int | None = None) -> tuple[float, float]:
        """Window pixel (origin top-left, y down) of a look point in degrees.

        ``viewport`` is ``(x, y, w, h)`` in GL pixels.  The window height is
        ``target_height`` if given, else the height of the framebuffer last
        rendered into, else ``y + h``.  The viewport centre is gaze (0, 0);
        its half-width spans :data:`LOOK_HALF_WIDTH_DEG` on the look plane
        (square pixels, tangent-plane mapping as in :mod:`eyeviewer.sim.geometry`).
        """
        k = self._scale(viewport)
        cx = viewport[0] + viewport[2] / 2.0
        cy = self._top(viewport, target_height) + viewport[3] / 2.0
        return (cx + k * math.tan(math.radians(x_deg)), cy - k * math.tan(math.radians(y_deg)))

    def pixel_to_look_point(self, px: float, py: float, viewport: Viewport, *,
                            target_height: int | None = None) -> tuple[float, float]:
        """Inverse of :meth:`look_point_to_pixel`: window pixel -> gaze (deg)."""
        k = self._scale(viewport)
        cx = viewport[0] + viewport[2] / 2.0
        cy = self._top(viewport, target_height) + viewport[3] / 2.0
        return (math.degrees(math.atan((px - cx) / k)), math.degrees(math.atan((cy - py) / k)))

    # --------------------------------------------------------------- release
    def release(self) -> None:
        """Release every GL object this renderer created (idempotent)."""
        while self._res:
            obj = self._res.pop()
            try:
                if type(obj).__name__ == "Framebuffer":
                    release_framebuffer(obj)
                else:
                    obj.release()
            except Exception:  # pragma: no cover - context already gone
                pass
