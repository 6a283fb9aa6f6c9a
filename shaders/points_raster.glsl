// Shared part of the two compute passes of the point rasteriser (paper §4.3,
// playback of the stored points; after Schuetz, Kerbl, Wimmer, "Rendering
// Point Clouds with Compute Shaders", 2021, in a 32-bit two-pass form for
// GPUs without 64-bit atomics such as Mesa llvmpipe).
//
// Points stay resident in SSBOs. One dispatch per pass walks the chunks the CPU
// found inside the frustum: work[c] = (first point, count | surfel growth << 16:
// the prefix the point LOD keeps, as half float). Points facing away
// from the eye are skipped. A point whose surfel is certainly under FAST_PX px
// in radius takes the fast path: it owns the one pixel its centre falls in (no
// ellipse test). A larger one is drawn as its surfel (points_splat.glsl): every
// pixel of the ellipse's screen box whose centre ray meets the ellipse.
//
// Per pixel both passes compute the same 32-bit key (pixel_key): the top bits
// are the view depth's float bits cut to DEPTH_MANTISSA mantissa bits (a depth
// bucket 2^-DEPTH_MANTISSA relative wide), the low 23 - DEPTH_MANTISSA bits the
// distance (px) from the pixel centre to the point's projected centre. Pass 1
// keeps the smallest key per pixel (atomicMax of the complement, so a zero-cleared
// buffer is empty); pass 2 lets the point holding that key write its colour.
// So each pixel shows the nearest surface, and on it the point sampled closest
// to the pixel centre -- the point-sampled image a direct render gives.
// Both passes compute keys with the same code; pass 2 still allows an ulp.
// Defines: LOCAL (workgroup size), PER_THREAD, GROUPS_PER_CHUNK, FAST_PX,
// DEPTH_MANTISSA.
layout(local_size_x = LOCAL) in;

// 4 words per point: x, y, z float bits (m), colour RGB9E5 (cd/m^2).
layout(std430, binding = 0) readonly buffer Points { uvec4 points[]; };
// 4 words per point: the surfel's semi-axis vectors (points_surfel.glsl).
layout(std430, binding = 1) readonly buffer Surfels { uvec4 surfels[]; };
layout(std430, binding = 2) buffer Keys { uint keys[]; };                 // ~key, 0 = empty
layout(std430, binding = 4) readonly buffer Work { uvec2 work[]; };

#include "points_splat.glsl"

// A large point ready to splat (slow path).
struct Splat {
    Surfel s;         // with normals: the unpacked surfel
    ivec2 lo, hi;     // pixel box [lo, hi), rows from the top, clipped to the image
    float d;          // view depth of the centre (m); squares use it throughout
    vec2 px;          // centre in pixels (x right, y down)
    float half_side;  // squares: half the side (px)
};

// Key of a hit at view depth d, dist px from the pixel centre (see the header).
uint pixel_key(float d, float dist) {
    // the low 23 - DEPTH_MANTISSA bits hold dist in [0, 16) px
    const uint low = uint(23 - DEPTH_MANTISSA);
    return ((floatBitsToUint(d) >> low) << low) | uint(min(dist, 15.99) * float(1u << (low - 4u)));
}

// The pass's work on pixel p for point i, hit at view depth d (m).
void visit(uint i, int p, uint key, float d);

