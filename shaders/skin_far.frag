#version 330
// Skin away from the eyes: baked lighting (cheap: most of the pixels).
#include "common.glsl"
in vec3 v_world;
in vec3 v_colour;
out vec4 f_color;
void main() {
    if (u_ids == 1) { f_color = vec4(0.0, 0.0, 0.0, 1.0); return; }
    f_color = vec4(to_srgb(v_colour), 1.0);
}
