// Shared part of the two compute passes of the point rasteriser (paper §4.3,
// playback of the stored points; method of Schuetz, Kerbl, Wimmer, "Rendering
// Point Clouds with Compute Shaders", 2021, in its 32-bit two-pass form for
// GPUs without 64-bit atomics such as Mesa llvmpipe).
//
// Points stay resident in SSBOs. One dispatch per pass walks the chunks the CPU
// found inside the frustum: work[c] = (first point, count). A point covers a
// square splat of side s px whose area is its footprint projected on screen:
// s = round(splat_k * sqrt(footprint * |cos v|) / depth), v the angle between
// its normal and the ray to the eye, clamped to [1, max_splat]. On the frame
// that acquired it that is 1 px; nearer, it grows so the surface stays closed.
// (Without |cos v| a wall seen at grazing angles would splat far off itself.)
// Defines: LOCAL (workgroup size), PER_THREAD, GROUPS_PER_CHUNK.
layout(local_size_x = LOCAL) in;

// xyz: float bits (m); w: half sqrt(footprint) (m) | snorm8 octahedral normal << 16
layout(std430, binding = 0) readonly buffer Positions { uvec4 points[]; };
layout(std430, binding = 1) readonly buffer Colours { uvec2 colour[]; };    // half (r, g), half (b, lux/pi)
layout(std430, binding = 2) buffer Depth { uint depth[]; };                 // float bits of view depth, min wins
layout(std430, binding = 3) buffer Accum { uint accum[]; };                 // 5 per pixel: r, g, b, lux, count
layout(std430, binding = 4) readonly buffer Work { uvec2 work[]; };

uniform mat4 view_proj;
uniform ivec2 size;        // image width, height (px)
uniform float splat_k;     // SPLAT_SCALE * focal length in px
uniform int max_splat;
uniform vec3 eye;          // camera position (m)
uniform int has_normal;    // 0: no normals stored, splats face the viewer
uniform float min_cos;     // FOOTPRINT_MIN_COS: floor of |cos v|

#include "points_splat.glsl"

// Project point i; false when it lies outside the view. p0: top-left pixel
// of the splat (row 0 = top of the image), s: side, d: view depth (m), px:
// the point's position in pixels.
bool project(uint i, out ivec2 p0, out int s, out float d, out vec2 px) {
    uvec4 pk = points[i];
    vec3 pos = uintBitsToFloat(pk.xyz);
    vec4 clip = view_proj * vec4(pos, 1.0);
    d = clip.w;  // perspective: w = distance along the view axis
    if (clip.z < -clip.w || clip.z > clip.w || d <= 0.0) return false;
    vec2 ndc = clip.xy / d;
    px = vec2((ndc.x * 0.5 + 0.5) * float(size.x), (0.5 - ndc.y * 0.5) * float(size.y));
    s = splat_side(pos, pk.w, d);
    p0 = ivec2(floor(px - 0.5 * float(s) + 0.5));  // s = 1: the pixel holding the point
    if (p0.x >= size.x || p0.y >= size.y || p0.x + s <= 0 || p0.y + s <= 0) return false;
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
