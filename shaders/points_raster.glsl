// Shared part of the two compute passes of the point rasteriser (paper §4.3,
// playback of the stored points; method of Schuetz, Kerbl, Wimmer, "Rendering
// Point Clouds with Compute Shaders", 2021, in its 32-bit two-pass form for
// GPUs without 64-bit atomics such as Mesa llvmpipe).
//
// Points stay resident in SSBOs. One dispatch per pass walks the chunks the CPU
// found inside the frustum: work[c] = (first point, count). Each point is
// drawn as its surfel (points_splat.glsl) over the screen box of the ellipse's
// projection, at most max_half px from its centre either way; a 1-px surfel
// costs one ray test. Points facing away from the eye are skipped.
// Defines: LOCAL (workgroup size), PER_THREAD, GROUPS_PER_CHUNK.
layout(local_size_x = LOCAL) in;

// 5 words per point: x, y, z float bits (m); snorm8 octahedral normal |
// octahedral surfel axis << 16; half major | half minor semi-axis << 16 (m)
// (no normals: word 3 = 0, word 4 = half sqrt(footprint)).
layout(std430, binding = 0) readonly buffer Positions { uint points[]; };
layout(std430, binding = 1) readonly buffer Colours { uvec2 colour[]; };    // half (r, g), half (b, lux/pi)
layout(std430, binding = 2) buffer Depth { uint depth[]; };                 // float bits of view depth, min wins
layout(std430, binding = 3) buffer Accum { uint accum[]; };                 // 5 per pixel: r, g, b, lux, weight
layout(std430, binding = 4) readonly buffer Work { uvec2 work[]; };

uniform mat4 view_proj;
uniform ivec2 size;        // image width, height (px)
uniform float splat_k;     // SPLAT_SCALE * focal length in px (no-normal squares)
uniform int max_half;      // MAX_SPLAT_PX: largest reach from the centre (px)
uniform vec3 eye;          // camera position (m)
uniform mat3 ray_basis;    // rows: right*tan*aspect, up*tan, forward
uniform int has_normal;    // 0: no normals stored, squares facing the viewer
uniform float min_facing;  // COVER_MIN_FACING_COS

#include "points_splat.glsl"

// A point ready to splat: its surfel (or square), screen box and depth.
struct Splat {
    Surfel s;
    ivec2 lo, hi;     // pixel box [lo, hi), rows from the top, clipped to the image
    float d;          // view depth of the centre (m); squares use it throughout
    vec2 px;          // centre in pixels
    float half_side;  // squares: half the side (px)
    float inv_area;   // 1 / max(1, screen half-extent x * y): small splats count more
};

// Project point i; false when it is outside the view, behind or facing away.
bool project(uint i, out Splat sp) {
    uint b = 5u * i;
    vec3 p = uintBitsToFloat(uvec3(points[b], points[b + 1u], points[b + 2u]));
    vec4 clip = view_proj * vec4(p, 1.0);
    sp.d = clip.w;  // perspective: w = distance along the view axis
    if (clip.z < -clip.w || clip.z > clip.w || sp.d <= 0.0) return false;
    vec2 to_px = vec2(0.5 * float(size.x), -0.5 * float(size.y));
    sp.px = clip.xy / sp.d * to_px + 0.5 * vec2(size);
    vec2 ext;
    if (has_normal != 0) {
        sp.s = unpack_surfel(p, points[b + 3u], points[b + 4u]);
        vec3 to_eye = eye - p;
        if (dot(sp.s.n, to_eye) < min_facing * length(to_eye)) return false;
        // screen half-extent of the ellipse, linearised at its centre
        vec2 r = 1.0 / sp.s.inv_r;
        vec4 cu = view_proj * vec4(sp.s.u * r.x, 0.0), cv = view_proj * vec4(sp.s.v * r.y, 0.0);
        vec2 du = (cu.xy - clip.xy * cu.w / sp.d) / sp.d * to_px;
        vec2 dv = (cv.xy - clip.xy * cv.w / sp.d) / sp.d * to_px;
        // 5 % for the perspective the linearisation misses on near surfels
        ext = min(1.05 * sqrt(du * du + dv * dv), vec2(float(max_half)));
    } else {
        sp.half_side = 0.5 * clamp(floor(splat_k * unpackHalf2x16(points[b + 4u]).x / sp.d + 0.5), 1.0,
                                   2.0 * float(max_half));
        ext = vec2(sp.half_side);
    }
    sp.inv_area = 1.0 / max(1.0, ext.x * ext.y);
    // pixels whose centres (x + 0.5) lie within ext of the centre
    sp.lo = max(ivec2(ceil(sp.px - ext - 0.5)), ivec2(0));
    sp.hi = min(ivec2(floor(sp.px + ext - 0.5)) + 1, size);
    if (has_normal == 0) {  // squares always hold at least the pixel the point is in
        sp.lo = max(min(sp.lo, ivec2(floor(sp.px))), ivec2(0));
        sp.hi = min(max(sp.hi, ivec2(floor(sp.px)) + 1), size);
    }
    return all(lessThan(sp.lo, sp.hi));
}

// Does pixel pix belong to the splat? d: depth there, r2: squared radius (0..1).
bool covers(Splat sp, ivec2 pix, out float d, out float r2) {
    if (has_normal != 0) return surfel_hit(sp.s, pix, d, r2);
    vec2 off = (vec2(pix) + 0.5 - sp.px) / sp.half_side;
    d = sp.d;
    r2 = 0.5 * dot(off, off);
    return true;
}

void splat(uint i);  // the pass's work on one point

void main() {
    uint chunk = gl_WorkGroupID.x / uint(GROUPS_PER_CHUNK);
    uint sub = gl_WorkGroupID.x % uint(GROUPS_PER_CHUNK);
    uvec2 wk = work[chunk];
    for (uint j = 0u; j < uint(PER_THREAD); ++j) {
        uint i = (sub * uint(PER_THREAD) + j) * uint(LOCAL) + gl_LocalInvocationID.x;
        if (i >= wk.y) break;
        splat(wk.x + i);
    }
}