// Slow path: the pixels of point i's surfel (or square) box. clip: its clip
// position, px its centre in pixels, radii the packed half-float word, grow
// the point LOD's surfel growth (1: none).
void splat_large(uint i, vec3 pos, vec4 clip, vec2 px, uvec4 surf, float grow) {
    Splat sp;
    sp.d = clip.w;
    sp.px = px;
    vec2 to_px = vec2(0.5 * float(size.x), -0.5 * float(size.y));
    vec2 ext;
    if (has_normal != 0) {
        sp.s = unpack_surfel(pos, surf, grow);
        // screen half-extent of the ellipse, linearised at its centre
        vec2 r = 1.0 / sp.s.inv_r;
        vec4 cu = view_proj * vec4(sp.s.u * r.x, 0.0), cv = view_proj * vec4(sp.s.v * r.y, 0.0);
        vec2 du = (cu.xy - clip.xy * cu.w / sp.d) / sp.d * to_px;
        vec2 dv = (cv.xy - clip.xy * cv.w / sp.d) / sp.d * to_px;
        // 5 % for the perspective the linearisation misses on near surfels
        ext = min(1.05 * sqrt(du * du + dv * dv), vec2(float(max_half)));
    } else {
        sp.half_side = 0.5 * clamp(floor(splat_k * grow * unpackHalf2x16(surf.x).x / sp.d + 0.5), 1.0,
                                   2.0 * float(max_half));
        ext = vec2(sp.half_side);
    }
    // pixels whose centres (x + 0.5) lie within ext of the centre
    sp.lo = max(ivec2(ceil(sp.px - ext - 0.5)), ivec2(0));
    sp.hi = min(ivec2(floor(sp.px + ext - 0.5)) + 1, size);
    if (has_normal == 0) {  // squares always hold at least the pixel the point is in
        sp.lo = max(min(sp.lo, ivec2(floor(sp.px))), ivec2(0));
        sp.hi = min(max(sp.hi, ivec2(floor(sp.px)) + 1), size);
    }
    for (int y = sp.lo.y; y < sp.hi.y; ++y)
        for (int x = sp.lo.x; x < sp.hi.x; ++x) {
            float d = sp.d, r2;
            ivec2 pix = ivec2(x, y);
            if (has_normal != 0 && !surfel_hit(sp.s, pix, d, r2)) continue;
            visit(i, y * size.x + x, pixel_key(d, length(vec2(pix) + 0.5 - sp.px)), d);
        }
}

// Point i: culled, or drawn by the fast or the slow path. Kept flat (no
// structs) because llvmpipe spills large locals: this is the hot loop.
void splat(uint i, float grow) {
    uvec4 pt = points[i];
    vec3 pos = uintBitsToFloat(pt.xyz);
    vec4 clip;
    vec2 ndc, px;
    if (!project_point(pos, clip, ndc, px)) return;
    float d = clip.w;
    uvec4 surf = surfels[i];
    float radius = unpackHalf2x16(surf.x).x * grow;
    bool fast;
    if (has_normal != 0) {
        vec3 su, sv;
        surfel_axes(surf, grow, su, sv);
        vec3 n = normalize(cross(su, sv));
        radius = sqrt(max(dot(su, su), dot(sv, sv)));
        vec3 to_eye = eye - pos;
        if (dot(n, to_eye) < min_facing * length(to_eye)) return;
        // the surfel lies within a sphere of its major semi-axis; off-axis the
        // projection stretches it by at most 1 / cos^2 of the ray's angle
        // (|ray| / depth = 1 / cos, and the radial stretch is another 1 / cos)
        vec3 ray = ndc.x * ray_basis[0] + ndc.y * ray_basis[1] + ray_basis[2];
        fast = radius * focal * dot(ray, ray) < FAST_PX * d;
    } else {
        fast = splat_k * radius < 1.5 * d;  // the square rounds to 1 px
    }
    // a loop, not an if: llvmpipe runs both sides of an if under a lane mask,
    // but skips a loop no lane enters -- the slow path costs only where taken
    for (bool large = !fast; large; large = false) splat_large(i, pos, clip, px, surf, grow);
    if (!fast) return;
    ivec2 pix = ivec2(floor(px));
    if (any(lessThan(pix, ivec2(0))) || any(greaterThanEqual(pix, size))) return;
    visit(i, pix.y * size.x + pix.x, pixel_key(d, length(vec2(pix) + 0.5 - px)), d);
}

void main() {
    uint chunk = gl_WorkGroupID.x / uint(GROUPS_PER_CHUNK);
    uint sub = gl_WorkGroupID.x % uint(GROUPS_PER_CHUNK);
    uvec2 wk = work[chunk];
    uint count = wk.y & 0xFFFFu;              // the prefix the point LOD keeps
    float grow = unpackHalf2x16(wk.y).y;      // its surfels' growth
    for (uint j = 0u; j < uint(PER_THREAD); ++j) {
        uint i = (sub * uint(PER_THREAD) + j) * uint(LOCAL) + gl_LocalInvocationID.x;
        if (i >= count) break;
        splat(wk.x + i, grow);
    }
}
