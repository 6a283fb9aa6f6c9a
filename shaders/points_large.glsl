// Single-pass point rasteriser, large points (paper §4.3 playback): one thread
// per point the hot pass (points_fast.glsl) listed as too large for one
// pixel; it is drawn as its surfel (points_splat.glsl: every pixel of the
// ellipse's screen box whose centre ray meets it, at the hit's depth; here
// with the ray's dot products stepped along each row, and only over the
// ellipse's exact span of each row) or, without normals, as a facing square,
// writing the same packed keys.
// Dispatched indirectly with the size the hot pass counted.
// Defines: LOCAL, DIST_BIAS.
#if defined COMPUTE_SHADER
layout(local_size_x = LOCAL) in;

layout(std430, binding = 0) readonly buffer Points { uvec4 points[]; };
layout(std430, binding = 1) readonly buffer Surfels { uvec4 surfels[]; };  // points_surfel.glsl
layout(std430, binding = 2) buffer Keys { uint keys[]; };      // ~key, 0 = empty
layout(std430, binding = 4) readonly buffer Blocks { uvec2 blocks[]; };  // as points_fast.glsl
layout(std430, binding = 8) readonly buffer Large { uint large_groups; uint large_y; uint large_z; uint large_count;
                                                    uint large[]; };

#include "points_splat.glsl"
#include "points_key.glsl"

void main() {
    uint at = gl_GlobalInvocationID.x;
    if (at >= large_count) return;
    uint slot = large[at];
    uvec2 blk = blocks[slot >> 6u];
    uint i = blk.x + (slot & 63u);
    float grow = unpackHalf2x16(blk.y).y;  // the point LOD's surfel growth
    vec3 pos = uintBitsToFloat(points[i].xyz);
    vec4 clip = view_proj * vec4(pos, 1.0);
    float d0 = clip.w;
    vec2 px = (clip.xy / d0 * vec2(0.5, -0.5) + 0.5) * vec2(size);
    uvec4 surf = surfels[i];
    vec2 to_px = vec2(0.5 * float(size.x), -0.5 * float(size.y));
    vec2 ext;
    Surfel s;
    float half_side = 0.0;
    if (has_normal != 0) {
        s = unpack_surfel(pos, surf, grow);
        // screen half-extent of the ellipse, linearised at its centre
        vec2 r = 1.0 / s.inv_r;
        vec4 cu = view_proj * vec4(s.u * r.x, 0.0), cv = view_proj * vec4(s.v * r.y, 0.0);
        vec2 du = (cu.xy - clip.xy * cu.w / d0) / d0 * to_px;
        vec2 dv = (cv.xy - clip.xy * cv.w / d0) / d0 * to_px;
        // 5 % for the perspective the linearisation misses on near surfels
        ext = min(1.05 * sqrt(du * du + dv * dv), vec2(float(max_half)));
    } else {
        half_side = 0.5 * clamp(floor(splat_k * grow * unpackHalf2x16(surf.x).x / d0 + 0.5), 1.0, 2.0 * float(max_half));
        ext = vec2(half_side);
    }
    // pixels whose centres (x + 0.5) lie within ext of the centre
    ivec2 lo = max(ivec2(ceil(px - ext - 0.5)), ivec2(0));
    ivec2 hi = min(ivec2(floor(px + ext - 0.5)) + 1, size);
    if (has_normal == 0) {  // squares always hold at least the pixel the point is in
        lo = max(min(lo, ivec2(floor(px))), ivec2(0));
        hi = min(max(hi, ivec2(floor(px)) + 1), size);
    }
    if (has_normal == 0) {
        for (int y = lo.y; y < hi.y; ++y)
            for (int x = lo.x; x < hi.x; ++x)
                atomicMax(keys[y * size.x + x], ~point_key(d0, length(vec2(x, y) + 0.5 - px), slot));
        return;
    }
    // surfel_hit (points_splat.glsl) without its per-pixel setup: the pixel
    // ray is linear in the pixel, dir(x, y) = ray0 + x * ray_x + y * ray_y,
    // so its dot products with n, u, v are too (3 adds a pixel along a row);
    // the hit's depth is c_n / (dir . n), its disc coordinates
    // (depth (dir . u) - c_u, depth (dir . v) - c_v) / r
    vec3 ray_x = ray_basis[0] * (2.0 / float(size.x)), ray_y = ray_basis[1] * (-2.0 / float(size.y));
    vec3 ray0 = ray_basis[2] + ray_basis[0] * (1.0 / float(size.x) - 1.0) + ray_basis[1] * (1.0 - 1.0 / float(size.y));
    mat3 nuv = mat3(s.n, s.u, s.v);
    vec3 rel = s.p - eye;
    vec3 c = rel * nuv;                         // (rel . n, rel . u, rel . v)
    vec3 gx = ray_x * nuv, gy = ray_y * nuv;    // per pixel right, per pixel down
    vec3 row = ray0 * nuv + float(lo.x) * gx + float(lo.y) * gy;
    for (int y = lo.y; y < hi.y; ++y, row += gy) {
        int x0 = lo.x, x1 = hi.x;
        // the row's span of the ellipse: at t pixels right of lo.x the hit's
        // disc coordinates are L(t) / N(t), L and N linear in t, so the
        // ellipse is Q(t) = |L(t)|^2 - N(t)^2 <= 0, a quadratic; loop over
        // its roots (a pixel of margin), not the whole box row
        vec2 l0 = (c.x * row.yz - c.yz * row.x) * s.inv_r, l1 = (c.x * gx.yz - c.yz * gx.x) * s.inv_r;
        float qa = dot(l1, l1) - gx.x * gx.x, qb = 2.0 * (dot(l0, l1) - row.x * gx.x);
        float qc = dot(l0, l0) - row.x * row.x, disc = qb * qb - 4.0 * qa * qc;
        if (qa > 1e-12) {
            float root = sqrt(max(disc, 0.0));
            float t0 = (-qb - root) / (2.0 * qa), t1 = (-qb + root) / (2.0 * qa);
            x0 = disc < 0.0 ? hi.x : max(lo.x, lo.x + int(floor(t0)));
            x1 = disc < 0.0 ? hi.x : min(hi.x, lo.x + int(ceil(t1)) + 1);
        }
        vec3 g = row + float(x0 - lo.x) * gx;
        for (int x = x0; x < x1; ++x, g += gx) {
            if (abs(g.x) < 1e-8) continue;
            float d = c.x / g.x;
            vec2 e = (d * g.yz - c.yz) * s.inv_r;
            if (dot(e, e) > 1.0 || d <= 0.0) continue;
            atomicMax(keys[y * size.x + x], ~point_key(d, length(vec2(x, y) + 0.5 - px), slot));
        }
    }
}
#endif
