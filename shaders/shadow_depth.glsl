// Depth-only pass of one shadow-map tile (paper §3.1: one shadow map per sky
// element; §3.2: one per region, fitted to its receivers). The caller sets the
// viewport to the tile's rectangle in the depth atlas and draws only the
// triangle buckets that meet the tile's light-space box.
// u_light maps scene positions (metres, relative to the scene origin) to the
// tile's orthographic clip space: x, y across the light, NDC z = -1 at the
// scene's top towards the light and +1 at the receivers' far side.
// Faces are not culled: a one-sided wall must cast a shadow both ways.
#if defined VERTEX_SHADER
in vec3 in_pos;
uniform mat4 u_light;
void main() { gl_Position = u_light * vec4(in_pos, 1.0); }
#endif
#if defined FRAGMENT_SHADER
void main() { }
#endif
