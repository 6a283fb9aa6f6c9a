// Sky behind the points (DESIGN.md: pixels without geometry show the sky's own
// luminance towards them). Included by the resolve and the GL_POINTS programs.
// The sky is a latitude-longitude map: u = azimuth / 2pi (clockwise from
// north, +y), v = zenith angle / pi; linear filter, repeat in u only.
uniform sampler2D sky_map;   // linear RGB cd/m^2
uniform mat3 ray_basis;      // rows: right*tan*aspect, up*tan, forward

const float PI = 3.14159265358979;

// Display-linear sky colour of pixel (col, row), row 0 = top.
vec3 sky_at(ivec2 pix, ivec2 size, float exposure) {
    vec2 ndc = vec2((float(pix.x) + 0.5) / float(size.x) * 2.0 - 1.0, 1.0 - (float(pix.y) + 0.5) / float(size.y) * 2.0);
    vec3 d = normalize(ndc.x * ray_basis[0] + ndc.y * ray_basis[1] + ray_basis[2]);
    float az = atan(d.x, d.y);  // atan2(x, y): clockwise from north
    vec2 uv = vec2(fract(az / (2.0 * PI)), acos(clamp(d.z, -1.0, 1.0)) / PI);
    return texture(sky_map, uv).rgb * exposure;
}

// The frame's outputs. DISPLAY: sRGB for a window or a screenshot. Otherwise
// linear cd/m^2 + lux (attachment 0) and (coverage, view depth m) (attachment
// 1; coverage 1 a point, 0.5 a filled crack, 0 sky with depth 0).
#if defined DISPLAY
layout(location = 0) out vec4 frag;
void emit(vec4 v, float cover, float depth, float exposure) { frag = vec4(linear_to_srgb(v.rgb), 1.0); }
#else
layout(location = 0) out vec4 frag;
layout(location = 1) out vec2 coverage;
void emit(vec4 v, float cover, float depth, float exposure) {
    frag = vec4(v.rgb / exposure, v.a * PI / exposure);
    coverage = vec2(cover, depth);
}
#endif
