// Splat side in pixels of one stored point (paper §4.3 playback), shared by
// the compute rasteriser and the GL_POINTS fallback: the side of the square
// whose area is the point's footprint projected on screen,
// round(splat_k * sqrt(footprint * max(|cos v|, min_cos)) / depth), in [1, max_splat].
// Needs uniforms splat_k, max_splat, eye, has_normal, min_cos.
vec3 decode_octahedral8(uint word) {
    vec2 f = unpackSnorm4x8(word).zw;    // bytes 2 and 3 of the word
    vec3 v = vec3(f, 1.0 - abs(f.x) - abs(f.y));
    float t = max(-v.z, 0.0);
    v.x -= v.x >= 0.0 ? t : -t;
    v.y -= v.y >= 0.0 ? t : -t;
    return normalize(v);
}

int splat_side(vec3 pos, uint word, float depth) {
    float side = unpackHalf2x16(word).x;  // sqrt(footprint), m
    if (has_normal != 0) {
        float c = abs(dot(decode_octahedral8(word), normalize(eye - pos)));
        side *= sqrt(max(c, min_cos));
    }
    return clamp(int(splat_k * side / max(depth, 1e-6) + 0.5), 1, max_splat);
}
