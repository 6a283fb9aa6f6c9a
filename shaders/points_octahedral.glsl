// Octahedral unit vectors in two snorm8 (paper §4.3 playback: the point
// renderer's packed normals and surfel axes; skypoint.render.points.octahedral8).
vec3 decode_octahedral8(vec2 f) {
    vec3 v = vec3(f, 1.0 - abs(f.x) - abs(f.y));
    float t = max(-v.z, 0.0);
    v.x -= v.x >= 0.0 ? t : -t;
    v.y -= v.y >= 0.0 ? t : -t;
    return normalize(v);
}

