"""A small moderngl renderer for Dear ImGui draw data (imgui-bundle >= 1.92).

It honours ``ImGuiBackendFlags_RendererHasTextures`` (the imgui 1.92 texture
API): each frame, the textures in ``platform_io.textures`` that ask for it are
created, updated (sub-rectangles) or destroyed as moderngl textures, and their
``glo`` is handed back to imgui as the texture id.  moderngl-window's imgui
integration predates that API, which is why this module exists.

GL resources: one program, one vertex and one index buffer (grown when needed),
one vertex array, the textures imgui asks for; all released by :meth:`release`.
"""

from __future__ import annotations

import ctypes

import moderngl
import numpy as np
from imgui_bundle import imgui

_VERTEX = """
#version 330
uniform mat4 ProjMtx;
in vec2 Position;
in vec2 UV;
in vec4 Color;
out vec2 Frag_UV;
out vec4 Frag_Color;
void main() {
    Frag_UV = UV;
    Frag_Color = Color;
    gl_Position = ProjMtx * vec4(Position.xy, 0.0, 1.0);
}
"""

_FRAGMENT = """
#version 330
uniform sampler2D Texture;
in vec2 Frag_UV;
in vec4 Frag_Color;
out vec4 Out_Color;
void main() {
    Out_Color = Frag_Color * texture(Texture, Frag_UV.st);
}
"""


def uniform(prog: moderngl.Program, name: str) -> moderngl.Uniform:
    """The uniform ``name`` of ``prog`` (``prog[name]`` may also be a block or an attribute)."""
    member = prog[name]
    if not isinstance(member, moderngl.Uniform):
        raise TypeError(f"{name!r} is not a uniform of the program")
    return member


def _view(address: int, nbytes: int) -> memoryview:
    """A zero-copy view of ``nbytes`` bytes of C memory at ``address``."""
    return memoryview((ctypes.c_char * nbytes).from_address(address)).cast("B")


