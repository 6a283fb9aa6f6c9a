// Point rasteriser, pass 2 of 2 (paper §4.3 playback; Schuetz et al. 2021):
// every point within DEPTH_TOL (relative) of its pixel's nearest depth adds
// its colour to the pixel, weighted by how near the pixel's centre it falls
// (1 + 15 (1 - r^2), r the distance over half the splat side: a tent that
// keeps edges where a point-sampled render has them); the resolve divides by
// the summed weight. Averaging the front surface's points anti-aliases it
// without 64-bit atomics.
// Values are display-linear (x exposure), clamped to ACCUM_MAX and stored in
// 32-bit fixed point with ACCUM_SCALE steps per unit: 64 points of the
// largest value and weight fit in 2^32.
#if defined COMPUTE_SHADER
#include "points_raster.glsl"
uniform float exposure;    // 1 / (cd/m^2): display = exposure * luminance

void splat(uint i) {
    ivec2 p0; int s; float d; vec2 px;
    if (!project(i, p0, s, d, px)) return;
    uvec2 c = colour[i];
    vec2 rg = unpackHalf2x16(c.x), bl = unpackHalf2x16(c.y);
    vec4 v = min(vec4(rg, bl) * exposure, vec4(ACCUM_MAX)) * ACCUM_SCALE;
    float inv_r2 = 4.0 / float(s * s);
    ivec2 lo = max(p0, ivec2(0)), hi = min(p0 + s, size);
    for (int y = lo.y; y < hi.y; ++y)
        for (int x = lo.x; x < hi.x; ++x) {
            int p = y * size.x + x;
            if (d > uintBitsToFloat(depth[p]) * (1.0 + DEPTH_TOL)) continue;
            vec2 off = vec2(x, y) + 0.5 - px;
            float w = floor(1.5 + 15.0 * max(0.0, 1.0 - dot(off, off) * inv_r2));  // whole 1..16
            uvec4 wv = uvec4(v * w + 0.5);
            atomicAdd(accum[5 * p + 0], wv.x);
            atomicAdd(accum[5 * p + 1], wv.y);
            atomicAdd(accum[5 * p + 2], wv.z);
            atomicAdd(accum[5 * p + 3], wv.w);
            atomicAdd(accum[5 * p + 4], uint(w));
        }
}
#endif
