// Resolve of the compute point rasteriser (paper §4.3 playback): one
// fullscreen triangle; each pixel averages its accumulated points, fills a
// crack from its neighbours, or shows the sky.
//
// Crack fill (depth-aware, screen space): an empty pixel with at least
// FILL_MIN of its 8 neighbours covered takes the mean of the neighbours whose
// depth is within DEPTH_TOL of the nearest of them (so a crack in a wall takes
// the wall, not what shows through it). Beside a straight silhouette at most 3
// neighbours are covered, so outlines against the sky do not grow.
#include "common.glsl"
#if defined VERTEX_SHADER
void main() {
    vec2 p = vec2(float((gl_VertexID << 1) & 2), float(gl_VertexID & 2));
    gl_Position = vec4(p * 2.0 - 1.0, 0.0, 1.0);
}
#endif
#if defined FRAGMENT_SHADER
#include "points_sky.glsl"
layout(std430, binding = 2) readonly buffer Depth { uint depth[]; };
layout(std430, binding = 3) readonly buffer Accum { uint accum[]; };
uniform ivec2 size;
uniform float exposure;

vec4 mean_at(int p) {
    return vec4(accum[5 * p], accum[5 * p + 1], accum[5 * p + 2], accum[5 * p + 3])
         / (float(accum[5 * p + 4]) * ACCUM_SCALE);
}

void main() {
    ivec2 pix = ivec2(int(gl_FragCoord.x), size.y - 1 - int(gl_FragCoord.y));
    int p = pix.y * size.x + pix.x;
    if (accum[5 * p + 4] > 0u) { emit(mean_at(p), 1.0, uintBitsToFloat(depth[p]), exposure); return; }
    int covered = 0;
    float nearest = 3.0e38;
    for (int dy = -1; dy <= 1; ++dy)
        for (int dx = -1; dx <= 1; ++dx) {
            ivec2 q = pix + ivec2(dx, dy);
            if ((dx == 0 && dy == 0) || any(lessThan(q, ivec2(0))) || any(greaterThanEqual(q, size))) continue;
            int qi = q.y * size.x + q.x;
            if (accum[5 * qi + 4] == 0u) continue;
            covered += 1;
            nearest = min(nearest, uintBitsToFloat(depth[qi]));
        }
    if (covered >= FILL_MIN) {
        vec4 sum = vec4(0.0);
        float m = 0.0;
        for (int dy = -1; dy <= 1; ++dy)
            for (int dx = -1; dx <= 1; ++dx) {
                ivec2 q = pix + ivec2(dx, dy);
                if (any(lessThan(q, ivec2(0))) || any(greaterThanEqual(q, size))) continue;
                int qi = q.y * size.x + q.x;
                if (accum[5 * qi + 4] == 0u || uintBitsToFloat(depth[qi]) > nearest * (1.0 + DEPTH_TOL)) continue;
                sum += mean_at(qi);
                m += 1.0;
            }
        emit(sum / m, 0.5, nearest, exposure);
        return;
    }
    emit(vec4(sky_at(pix, size, exposure), 0.0), 0.0, 0.0, exposure);
}
#endif