class ImguiRenderer:
    """Draws ``imgui.get_draw_data()`` into the current moderngl framebuffer.

    Parameters
    ----------
    ctx : the moderngl context of the window (imgui's context must exist).
    """

    def __init__(self, ctx: moderngl.Context) -> None:
        if not imgui.get_current_context():
            raise RuntimeError("create the imgui context before the renderer")
        self.ctx = ctx
        self.prog = ctx.program(vertex_shader=_VERTEX, fragment_shader=_FRAGMENT)
        uniform(self.prog, "Texture").value = 0
        self._vbo = ctx.buffer(reserve=1 << 18, dynamic=True)
        self._ibo = ctx.buffer(reserve=1 << 17, dynamic=True)
        self._vao = self._make_vao()
        self._textures: dict[int, moderngl.Texture] = {}
        io = imgui.get_io()
        io.backend_flags |= imgui.BackendFlags_.renderer_has_textures
        max_size = int(ctx.info["GL_MAX_TEXTURE_SIZE"])
        pio = imgui.get_platform_io()
        pio.renderer_texture_max_width = max_size
        pio.renderer_texture_max_height = max_size

    def _make_vao(self) -> moderngl.VertexArray:
        # ImDrawVert: pos (2 f4), uv (2 f4), col (4 u1 normalised) = 20 bytes
        return self.ctx.vertex_array(
            self.prog, [(self._vbo, "2f 2f 4f1", "Position", "UV", "Color")],
            index_buffer=self._ibo, index_element_size=imgui.INDEX_SIZE)

    # ------------------------------------------------------------- textures
    @property
    def texture_ids(self) -> frozenset[int]:
        """The GL names of the textures this renderer holds for imgui."""
        return frozenset(self._textures)

    def update_textures(self) -> None:
        """Create, update or destroy the textures imgui asks for (1.92 API)."""
        for tex in imgui.get_platform_io().textures:
            if tex.status != imgui.ImTextureStatus.ok:
                self._update_texture(tex)

    def _update_texture(self, tex: "imgui.ImTextureData") -> None:
        st = tex.status
        if st == imgui.ImTextureStatus.want_create:
            if tex.format != imgui.ImTextureFormat.rgba32:
                raise RuntimeError("imgui asked for a non-RGBA32 texture")
            pixels = np.ascontiguousarray(tex.get_pixels_array())
            t = self.ctx.texture((tex.width, tex.height), 4, pixels.tobytes())
            t.filter = (moderngl.LINEAR, moderngl.LINEAR)
            t.repeat_x = t.repeat_y = False
            self._textures[t.glo] = t
            tex.set_tex_id(t.glo)
            tex.status = imgui.ImTextureStatus.ok
        elif st == imgui.ImTextureStatus.want_updates:
            t = self._textures[int(tex.tex_id)]
            full = tex.get_pixels_array().reshape(tex.height, tex.width, tex.bytes_per_pixel)
            for r in tex.updates:
                block = np.ascontiguousarray(full[r.y:r.y + r.h, r.x:r.x + r.w])
                t.write(block.tobytes(), viewport=(r.x, r.y, r.w, r.h))
            tex.status = imgui.ImTextureStatus.ok
        elif st == imgui.ImTextureStatus.want_destroy:
            gone = self._textures.pop(int(tex.tex_id), None)
            if gone is not None:
                gone.release()
            tex.set_tex_id(0)
            tex.status = imgui.ImTextureStatus.destroyed

    # ---------------------------------------------------------------- draw
    def render(self, draw_data: "imgui.ImDrawData") -> None:
        """Draw one frame of imgui draw data into the bound framebuffer."""
        self.update_textures()
        io = imgui.get_io()
        dw, dh = io.display_size.x, io.display_size.y
        sx, sy = io.display_framebuffer_scale.x, io.display_framebuffer_scale.y
        fb_w, fb_h = int(dw * sx), int(dh * sy)
        if fb_w <= 0 or fb_h <= 0 or not draw_data.cmd_lists:
            return
        ctx = self.ctx
        ox, oy = draw_data.display_pos.x, draw_data.display_pos.y
        left, right, top, bottom = ox, ox + dw, oy, oy + dh
        uniform(self.prog, "ProjMtx").write(np.array([
            2.0 / (right - left), 0, 0, 0,
            0, 2.0 / (top - bottom), 0, 0,
            0, 0, -1, 0,
            (right + left) / (left - right), (top + bottom) / (bottom - top), 0, 1],
            dtype="f4").tobytes())
        ctx.viewport = (0, 0, fb_w, fb_h)
        ctx.disable(moderngl.DEPTH_TEST | moderngl.CULL_FACE)
        ctx.enable(moderngl.BLEND)
        # moderngl's stubs allow only pairs; an int and a 4-tuple (separate alpha) are documented
        ctx.blend_equation = moderngl.FUNC_ADD  # type: ignore[assignment]
        ctx.blend_func = (moderngl.SRC_ALPHA,  # type: ignore[assignment]
                          moderngl.ONE_MINUS_SRC_ALPHA, moderngl.ONE, moderngl.ONE_MINUS_SRC_ALPHA)
        vsize, isize = imgui.VERTEX_SIZE, imgui.INDEX_SIZE
        try:
            for cl in draw_data.cmd_lists:
                nv, ni = cl.vtx_buffer.size() * vsize, cl.idx_buffer.size() * isize
                if nv > self._vbo.size or ni > self._ibo.size:
                    self._grow(nv, ni)
                self._vbo.orphan(self._vbo.size)
                self._ibo.orphan(self._ibo.size)
                self._vbo.write(_view(cl.vtx_buffer.data_address(), nv))
                self._ibo.write(_view(cl.idx_buffer.data_address(), ni))
                for cmd in cl.cmd_buffer:
                    x0 = (cmd.clip_rect.x - ox) * sx
                    y0 = (cmd.clip_rect.y - oy) * sy
                    x1 = (cmd.clip_rect.z - ox) * sx
                    y1 = (cmd.clip_rect.w - oy) * sy
                    if x1 <= x0 or y1 <= y0:
                        continue
                    tex = self._textures.get(int(cmd.get_tex_id()))
                    if tex is not None:
                        tex.use(0)
                    ctx.scissor = (int(x0), int(fb_h - y1), int(x1 - x0), int(y1 - y0))
                    # RendererHasVtxOffset is not set, so vtx_offset is always 0
                    self._vao.render(moderngl.TRIANGLES, vertices=cmd.elem_count,
                                     first=cmd.idx_offset)
        finally:
            ctx.scissor = None
            ctx.disable(moderngl.BLEND)

    def _grow(self, nv: int, ni: int) -> None:
        self._vao.release()
        if nv > self._vbo.size:
            size = max(nv, 2 * self._vbo.size)
            self._vbo.release()
            self._vbo = self.ctx.buffer(reserve=size, dynamic=True)
        if ni > self._ibo.size:
            size = max(ni, 2 * self._ibo.size)
            self._ibo.release()
            self._ibo = self.ctx.buffer(reserve=size, dynamic=True)
        self._vao = self._make_vao()

    def release(self) -> None:
        """Release every GL object this renderer made (textures included)."""
        for tex in imgui.get_platform_io().textures:
            if int(tex.tex_id) in self._textures:
                tex.set_tex_id(0)
                tex.status = imgui.ImTextureStatus.destroyed
        for t in self._textures.values():
            t.release()
        self._textures.clear()
        for obj in (self._vao, self._vbo, self._ibo, self.prog):
            obj.release()
        io = imgui.get_io()
        io.backend_flags &= ~imgui.BackendFlags_.renderer_has_textures
