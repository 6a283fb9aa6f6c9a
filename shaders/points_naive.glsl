// Plain GL_POINTS drawing of the stored points (paper §4.3 playback as the
// paper did it): the fallback where compute shaders are missing, and the
// baseline of bench/playback.py. Same splat size rule as the compute
// rasteriser (points_raster.glsl), hardware depth test, no averaging.
#include "common.glsl"
#if defined VERTEX_SHADER
in vec4 in_pos_size;   // xyz m, w = sqrt(footprint) m
in uvec2 in_colour;    // half (r, g), half (b, lux/pi)
uniform mat4 view_proj;
uniform float splat_k;
uniform int max_splat;
uniform float exposure;
out vec4 v_value;      // display-linear rgb, lux/pi x exposure
void main() {
    gl_Position = view_proj * vec4(in_pos_size.xyz, 1.0);
    gl_PointSize = float(clamp(int(splat_k * in_pos_size.w / max(gl_Position.w, 1e-6) + 0.5), 1, max_splat));
    v_value = min(vec4(unpackHalf2x16(in_colour.x), unpackHalf2x16(in_colour.y)) * exposure, vec4(ACCUM_MAX));
}
#endif
#if defined FRAGMENT_SHADER
in vec4 v_value;
#if defined DISPLAY
layout(location = 0) out vec4 frag;
void main() { frag = vec4(linear_to_srgb(v_value.rgb), 1.0); }
#else
uniform float exposure;
layout(location = 0) out vec4 frag;
layout(location = 1) out float coverage;
void main() { frag = vec4(v_value.rgb / exposure, v_value.a * 3.14159265358979 / exposure); coverage = 1.0; }
#endif
#endif
