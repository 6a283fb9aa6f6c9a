// RGB9E5 shared-exponent colour (the point renderer's 4-byte linear colour,
// paper §4.3 playback; encoder: skypoint.gl.points.rgb9e5): three 9-bit
// mantissas and a 5-bit exponent biased by 15, value = m * 2^(e - 15 - 9).
vec3 decode_rgb9e5(uint c) {
    vec3 m = vec3(uvec3(c, c >> 9u, c >> 18u) & 511u);
    // 2^(e - 24) built from its float bits (exponent field e - 24 + 127), not exp2
    return m * uintBitsToFloat(((c >> 27u) + 103u) << 23u);
}
