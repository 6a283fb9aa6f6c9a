// Sky behind the points (DESIGN.md: pixels without geometry show the sky's own
// luminance towards them). Included by the resolve and the GL_POINTS programs.
// The sky is a cube map resampled once from the lat-long sky map
// (skypoint.gl.points.sky_cube): a pixel's ray direction needs neither
// normalising nor atan/acos, both slow on llvmpipe; linear filter.
uniform samplerCube sky_cube;  // linear RGB cd/m^2, world directions (z up)
uniform mat3 ray_basis;        // rows: right*tan*aspect, up*tan, forward

const float PI = 3.14159265358979;

// Display-linear sky colour of pixel (col, row), row 0 = top.
vec3 sky_at(ivec2 pix, ivec2 size, float exposure) {
    vec2 ndc = vec2((float(pix.x) + 0.5) / float(size.x) * 2.0 - 1.0, 1.0 - (float(pix.y) + 0.5) / float(size.y) * 2.0);
    return texture(sky_cube, ndc.x * ray_basis[0] + ndc.y * ray_basis[1] + ray_basis[2]).rgb * exposure;
}

// sRGB encoding (IEC 61966-2-1) of display-linear colour, clamped to [0, 1],
// without pow: above the linear toe, 1.055 c^(1/2.4) - 0.055 is fitted by
// c^(1/2), c^(1/4), c^(1/8) and c (three square roots, cheap on any SIMD
// unit; pow is a log2 and an exp2 per channel), within 0.012/255 of it, so
// 8-bit values agree with common.glsl's linear_to_srgb but for rare ties.
vec3 fast_srgb(vec3 c) {
    c = clamp(c, 0.0, 1.0);
    vec3 s1 = sqrt(c), s2 = sqrt(s1), s3 = sqrt(s2);
    vec3 hi = 0.6423819242 * s1 + 0.7120918456 * s2 - 0.3368622549 * s3 - 0.0175683630 * c;
    return mix(12.92 * c, hi, step(0.0031308, c));
}

// The frame's outputs. DISPLAY: sRGB for a window or a screenshot. Otherwise
// linear cd/m^2 + lux (attachment 0) and (coverage, view depth m) (attachment
// 1; coverage 1 a point, 0.5 a filled crack, 0 sky with depth 0).
// (points_resolve.glsl's fill pass stores the same values as images.)
#if defined FRAGMENT_SHADER
#if defined DISPLAY
layout(location = 0) out vec4 frag;
void emit(vec4 v, float cover, float depth, float exposure) { frag = vec4(fast_srgb(v.rgb), 1.0); }
#else
layout(location = 0) out vec4 frag;
layout(location = 1) out vec2 coverage;
void emit(vec4 v, float cover, float depth, float exposure) {
    frag = vec4(v.rgb / exposure, v.a * PI / exposure);
    coverage = vec2(cover, depth);
}
#endif
#endif
