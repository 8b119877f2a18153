#version 330
// The look point: an orange dot with a dark rim, analytic anti-aliasing.
uniform float u_radius_px;   // radius of the quad in pixels
in vec2 v_q;
out vec4 f_color;
void main() {
    float r = length(v_q) * u_radius_px;          // pixels from the centre
    float R = u_radius_px - 1.5;
    float a = clamp(R - r + 0.5, 0.0, 1.0);
    vec3 c = mix(vec3(1.0, 0.55, 0.1), vec3(0.12, 0.05, 0.0), smoothstep(R - 2.5, R - 1.0, r));
    if (a <= 0.0) discard;
    f_color = vec4(c, 0.9 * a);
}
