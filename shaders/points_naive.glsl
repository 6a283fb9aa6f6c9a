// Plain GL_POINTS drawing of the stored points (paper §4.3 playback as the
// paper did it): the fallback where compute shaders are missing, and the
// playback benchmarks' baseline. Same splat size rule as the compute
// rasteriser's squares (points_raster.glsl), for surfels the square around
// the surfel's projected ellipse; hardware depth test, no averaging.
#include "common.glsl"
#if defined VERTEX_SHADER
#include "points_surfel.glsl"
#include "points_rgb9e5.glsl"
in vec3 in_pos;        // m
in uint in_rgb;        // RGB9E5 cd/m^2
in uvec4 in_surfel;    // the surfel's semi-axis vectors (points_surfel.glsl)
in float in_lux;       // lux
uniform mat4 view_proj;
uniform ivec2 size;
uniform float splat_k;
uniform int max_half;
uniform float exposure;
uniform vec3 eye;
uniform int has_normal;
uniform float min_facing;
out vec4 v_value;      // display-linear rgb, lux/pi x exposure
out float v_depth;     // view depth (m)
void main() {
    gl_Position = view_proj * vec4(in_pos, 1.0);
    float w = max(gl_Position.w, 1e-6);
    // a square as wide as the surfel's larger axis would be seen face-on
    float side = splat_k * unpackHalf2x16(in_surfel.x).x / w;
    if (has_normal != 0) {
        vec3 su, sv;
        surfel_axes(in_surfel, 1.0, su, sv);
        vec3 n = normalize(cross(su, sv));
        vec3 to_eye = eye - in_pos;
        if (dot(n, to_eye) < min_facing * length(to_eye)) gl_Position = vec4(0.0, 0.0, 2.0, 1.0);  // facing away: clipped
        // the square around the surfel's projected ellipse (as the compute
        // rasteriser's box, points_raster.glsl)
        vec2 to_px = 0.5 * vec2(size);
        vec4 cu = view_proj * vec4(su, 0.0), cv = view_proj * vec4(sv, 0.0);
        vec2 du = (cu.xy - gl_Position.xy * cu.w / w) / w * to_px;
        vec2 dv = (cv.xy - gl_Position.xy * cv.w / w) / w * to_px;
        vec2 ext = sqrt(du * du + dv * dv);
        side = 2.0 * max(ext.x, ext.y);
    }
    gl_PointSize = clamp(floor(side + 0.5), 1.0, 2.0 * float(max_half));
    v_depth = gl_Position.w;
    v_value = vec4(decode_rgb9e5(in_rgb), in_lux / 3.14159265358979) * exposure;
}
#endif
#if defined FRAGMENT_SHADER
in vec4 v_value;
in float v_depth;
#if defined DISPLAY
layout(location = 0) out vec4 frag;
void main() { frag = vec4(linear_to_srgb(v_value.rgb), 1.0); }
#else
uniform float exposure;
layout(location = 0) out vec4 frag;
layout(location = 1) out vec2 coverage;
void main() { frag = vec4(v_value.rgb / exposure, v_value.a * 3.14159265358979 / exposure); coverage = vec2(1.0, v_depth); }
#endif
#endif
