// Shadow-map lookup shared by the illuminance compute shader and the still
// renderer (paper §3.1: H(theta, phi) from a depth comparison).
// A tile is one orthographic shadow map inside the depth atlas.
struct ShadowTile {
    mat4 light;       // scene position -> tile clip space (see shadow_depth.glsl)
    vec4 vector;      // xyz: the element's illuminance vector v_i = L_i w_i d_i (lux); w: weight
    vec4 colour;      // rgb: element colour; w: texel size on the tile (m)
    ivec4 rect;       // atlas texel origin x, y and size w, h
    vec4 params;      // x: depth range (m); y: kind (0 sky, 1 sun); zw: unused
};

// 1.0 where the receiver at p (normal n, unit direction to the light d) sees
// the light in `tile`, else 0.0. Bias (defaults.SHADOW): the receiver is
// moved `normal_offset` texels times sin(incidence) along its normal (the
// depth error across a texel grows with sin; a receiver facing the light needs
// none, so ground under a high sky element is not lifted into more sky), and
// the depth test allows `slope` texels times tan(incidence) plus a constant
// more; both are in texels so a receiver more than ~2 texels behind a thin
// wall stays in its shadow.
float shadow_visible(sampler2D atlas, ShadowTile tile, vec3 p, vec3 n, vec3 d,
                     float normal_offset, float slope, float constant_bias) {
    float texel = tile.colour.w;
    float cos_i = clamp(dot(n, d), 0.0, 1.0);
    float sin_i = sqrt(max(1.0 - cos_i * cos_i, 0.0));
    vec3 q = p + n * (normal_offset * texel * sin_i);
    vec4 c = tile.light * vec4(q, 1.0);
    vec2 uv = c.xy * 0.5 + 0.5;
    if (any(lessThan(uv, vec2(0.0))) || any(greaterThanEqual(uv, vec2(1.0)))) return 1.0;
    ivec2 t = tile.rect.xy + ivec2(uv * vec2(tile.rect.zw));
    float stored = texelFetch(atlas, t, 0).r;
    float tan_i = min(sin_i / max(cos_i, 1e-3), 10.0);
    float bias = (slope * texel * tan_i + constant_bias) / tile.params.x;
    float depth = c.z * 0.5 + 0.5;
    return depth - bias <= stored ? 1.0 : 0.0;
}
