#version 330
// Copies a cached image texel for texel into a viewport at any offset.
uniform sampler2D u_image;
uniform ivec2 u_offset;    // viewport origin in window pixels
in vec2 v_dummy;
out vec4 f_color;
void main() {
    f_color = texelFetch(u_image, ivec2(gl_FragCoord.xy) - u_offset, 0);
}
