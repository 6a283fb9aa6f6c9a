// Point rasteriser, pass 1 of 2 (paper §4.3 playback; Schuetz et al. 2021):
// the smallest pixel_key of every pixel (nearest depth bucket, then the point
// centred nearest the pixel centre). Stored complemented with atomicMax so a
// zero-cleared buffer means "no point".
#if defined COMPUTE_SHADER
#include "points_raster.glsl"

void visit(uint i, int p, uint key, float d) { atomicMax(keys[p], ~key); }
#endif
