// Coverage of the stored points (paper §4.1: "points already in the database
// are drawn in a special colour; such pixels acquire nothing"). One invocation
// per stored point. Each point stands for the surface patch its pixel covered
// when it was acquired: a d*sqrt(omega) square seen head-on, stretched by
// 1/cos(theta) on the surface along the acquisition ray. We draw it as the
// ellipse through that rectangle's corners, on the point's tangent plane
// (a surfel), so that neighbouring points tile the surface without gaps as the
// camera approaches. A pixel is covered (its ID cleared to 0) when its view
// ray meets the surfel at the depth of the mesh seen there: a point hidden
// behind a wall never blocks the wall's new surface.
// The numpy twin of this rule is skypoint/testing/coverage.py.
// Work: one work group per block of <= 256 stored points (skypoint/geometry/frustum.py,
// BLOCK_POINTS) whose bounds the CPU found able to reach the image; the
// dispatch lists only those, so out-of-view points cost nothing.
#if defined COMPUTE_SHADER
layout(local_size_x = 256) in;                 // = blocks.BLOCK_POINTS

// 6 floats per point: x, y, z (m), the octahedral normal's two snorm16 as
// float bits, footprint (m^2), and the frame that acquired it as uint bits.
layout(std430, binding = 0) readonly buffer Points { float points[]; };
layout(std430, binding = 1) readonly buffer Eyes { vec4 eyes[]; };   // eye of every frame
layout(std430, binding = 2) readonly buffer Blocks { uvec2 blocks[]; };  // (first point, count)
layout(std430, binding = 3) readonly buffer Visible { uint visible[]; };  // this frame's blocks
layout(r32ui, binding = 0) uniform writeonly uimage2D id_image;
uniform sampler2D depth_tex;     // this frame's mesh depth, window depth [0, 1]

uniform mat4 mvp;                // projection * view
uniform vec3 eye, right, up, forward;
uniform vec2 half_extent;        // (tan(fov_y/2) * aspect, tan(fov_y/2))
uniform uint first_visible;      // offset of this dispatch in `visible` (<= 65535 groups each)
uniform ivec2 size;              // (w, h)
uniform float near_plane;
uniform float far_plane;
uniform float depth_rel;         // defaults.ACQUIRE.cover_depth_rel
uniform float pixel_angle;       // angular size of one pixel at the centre (rad)
uniform float min_facing;        // defaults.ACQUIRE.cover_min_facing_cos
uniform float min_cos;           // defaults.ACQUIRE.footprint_min_cos
uniform int max_radius;          // defaults.ACQUIRE.cover_max_splat_px
uniform float max_elongation;    // defaults.ACQUIRE.surfel_max_elongation: ru <= max_elongation * rv

vec3 decode_octahedral(uint bits) {
    vec2 f = unpackSnorm2x16(bits);           // (x, y) = first, second int16
    vec3 v = vec3(f, 1.0 - abs(f.x) - abs(f.y));
    float t = max(-v.z, 0.0);
    v.x -= v.x >= 0.0 ? t : -t;
    v.y -= v.y >= 0.0 ? t : -t;
    return normalize(v);
}

float mesh_depth(ivec2 px) {                   // eye depth (m) of the mesh at px
    float z_ndc = 2.0 * texelFetch(depth_tex, px, 0).r - 1.0;
    return 2.0 * near_plane * far_plane / (far_plane + near_plane - z_ndc * (far_plane - near_plane));
}

