// Single-pass point rasteriser, hot pass (paper §4.3 playback; Schuetz et al.
// 2021): one thread per slot of the frame's blocks (blocks[slot >> 6] = first
// point, count | surfel growth << 16: a run of one chunk's points, the prefix
// the point LOD keeps, whose surfels grow to stand for the points left out).
// A point whose surfel certainly projects under FAST_PX px in radius owns the
// pixel its centre falls in: one atomicMax of its complemented packed key
// (points_key.glsl). A medium one (screen box within MEDIUM_PX of its
// centre) is splatted here over its box of at most 4x4 pixels: its surfel's
// ellipse and depth are linearised at the centre (a 2x2 map from the
// ellipse's unit disc to pixels, exact to well under a pixel at these
// sizes), so per pixel a few multiply-adds replace the ray test.
// Larger ones are appended to the large list
// for points_large.glsl (exact ellipse splats), which writes the same keys;
// the resolve then fetches the winner's colour by its slot. Per point this
// pass reads 32 bytes: position (16, colour unused) and surfel (16:
// points_surfel.glsl).
// Defines: LOCAL, PER_THREAD, FAST_PX, MEDIUM_PX (<= 1.5), DIST_BIAS.
#if defined COMPUTE_SHADER
layout(local_size_x = LOCAL) in;

layout(std430, binding = 0) readonly buffer Points { uvec4 points[]; };
layout(std430, binding = 1) readonly buffer Surfels { uvec4 surfels[]; };  // points_surfel.glsl
layout(std430, binding = 2) buffer Keys { uint keys[]; };      // ~key, 0 = empty
layout(std430, binding = 4) readonly buffer Blocks { uvec2 blocks[]; };
// [0..2] indirect dispatch size of points_large (x = ceil(count / LOCAL), 1, 1),
// [3] count, then the packed slots of the large points.
layout(std430, binding = 8) buffer Large { uint large_groups; uint large_y; uint large_z; uint large_count;
                                           uint large[]; };

#include "points_splat.glsl"
#include "points_key.glsl"

void main() {
    for (uint j = 0u; j < uint(PER_THREAD); ++j) {
        // LOCAL consecutive slots per step: a SIMD row of lanes shares a block
        uint slot = (gl_WorkGroupID.x * uint(PER_THREAD) + j) * uint(LOCAL) + gl_LocalInvocationID.x;
        uvec2 blk = blocks[slot >> 6u];
        if ((slot & 63u) >= (blk.y & 0xFFFFu)) continue;
        uint i = blk.x + (slot & 63u);
        float grow = unpackHalf2x16(blk.y).y;
        vec3 pos = uintBitsToFloat(points[i].xyz);
        vec4 clip;
        vec2 ndc, px;
        if (!project_point(pos, clip, ndc, px)) continue;
        float d = clip.w;
        uvec4 surf = surfels[i];
        float radius = unpackHalf2x16(surf.x).x * grow;  // no normals: half the square's side
        bool fast, medium = false;
        vec2 du = vec2(1.0, 0.0), dv = vec2(0.0, 1.0), wg = vec2(0.0), ext = vec2(0.0);
        if (has_normal != 0) {
            vec3 su, sv;  // the semi-axis vectors, grown
            surfel_axes(surf, grow, su, sv);
            vec3 n = cross(su, sv), to_eye = eye - pos;  // n: ru rv x the unit normal
            if (dot(n, to_eye) < min_facing * sqrt(dot(n, n) * dot(to_eye, to_eye))) continue;
            radius = sqrt(max(dot(su, su), dot(sv, sv)));
            // bounding sphere of the surfel, stretched off-axis by <= 1 / cos^2
            vec3 ray = ndc.x * ray_basis[0] + ndc.y * ray_basis[1] + ray_basis[2];
            fast = radius * focal * dot(ray, ray) < FAST_PX * d;
            // pixels per unit of the ellipse's disc coordinates (a, b) and the
            // depth change per unit (the clip w of the axis vectors)
            // (w = 0 directions: the matrix's first three columns)
            vec4 cu = su.x * view_proj[0] + su.y * view_proj[1] + su.z * view_proj[2];
            vec4 cv = sv.x * view_proj[0] + sv.y * view_proj[1] + sv.z * view_proj[2];
            vec2 to_px = vec2(0.5 * float(size.x), -0.5 * float(size.y)) / d;
            du = (cu.xy - ndc * cu.w) * to_px;
            dv = (cv.xy - ndc * cv.w) * to_px;
            wg = vec2(cu.w, cv.w) / d;
            // 5 % for the perspective the linearisation misses (as points_large)
            ext = 1.05 * sqrt(du * du + dv * dv);
            float det = du.x * dv.y - dv.x * du.y;
            // |det| < 1e-4 px^2: an edge-on sliver that meets no pixel centre
            medium = !fast && all(lessThanEqual(ext, vec2(MEDIUM_PX))) && abs(det) > 1e-4;
            fast = fast || (!medium && all(lessThanEqual(ext, vec2(MEDIUM_PX))));  // sliver: its pixel
        } else {
            fast = splat_k * radius < 1.5 * d;  // the square rounds to 1 px
        }
        {
            // the medium splat over its box, linearised (see the header); a
            // fast point is the one pixel its centre is in (one code path:
            // llvmpipe runs both sides of a branch under lane masks)
            float det = du.x * dv.y - dv.x * du.y;
            mat2 to_disc = mat2(dv.y, -du.y, -dv.x, du.x) / (medium ? det : 1.0);  // inverse of mat2(du, dv)
            // the pixel centres (x + 0.5) within ext of the centre, clipped to
            // the image: at most 4 a side (ext <= 1.5), 2 when ext < 1 (most)
            ivec2 lo = max(ivec2(ceil(px - ext - 0.5)), ivec2(0));
            ivec2 hi = min(ivec2(floor(px + ext - 0.5)), size - 1);
            if (fast) {
                lo = ivec2(floor(px));
                hi = any(lessThan(lo, ivec2(0))) || any(greaterThanEqual(lo, size)) ? lo - 1 : lo;
            } else if (!medium) {
                hi = lo - 1;  // large: points_large.glsl
            }
            float q0 = log2(d) * depth_scale + depth_offset;
            for (int y = lo.y; y <= hi.y; ++y)
                for (int x = lo.x; x <= hi.x; ++x) {
                    vec2 o = vec2(x, y) + 0.5 - px;
                    vec2 ab = fast ? vec2(0.0) : to_disc * o;
                    if (dot(ab, ab) > 1.0) continue;
                    float dist = length(o);
                    // relative depth change; log2(1 + e) to second order (e < 5 %: error < 0.01 %)
                    float e = (1.0 + dot(ab, wg)) * (1.0 + DIST_BIAS * dist / (dist + 0.5)) - 1.0;
                    float q = clamp(q0 + depth_scale * 1.4426950 * (e - 0.5 * e * e), 0.0, 4094.0);
                    atomicMax(keys[y * size.x + x], ~((uint(q) << 20u) | slot));
                }
        }
        if (!fast && !medium) {  // for points_large.glsl
            uint at = atomicAdd(large_count, 1u);
            if (at % uint(LOCAL) == 0u) atomicAdd(large_groups, 1u);
            large[at] = slot;
        }
    }
}
#endif
