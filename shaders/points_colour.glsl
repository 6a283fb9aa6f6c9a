// Point rasteriser, pass 2 of 2 (paper §4.3 playback; Schuetz et al. 2021):
// every point within DEPTH_TOL (relative) of its pixel's nearest depth adds
// its colour to the pixel, weighted by how near the pixel's centre it falls
// (1 + 15 (1 - r^2), r the elliptic radius of the hit: a tent that keeps
// edges where a point-sampled render has them); the resolve divides by the
// summed weight. Averaging the front surface's points anti-aliases it
// without 64-bit atomics.
// Values are display-linear (x exposure), clamped to ACCUM_MAX and stored in
// 32-bit fixed point with ACCUM_SCALE steps per unit: 64 points of the
// largest value and weight fit in 2^32.
#if defined COMPUTE_SHADER
#include "points_raster.glsl"
uniform float exposure;    // 1 / (cd/m^2): display = exposure * luminance

void splat(uint i) {
    Splat sp;
    if (!project(i, sp)) return;
    uvec2 c = colour[i];
    vec4 v = min(vec4(unpackHalf2x16(c.x), unpackHalf2x16(c.y)) * exposure, vec4(ACCUM_MAX)) * ACCUM_SCALE;
    for (int y = sp.lo.y; y < sp.hi.y; ++y)
        for (int x = sp.lo.x; x < sp.hi.x; ++x) {
            float d, r2;
            if (!covers(sp, ivec2(x, y), d, r2)) continue;
            int p = y * size.x + x;
            if (d > uintBitsToFloat(depth[p]) * (1.0 + DEPTH_TOL)) continue;
            float w = floor(1.5 + 15.0 * max(0.0, 1.0 - r2) * sp.inv_area);  // whole 1..16
            uvec4 wv = uvec4(v * w + 0.5);
            atomicAdd(accum[5 * p + 0], wv.x);
            atomicAdd(accum[5 * p + 1], wv.y);
            atomicAdd(accum[5 * p + 2], wv.z);
            atomicAdd(accum[5 * p + 3], wv.w);
            atomicAdd(accum[5 * p + 4], uint(w));
        }
}
#endif
