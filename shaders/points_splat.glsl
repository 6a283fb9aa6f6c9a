// The footprint of one stored point on screen (paper §4.3 playback), shared
// by the compute rasteriser and the GL_POINTS fallback.
//
// With normals, a point is a surfel: the ellipse through the corners of the
// pixel that acquired it, on its tangent plane (semi-axes ru along axis u, rv
// along n x u) -- the rule the database's acquisition used to decide that a
// pixel was already covered (shaders/coverage.glsl), so on the path the
// surfels close every pixel that acquisition skipped. A pixel belongs to the
// splat when its centre ray meets the ellipse; the hit's depth is the depth.
// Without normals, a square of side splat_k * sqrt(footprint) / depth px.
// The frame's uniforms below are those of every pass that includes this.

#include "points_surfel.glsl"

uniform mat4 view_proj;
uniform ivec2 size;        // image width, height (px)
uniform float splat_k;     // defaults.POINTS.splat_scale * focal length in px
uniform float focal;       // focal length in px (h / (2 tan(fov_y / 2)))
uniform int max_half;      // defaults.POINTS.max_splat_px: largest reach from the centre (px)
uniform vec3 eye;          // camera position (m)
uniform mat3 ray_basis;    // rows: right*tan*aspect, up*tan, forward
uniform int has_normal;    // 0: no normals stored, squares facing the viewer
uniform float min_facing;  // defaults.ACQUIRE.cover_min_facing_cos

// Clip position, NDC and pixel position (top row 0) of point pos; false when
// it is outside the depth range or off screen by more than a splat's reach
// (x, y are not clipped, so splats centred just outside still reach in).
// clip.w is the distance along the view axis (perspective).
bool project_point(vec3 pos, out vec4 clip, out vec2 ndc, out vec2 px) {
    clip = view_proj * vec4(pos, 1.0);
    float d = clip.w;
    ndc = vec2(0.0);
    px = vec2(0.0);
    if (clip.z < -d || clip.z > d || d <= 0.0) return false;
    ndc = clip.xy / d;
    px = (ndc * vec2(0.5, -0.5) + 0.5) * vec2(size);
    return !(any(lessThan(px, vec2(-max_half))) || any(greaterThan(px, vec2(size + max_half))));
}

struct Surfel {
    vec3 p, n, u, v;   // centre (m), normal, unit axes
    vec2 inv_r;        // 1 / semi-axes (1/m)
};

// The surfel of the point at p with packed words w (points_surfel.glsl),
// grown by grow.
Surfel unpack_surfel(vec3 p, uvec4 w, float grow) {
    vec3 U, V;
    surfel_axes(w, grow, U, V);
    vec2 r = max(vec2(length(U), length(V)), vec2(1e-6));
    Surfel s;
    s.p = p;
    s.u = U / r.x;
    s.v = V / r.y;
    s.n = normalize(cross(U, V));
    s.inv_r = 1.0 / r;
    return s;
}

// Ray through the centre of pixel (col, row), row 0 = top, not normalised:
// its component along the view axis is 1, so a hit at eye + t*dir has depth t.
vec3 pixel_ray(ivec2 pix) {
    vec2 ndc = vec2((float(pix.x) + 0.5) / float(size.x) * 2.0 - 1.0, 1.0 - (float(pix.y) + 0.5) / float(size.y) * 2.0);
    return ndc.x * ray_basis[0] + ndc.y * ray_basis[1] + ray_basis[2];
}

// Where pixel pix's ray meets the surfel: false if outside the ellipse; d its
// depth (m), r2 its squared elliptic radius (0 centre, 1 rim).
bool surfel_hit(Surfel s, ivec2 pix, out float d, out float r2) {
    vec3 dir = pixel_ray(pix);
    float dn = dot(dir, s.n);
    if (abs(dn) < 1e-8) return false;
    d = dot(s.p - eye, s.n) / dn;
    vec3 q = eye + d * dir - s.p;
    vec2 e = vec2(dot(q, s.u), dot(q, s.v)) * s.inv_r;
    r2 = dot(e, e);
    return r2 <= 1.0 && d > 0.0;
}
