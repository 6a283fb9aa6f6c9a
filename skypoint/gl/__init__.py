"""The GL tier: every moderngl import of skypoint. Contexts (context, window),
shader programs (programs), the acquisition's ID buffer (id_buffer), shadow
maps and the gpu visibility backend (shadow_maps, gpu_visibility), the point
renderers (point_renderers) and the test mesh's ID buffer (mesh_ids)."""
