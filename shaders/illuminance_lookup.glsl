// Sums shadowed sky-element and sun light at surface points (paper §3.1-3.3):
// for each point of the region and each tile of the current atlas pass, the
// element's unshadowed contribution E_i = max(0, n . v_i) is added, times the
// shadow-map visibility, if LOD keeps it (E_i >= the point's threshold, §3.3).
// Sun tiles (kind 1) write the sun's visibility into acc.w instead.
// Sums are float: 471 terms of <= 1e5 lux keep ~1e-7 relative rounding.
#include "shadow_lookup.glsl"
#if defined COMPUTE_SHADER
layout(local_size_x = 64) in;
struct Receiver { vec4 pos; vec4 normal; };          // pos.w: LOD threshold (lux)
layout(std430, binding = 0) readonly buffer Points { Receiver pts[]; };
layout(std430, binding = 1) buffer Acc { vec4 acc[]; };   // rgb sky lux, w sun visibility
layout(std430, binding = 2) readonly buffer Tiles { ShadowTile tiles[]; };
uniform sampler2D u_atlas;
uniform int u_count;
uniform int u_tiles;
uniform float u_normal_offset;
uniform float u_slope;
uniform float u_constant;

void main() {
    uint i = gl_GlobalInvocationID.x;
    if (i >= uint(u_count)) return;
    vec3 p = pts[i].pos.xyz;
    float threshold = pts[i].pos.w;
    vec3 n = pts[i].normal.xyz;
    vec4 sum = acc[i];
    for (int k = 0; k < u_tiles; ++k) {
        ShadowTile tile = tiles[k];
        vec3 d = normalize(tile.vector.xyz);
        float e = dot(n, tile.vector.xyz);
        if (tile.params.y > 0.5) {                         // the sun
            if (e > 0.0) sum.w = shadow_visible(u_atlas, tile, p, n, d, u_normal_offset, u_slope, u_constant);
            continue;
        }
        if (e <= 0.0 || e < threshold) continue;          // behind the surface, or dropped by LOD
        float h = shadow_visible(u_atlas, tile, p, n, d, u_normal_offset, u_slope, u_constant);
        sum.rgb += (e * tile.vector.w * h) * tile.colour.rgb;
    }
    acc[i] = sum;
}
#endif
