"""The GL-free pieces of point rendering: the point cloud (cloud), a frame's
point selection (view), the sky map (sky), the renderers' packing and sky
cube (pack), the CPU rasteriser's compiled kernels (cpu and its cpu_* parts)
and the tone map (tonemap). The GL renderers are skypoint.gl.point_renderers."""
