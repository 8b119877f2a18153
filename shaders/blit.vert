#version 330
in vec2 in_corner;           // (-1,-1) .. (1,1): the whole viewport
void main() { gl_Position = vec4(in_corner, 0.0, 1.0); }
