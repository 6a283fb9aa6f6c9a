// Point rasteriser, pass 2 of 2 (paper §4.3 playback; Schuetz et al. 2021):
// the point that holds its pixel's key (pass 1) writes its colour there; no
// atomics, no averaging: the pixel shows the front surface's point sampled
// nearest its centre, as a point-sampled direct render would.
// LINEAR (export, Frame): also its lux and exact view depth.
// Keys are compared up to 1 in the distance bits in case the two passes'
// arithmetic differs by an ulp (then either point of that pixel may win).
#if defined COMPUTE_SHADER
#include "points_raster.glsl"
layout(std430, binding = 3) writeonly buffer Colour { uint colour[]; };    // RGB9E5 cd/m^2
#if defined LINEAR
layout(std430, binding = 5) readonly buffer PointLux { float point_lux[]; };  // lux
layout(std430, binding = 6) writeonly buffer PixelLux { float pixel_lux[]; };
layout(std430, binding = 7) writeonly buffer PixelDepth { float pixel_depth[]; };  // view depth (m)
#endif

void visit(uint i, int p, uint key, float d) {
    uint best = ~keys[p];
    if (key - best + 1u > 2u) return;  // |key - best| > 1 (unsigned wrap)
    colour[p] = points[i].w;
#if defined LINEAR
    pixel_lux[p] = point_lux[i];
    pixel_depth[p] = d;
#endif
}
#endif
