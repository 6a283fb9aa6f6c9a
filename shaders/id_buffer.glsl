// ID buffer (paper §4.1, point acquisition): every triangle is drawn with its
// own ID, triangle index + 1, into an R32UI colour target with depth, so that
// after read-back each pixel names the triangle it sees (0 = nothing). The
// exact surface point is then found on the CPU by intersecting the pixel's
// view ray with that triangle (skypoint/geometry/intersect.py).
#if defined VERTEX_SHADER
in vec3 in_pos;          // world position relative to `origin` (float32)
uniform mat4 mvp;        // projection * view * translate(origin)
void main() { gl_Position = mvp * vec4(in_pos, 1.0); }
#endif

#if defined FRAGMENT_SHADER
// gl_PrimitiveID counts the triangles of this draw call from 0; `first_id`
// is the index of the draw's first triangle, so IDs stay global.
uniform uint first_id;
out uint frag_id;
void main() { frag_id = uint(gl_PrimitiveID) + first_id + 1u; }
#endif
