// Point rasteriser, pass 1 of 2 (paper §4.3 playback; Schuetz et al. 2021):
// the nearest view depth of every pixel, by atomicMin on the float bits
// (positive IEEE floats order like their unsigned bit patterns).
#if defined COMPUTE_SHADER
#include "points_raster.glsl"

void splat(uint i) {
    ivec2 p0; int s; float d; vec2 px;
    if (!project(i, p0, s, d, px)) return;
    uint bits = floatBitsToUint(d);
    ivec2 lo = max(p0, ivec2(0)), hi = min(p0 + s, size);
    for (int y = lo.y; y < hi.y; ++y)
        for (int x = lo.x; x < hi.x; ++x)
            atomicMin(depth[y * size.x + x], bits);
}
#endif
