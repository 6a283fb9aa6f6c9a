// Point rasteriser, pass 1 of 2 (paper §4.3 playback; Schuetz et al. 2021):
// the nearest view depth of every pixel, by atomicMin on the float bits
// (positive IEEE floats order like their unsigned bit patterns).
#if defined COMPUTE_SHADER
#include "points_raster.glsl"

void splat(uint i) {
    Splat sp;
    if (!project(i, sp)) return;
    for (int y = sp.lo.y; y < sp.hi.y; ++y)
        for (int x = sp.lo.x; x < sp.hi.x; ++x) {
            float d, r2;
            if (covers(sp, ivec2(x, y), d, r2)) atomicMin(depth[y * size.x + x], floatBitsToUint(d));
        }
}
#endif
