#version 330
// Skin away from the eyes: baked lighting times pore detail (cheap: most pixels).
#include "common.glsl"
uniform sampler2D u_skin;     // R pores, G blotches (tileable)
in vec3 v_world;
in vec3 v_colour;
out vec4 f_color;
void main() {
    if (u_ids == 1) { f_color = vec4(0.0, 0.0, 0.0, 1.0); return; }
    vec2 t = texture(u_skin, v_world.xy / 6.0).rg - 0.5;
    f_color = vec4(to_srgb(v_colour * (1.0 + 0.14 * t.r + 0.10 * t.g)), 1.0);
}
