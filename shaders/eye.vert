#version 330
// The eyeball's proxy: a coarse mesh that encloses the globe (meshes.eyeball_mesh).
// The fragment shader finds the exact surface along each pixel's view ray, so
// the proxy only has to cover the globe on screen.  Its depth is put just in
// front of the far plane: the skin is a single surface in front of the globe
// everywhere (the lid shell encloses the eye), so an eye pixel shows exactly
// where no skin was drawn, and early depth tests cull the rest before shading.
uniform mat4 u_viewproj;
uniform mat3 u_rot;        // eye-local -> head frame
uniform vec3 u_centre;     // eye centre, head frame (mm)
in vec3 in_pos;            // eye-local (mm)
out vec3 v_local;
out vec3 v_world;
void main() {
    v_local = in_pos;
    v_world = u_centre + u_rot * in_pos;
    vec4 p = u_viewproj * vec4(v_world, 1.0);
    p.z = p.w * 0.9999;
    gl_Position = p;
}
