#version 330
uniform vec2 u_centre_ndc;
uniform vec2 u_radius_ndc;   // dot radius + AA margin in NDC, per axis
in vec2 in_corner;           // (-1,-1) .. (1,1)
out vec2 v_q;
void main() {
    v_q = in_corner;
    gl_Position = vec4(u_centre_ndc + in_corner * u_radius_ndc, 0.0, 1.0);
}