void main() {
    uvec2 blk = blocks[visible[gl_WorkGroupID.x + first_visible]];
    if (gl_LocalInvocationID.x >= blk.y) return;
    uint i = blk.x + gl_LocalInvocationID.x;
    uint b = 6u * i;
    vec3 p = vec3(points[b], points[b + 1u], points[b + 2u]);
    vec4 clip = mvp * vec4(p, 1.0);
    if (clip.w <= near_plane) return;                 // clip.w = eye depth along the axis
    // cheap frustum test first: most stored points are out of view
    vec2 margin = vec2(1.0) + 2.0 * float(max_radius + 1) / vec2(size);
    if (any(greaterThan(abs(clip.xy), margin * clip.w))) return;
    vec3 n = decode_octahedral(floatBitsToUint(points[b + 3u]));
    vec3 to_eye = eye - p;
    float dist = length(to_eye);
    if (dot(n, to_eye) < min_facing * dist) return;   // the back of a wall covers nothing
    float area = points[b + 4u];
    vec3 e0 = eyes[floatBitsToUint(points[b + 5u])].xyz;

    // The acquisition pixel on the surface: side a across the acquisition ray,
    // a / cos0 along its projection u onto the tangent plane.
    vec3 ray0 = normalize(p - e0);
    float cos0 = max(abs(dot(ray0, n)), min_cos);
    float a = sqrt(area * cos0);
    vec3 u = ray0 - dot(ray0, n) * n;
    u = dot(u, u) > 1e-12 ? normalize(u) : normalize(cross(n, abs(n.z) < 0.9 ? vec3(0, 0, 1) : vec3(1, 0, 0)));
    vec3 v = cross(n, u);
    // Ellipse through the rectangle's corners: semi-axes sqrt(2) * half
    // sides, the long one capped (a grazing point would smear along the
    // surface; the strip beyond is left to later frames' points).
    float ru = 0.70710678 * a * min(1.0 / cos0, max_elongation), rv = 0.70710678 * a;

    // Pixels whose centres can fall inside: within the long semi-axis R (in
    // pixels at this distance; off-axis pixels are smaller by cos(alpha) =
    // clip.w / dist) of the projected centre, 10 % margin for perspective.
    float R = min(1.1 * ru * dist / (clip.w * clip.w * pixel_angle), float(max_radius));
    vec2 centre = (clip.xy / clip.w * 0.5 + 0.5) * vec2(size);
    ivec2 lo = max(ivec2(ceil(centre - R - 0.5)), ivec2(0));
    ivec2 hi = min(ivec2(floor(centre + R - 0.5)), size - 1);
    // Tighter: the ellipse lies in the rectangle p +- ru u +- rv v, and a
    // pixel it covers has its centre inside the rectangle's projection, so
    // only pixels in the bounding box of the projected corners can pass (a
    // grazing surfel is long in u but thin on screen; R is its long side).
    // Needs all corners in front of the eye; 0.01 px of slack for rounding.
    vec2 bmin = vec2(1e30), bmax = vec2(-1e30);
    bool front = true;
    for (int c = 0; c < 4; ++c) {
        vec3 q = p + ((c & 1) == 0 ? ru : -ru) * u + ((c & 2) == 0 ? rv : -rv) * v;
        vec4 qc = mvp * vec4(q, 1.0);
        front = front && qc.w > 0.5 * near_plane;
        vec2 s = (qc.xy / qc.w * 0.5 + 0.5) * vec2(size);
        bmin = min(bmin, s);
        bmax = max(bmax, s);
    }
    if (front) {
        lo = max(lo, ivec2(ceil(bmin - 0.51)));
        hi = min(hi, ivec2(floor(bmax - 0.49)));
    }
    float pn = dot(n, p - eye);
    for (int y = lo.y; y <= hi.y; ++y) {
        for (int x = lo.x; x <= hi.x; ++x) {
            // ray through the pixel centre, with unit component along forward
            vec2 ndc = (vec2(x, y) + 0.5) / vec2(size) * 2.0 - 1.0;
            vec3 dir = forward + ndc.x * half_extent.x * right + ndc.y * half_extent.y * up;
            float dn = dot(n, dir);
            if (abs(dn) < 1e-8) continue;
            float s = pn / dn;                          // eye depth of the surfel hit
            if (s <= near_plane) continue;
            vec3 off = eye + s * dir - p;
            float cu = dot(off, u) / ru, cv = dot(off, v) / rv;
            if (cu * cu + cv * cv > 1.0) continue;
            float zm = mesh_depth(ivec2(x, y));
            if (zm >= far_plane * 0.999999) continue;   // no mesh in this pixel
            if (abs(s - zm) <= depth_rel * zm) imageStore(id_image, ivec2(x, y), uvec4(0u));
        }
    }
}
#endif
