"""Shared geometry, one home each: Morton order (morton), frustum culling of
boxes (frustum), surfels (surfels), exact ray-triangle intersection
(intersect). numpy and numba only, no GL."""
