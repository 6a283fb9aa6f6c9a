// A stored point's surfel as the point renderer packs it (paper §4.3
// playback; skypoint.gl.points.pack_points): its semi-axis vectors (m)
// U = ru u (major) and V = rv v (v = n x u, so n = U x V / |U x V|) as six
// half floats in words 0..2 (U.xy | U.z V.x | V.yz). Vectors rather than an
// octahedral normal, an axis and two radii: the hot pass then needs no
// decoding, normalising or division to project the ellipse, and the normal
// (U x V) is good to ~0.05 degrees, not ~1.
// Without normals word 0's low half is sqrt(footprint) (m) and the rest 0.

// U and V scaled by grow (the point LOD's growth; 1 for none).
void surfel_axes(uvec4 w, float grow, out vec3 U, out vec3 V) {
    vec2 a = unpackHalf2x16(w.x), b = unpackHalf2x16(w.y), c = unpackHalf2x16(w.z);
    U = vec3(a, b.x) * grow;
    V = vec3(b.y, c) * grow;
}
