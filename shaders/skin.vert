#version 330
uniform mat4 u_viewproj;
in vec3 in_pos;            // head frame (mm)
in vec3 in_colour;         // lit linear RGB (baked: the skin and its lights never move)
out vec3 v_world;
out vec3 v_colour;
void main() {
    v_world = in_pos;
    v_colour = in_colour;
    gl_Position = u_viewproj * vec4(in_pos, 1.0);
}
