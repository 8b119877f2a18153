#version 330
// Copies the cached static background (the skin away from the eyes) into the viewport.
uniform sampler2D u_image;
uniform ivec2 u_origin;      // viewport origin in window pixels
out vec4 f_color;
void main() { f_color = texelFetch(u_image, ivec2(gl_FragCoord.xy) - u_origin, 0); }
