// Packed per-pixel key of the single-pass point rasteriser (paper §4.3
// playback; after Schuetz et al. 2021, fitted into 32 bits for GPUs without
// 64-bit atomics such as Mesa llvmpipe):
//
//   bits 31..20  12-bit logarithmic depth, 0 at the near plane, 4094 at far:
//                log2(depth) * depth_scale + depth_offset (a step is
//                log2(far / near) / 4094 in log2, ~0.17 % of the depth for
//                far / near = 1000: finer than DEPTH_TOL);
//   bits 19..0   the point's slot: its rank among the points drawn this
//                frame, handed out in blocks of 64 (block slot >> 6 holds
//                the first point; skypoint.gl.points.frame_blocks).
//
// The smallest key per pixel wins (kept complemented with atomicMax so a zero-
// cleared buffer is empty; q <= 4094 keeps ~key != 0). Before quantising, the
// depth is lengthened by at most DIST_BIAS (relative) with the distance dist
// (px) from the pixel centre to the point's projected centre: on one surface
// the point centred nearest the pixel wins (0.3 px off costs 0.3 %, more than
// one depth step), and a surface more than DIST_BIAS in front always wins --
// the two-pass key's "depth bucket, then distance" in one word.
// Needs uniforms depth_scale, depth_offset; define DIST_BIAS.
uniform float depth_scale;   // 4094 / log2(far / near)
uniform float depth_offset;  // -log2(near) * depth_scale

uint point_key(float d, float dist, uint slot) {
    float biased = d * (1.0 + DIST_BIAS * dist / (dist + 0.5));
    float q = clamp(log2(biased) * depth_scale + depth_offset, 0.0, 4094.0);
    return (uint(q) << 20u) | slot;
}

// Biased depth (m) at the centre of the step of stored (complemented) key k.
float key_depth(uint k) {
    return exp2((float((~k) >> 20u) + 0.5 - depth_offset) / depth_scale);
}
