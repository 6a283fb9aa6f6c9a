"""The GL-free pieces of point rendering: the point cloud (cloud), a frame's
point selection (view), the sky cube (sky), the CPU rasteriser's compiled
kernels (cpu) and the tone map (tonemap). The GL renderers are skypoint.gl.points."""
