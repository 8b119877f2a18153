#version 330
uniform mat4 u_viewproj;
uniform mat3 u_rot;        // eye-local -> head frame
uniform vec3 u_centre;     // eye centre, head frame (mm)
in vec3 in_pos;            // eye-local (mm)
out vec3 v_local;
out vec3 v_world;
void main() {
    v_local = in_pos;
    v_world = u_centre + u_rot * in_pos;
    gl_Position = u_viewproj * vec4(v_world, 1.0);
}
