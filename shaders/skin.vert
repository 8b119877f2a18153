#version 330
#include "common.glsl"
#include "lids.glsl"
uniform mat4 u_viewproj;
in vec3 in_pos;            // head frame (mm)
in vec3 in_colour;         // lit linear RGB (baked: the skin and its lights never move)
out vec3 v_world;
out vec3 v_colour;
out float v_phi;           // lid angle (deg) about the socket's eye: per vertex, as the
                           // skin is static and finely meshed (error < 0.05 deg)
void main() {
    v_world = in_pos;
    v_colour = in_colour;
    v_phi = lid_phi(in_pos - u_eye_centre[lid_eye(in_pos)]);
    gl_Position = u_viewproj * vec4(in_pos, 1.0);
}
