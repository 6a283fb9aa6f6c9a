// Point rasteriser, pass 2 of 2 (paper §4.3 playback; Schuetz et al. 2021):
// every point within DEPTH_TOL (relative) of its pixel's nearest depth adds
// its colour to the pixel; the resolve pass divides by the count. Averaging
// the front surface's points anti-aliases it without 64-bit atomics.
// Values are display-linear (x exposure), clamped to ACCUM_MAX and stored in
// 32-bit fixed point with ACCUM_SCALE steps per unit.
#if defined COMPUTE_SHADER
#include "points_raster.glsl"
uniform float exposure;    // 1 / (cd/m^2): display = exposure * luminance

void splat(uint i) {
    ivec2 p0; int s; float d;
    if (!project(i, p0, s, d)) return;
    uvec2 c = colour[i];
    vec2 rg = unpackHalf2x16(c.x), bl = unpackHalf2x16(c.y);
    uvec4 v = uvec4(min(vec4(rg, bl) * exposure, vec4(ACCUM_MAX)) * ACCUM_SCALE + 0.5);
    ivec2 lo = max(p0, ivec2(0)), hi = min(p0 + s, size);
    for (int y = lo.y; y < hi.y; ++y)
        for (int x = lo.x; x < hi.x; ++x) {
            int p = y * size.x + x;
            if (d > uintBitsToFloat(depth[p]) * (1.0 + DEPTH_TOL)) continue;
            atomicAdd(accum[5 * p + 0], v.x);
            atomicAdd(accum[5 * p + 1], v.y);
            atomicAdd(accum[5 * p + 2], v.z);
            atomicAdd(accum[5 * p + 3], v.w);
            atomicAdd(accum[5 * p + 4], 1u);
        }
}
#endif
