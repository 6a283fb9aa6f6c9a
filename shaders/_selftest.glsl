// Smallest program of the package: the installed-wheel test compiles it to
// prove shader files are shipped as package data and #include works.
#include "common.glsl"
#if defined VERTEX_SHADER
in vec2 in_pos;
void main() { gl_Position = vec4(in_pos, 0.0, 1.0); }
#endif
#if defined FRAGMENT_SHADER
out vec4 frag;
void main() { frag = vec4(linear_to_srgb(vec3(0.5)), 1.0); }
#endif
