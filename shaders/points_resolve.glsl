// Resolve of the compute point rasteriser (paper §4.3 playback): one
// fullscreen triangle; each pixel shows the colour its winning point wrote,
// fills a crack from its neighbours, or shows the sky.
//
// Crack fill (depth-aware, screen space; twice, see the fill pass): an
// empty pixel with at least FILL_MIN of its 8 neighbours covered takes the
// mean of the neighbours whose depth is within DEPTH_TOL of the nearest of
// them (so a crack in a wall takes the wall, not what shows through it).
// Beside a straight silhouette at most 3 neighbours are covered, so outlines
// against the sky do not grow.
// Depths here are the keys' depth buckets (2^-DEPTH_MANTISSA relative), except
// the one written out (LINEAR: the exact depth of the winning hit).
// PACKED (the single pass, points_key.glsl): a key holds the winning point's
// slot; its colour (and lux) is fetched here, and (LINEAR) its exact depth is
// recomputed: where its surfel's plane meets the pixel ray, or without
// normals its centre's depth.
#include "common.glsl"
#if defined VERTEX_SHADER
void main() {
    vec2 p = vec2(float((gl_VertexID << 1) & 2), float(gl_VertexID & 2));
    gl_Position = vec4(p * 2.0 - 1.0, 0.0, 1.0);
}
#endif
#if defined FRAGMENT_SHADER || defined COMPUTE_SHADER
#if defined COMPUTE_SHADER
layout(local_size_x = LOCAL) in;
#endif
#include "points_sky.glsl"
#include "points_rgb9e5.glsl"
#if defined FILL_STAGE && FILL_STAGE == 2
layout(std430, binding = 2) buffer Keys { uint keys[]; };                // ~key, 0 = empty
#else
layout(std430, binding = 2) readonly buffer Keys { uint keys[]; };       // ~key, 0 = empty
#endif
uniform ivec2 size;
uniform float exposure;
#if defined PACKED
#include "points_key.glsl"
#include "points_surfel.glsl"
layout(std430, binding = 0) readonly buffer Points { uvec4 points[]; };  // x, y, z, RGB9E5
layout(std430, binding = 1) readonly buffer Surfels { uvec4 surfels[]; };
layout(std430, binding = 4) readonly buffer Blocks { uvec2 blocks[]; };  // first point, count | growth << 16
layout(std430, binding = 5) readonly buffer PointLux { float point_lux[]; };
uniform mat4 view_proj;
uniform vec3 eye;
uniform int has_normal;

// Index of the point holding complemented key k.
uint winner(uint k) {
    uint slot = (~k) & 0xFFFFFu;
    return blocks[slot >> 6u].x + (slot & 63u);
}

// Display-linear rgb and lux/pi x exposure of covered pixel p.
vec4 value_at(int p) {
    uint i = winner(keys[p]);
#if defined LINEAR
    float lux = point_lux[i] / PI;
#else
    float lux = 0.0;
#endif
    return vec4(decode_rgb9e5(points[i].w), lux) * exposure;
}

// View depth (m) of pixel pix's winning point i (see the header).
float exact_depth(uint i, ivec2 pix) {
    vec3 pos = uintBitsToFloat(points[i].xyz);
    float d = (view_proj * vec4(pos, 1.0)).w;
    if (has_normal == 0) return d;
    vec3 su, sv;
    surfel_axes(surfels[i], 1.0, su, sv);
    vec3 n = normalize(cross(su, sv));
    vec2 ndc = vec2((float(pix.x) + 0.5) / float(size.x) * 2.0 - 1.0, 1.0 - (float(pix.y) + 0.5) / float(size.y) * 2.0);
    vec3 dir = ndc.x * ray_basis[0] + ndc.y * ray_basis[1] + ray_basis[2];  // depth component 1
    float dn = dot(dir, n);
    float t = abs(dn) > 1e-6 ? dot(pos - eye, n) / dn : d;
    return (t > 0.5 * d && t < 2.0 * d) ? t : d;  // grazing: the centre's depth
}
#else
layout(std430, binding = 3) readonly buffer Colour { uint colour[]; };   // RGB9E5 cd/m^2
#if defined LINEAR
layout(std430, binding = 6) readonly buffer PixelLux { float pixel_lux[]; };
layout(std430, binding = 7) readonly buffer PixelDepth { float pixel_depth[]; };
#endif

// Display-linear rgb and lux/pi x exposure of covered pixel p.
vec4 value_at(int p) {
#if defined LINEAR
    float lux = pixel_lux[p] / PI;
#else
    float lux = 0.0;
#endif
    return vec4(decode_rgb9e5(colour[p]), lux) * exposure;
}

// Depth bucket (m) of a complemented key.
float key_depth(uint stored) { return uintBitsToFloat(~stored & ~((1u << uint(23 - DEPTH_MANTISSA)) - 1u)); }
#endif

// Crack fill of empty pixel pix (see the header): false if it is no crack,
// else its value (as value_at), nearest neighbour's depth bucket and key.
bool fill(ivec2 pix, out vec4 value, out float nearest, out uint nearest_key) {
    int covered = 0;
    nearest = 3.0e38;
    nearest_key = 0u;
    for (int dy = -1; dy <= 1; ++dy)
        for (int dx = -1; dx <= 1; ++dx) {
            ivec2 q = pix + ivec2(dx, dy);
            if ((dx == 0 && dy == 0) || any(lessThan(q, ivec2(0))) || any(greaterThanEqual(q, size))) continue;
            uint k = keys[q.y * size.x + q.x];
            if (k == 0u) continue;
            covered += 1;
            float kd = key_depth(k);
            if (kd < nearest) nearest_key = k;
            nearest = min(nearest, kd);
        }
    value = vec4(0.0);
    if (covered < FILL_MIN) return false;
    float m = 0.0;
    for (int dy = -1; dy <= 1; ++dy)
        for (int dx = -1; dx <= 1; ++dx) {
            ivec2 q = pix + ivec2(dx, dy);
            if (any(lessThan(q, ivec2(0))) || any(greaterThanEqual(q, size))) continue;
            int qi = q.y * size.x + q.x;
            uint k = keys[qi];
            if (k == 0u || key_depth(k) > nearest * (1.0 + DEPTH_TOL)) continue;
            value += value_at(qi);
            m += 1.0;
        }
    value /= m;
    return true;
}

