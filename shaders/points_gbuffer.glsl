// Triangle-ID and position buffer of a mesh (paper §4.3, point acquisition:
// "render every triangle with its own ID colour, read back"). Used to make
// synthetic point sets and the ID-buffer reference of the point renderer's
// tests and benchmark. Attachment 0: world position (m) and view depth;
// attachment 1: triangle index + 1 (0 = no geometry).
#if defined VERTEX_SHADER
in vec3 in_pos;
uniform mat4 view_proj;
out vec3 v_world;
void main() {
    v_world = in_pos;
    gl_Position = view_proj * vec4(in_pos, 1.0);
}
#endif
#if defined FRAGMENT_SHADER
in vec3 v_world;
layout(location = 0) out vec4 world;
layout(location = 1) out uint tri;
void main() {
    world = vec4(v_world, 1.0 / gl_FragCoord.w);
    tri = uint(gl_PrimitiveID) + 1u;
}
#endif
