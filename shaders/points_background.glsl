// Sky background of the GL_POINTS fallback (paper §4.3 playback): a
// fullscreen triangle showing the sky, drawn before the points.
#include "common.glsl"
#if defined VERTEX_SHADER
void main() {
    vec2 p = vec2(float((gl_VertexID << 1) & 2), float(gl_VertexID & 2));
    gl_Position = vec4(p * 2.0 - 1.0, 1.0, 1.0);
}
#endif
#if defined FRAGMENT_SHADER
#include "points_sky.glsl"
uniform ivec2 size;
uniform float exposure;
void main() {
    ivec2 pix = ivec2(int(gl_FragCoord.x), size.y - 1 - int(gl_FragCoord.y));
    emit(vec4(sky_at(pix, size, exposure), 0.0), 0.0, 0.0, exposure);
}
#endif