// The crack candidates the resolve lists for the fill pass: [0..2] the
// indirect dispatch size (x = ceil(count / LOCAL), 1, 1), [3] the count, then
// the pixels (row * width + column, row 0 = top).
layout(std430, binding = 10) buffer Cracks { uint crack_groups; uint crack_y; uint crack_z; uint crack_count;
                                             uint cracks[]; };

// Whether empty pixel pix may be a crack: FILL_MIN > 4 needs a covered edge
// neighbour (only 4 of the 8 are corners), so deep in the sky 4 reads, not 8
// (clamped at the image's edge to the pixel itself, which is empty).
bool crack_candidate(ivec2 pix) {
#if FILL_MIN > 4
    ivec2 a = max(pix - 1, ivec2(0)), b = min(pix + 1, size - 1);
    return (keys[pix.y * size.x + a.x] | keys[pix.y * size.x + b.x]
            | keys[a.y * size.x + pix.x] | keys[b.y * size.x + pix.x]) != 0u;
#else
    return true;
#endif
}

#if defined FRAGMENT_SHADER
// The resolve: a covered pixel shows its point, an empty one the sky; an
// empty one that may be a crack is listed for the fill pass below. llvmpipe
// runs every branch any lane of a SIMD row takes, under a lane mask, loops'
// first trips and code after discard included, so the fill, which few pixels
// need, runs as its own pass (docs/playback.md#crack-fill).
void main() {
    ivec2 pix = ivec2(int(gl_FragCoord.x), size.y - 1 - int(gl_FragCoord.y));
    int p = pix.y * size.x + pix.x;
    bool covered = keys[p] != 0u;
    vec4 value;
    float cover = 0.0, depth = 0.0;
    if (covered) {
        value = value_at(p);
        cover = 1.0;
#if defined LINEAR && defined PACKED
        depth = exact_depth(winner(keys[p]), pix);
#elif defined LINEAR
        depth = pixel_depth[p];
#endif
    } else {
        value = vec4(sky_at(pix, size, exposure), 0.0);
        if (crack_candidate(pix)) {
            uint at = atomicAdd(crack_count, 1u);
            if (at % uint(LOCAL) == 0u) atomicAdd(crack_groups, 1u);
            cracks[at] = uint(p);
        }
    }
    // one emit: under lane masks each emit (the sRGB encoding) runs for
    // every branch any lane of the row takes
    emit(value, cover, depth, exposure);
}
#else
// emit's values (points_sky.glsl) stored into the frame's textures, bound
// as images 0 and 1 (pixel row 0 = top).
#if defined DISPLAY
layout(rgba8, binding = 0) writeonly uniform image2D frame_colour;
void store(ivec2 pix, vec4 v, float cover, float depth, float exposure) {
    imageStore(frame_colour, ivec2(pix.x, size.y - 1 - pix.y), vec4(fast_srgb(v.rgb), 1.0));
}
#else
layout(rgba32f, binding = 0) writeonly uniform image2D frame_colour;
layout(rg32f, binding = 1) writeonly uniform image2D frame_coverage;
void store(ivec2 pix, vec4 v, float cover, float depth, float exposure) {
    ivec2 q = ivec2(pix.x, size.y - 1 - pix.y);
    imageStore(frame_colour, q, vec4(v.rgb / exposure, v.a * PI / exposure));
    imageStore(frame_coverage, q, vec4(cover, depth, 0.0, 0.0));
}
#endif

// The fill pass: one thread per listed candidate; a crack (see the header)
// overwrites the sky the resolve wrote with its neighbours' mean. PACKED
// frames fill twice, so a gap two pixels deep (where a far chunk's LOD
// prefix leaves grazing ground sparse) closes from both sides: stage 1
// fills and records each filled candidate's nearest neighbour's key (by
// its index in the list), stage 2 writes those keys into the key buffer,
// stage 3 fills the candidates still empty, with the first fills among
// their neighbours. (Two threads of one stage never write a key another
// reads.) Without PACKED stage 1 alone runs, without the record.
#if defined FILL_STAGE && defined PACKED
layout(std430, binding = 11) buffer FillKeys { uint fill_keys[]; };
#endif
void main() {
    uint at = gl_GlobalInvocationID.x;
    if (at >= crack_count) return;
    int p = int(cracks[at]);
#if defined FILL_STAGE && FILL_STAGE == 2
    if (fill_keys[at] != 0u) keys[p] = fill_keys[at];
#else
#if defined FILL_STAGE && FILL_STAGE == 3
    if (keys[p] != 0u) return;  // filled by stage 1
#endif
    ivec2 pix = ivec2(p % size.x, p / size.x);
    vec4 value;
    float nearest;
    uint nearest_key;
    bool filled = fill(pix, value, nearest, nearest_key);
    if (filled) store(pix, value, 0.5, nearest, exposure);
#if defined FILL_STAGE && FILL_STAGE == 1 && defined PACKED
    fill_keys[at] = filled ? nearest_key : 0u;
#endif
#endif
}
#endif
#endif
