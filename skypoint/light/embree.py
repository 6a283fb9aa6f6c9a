"""Occlusion rays through Embree 4's C API, 16 rays to a packet.

A chunk's sky rays come in runs of ~16 with one direction from neighbouring
points (element-major order, skypoint/light/raycast.py): what Embree's
packet traversal (rtcOccluded16) is for. The sky rays are built inside the
packet loop itself (element_visibility: no ray buffer). The library is the
one the embreex wheel ships; only its C functions are used, called through
ctypes from compiled loops (numba, cached on disk). Without it, or with
SKYPOINT_RAY_ENGINE=open3d, the ray caster uses open3d. See docs/visibility.md.

Embree 4 structures used (rtcore_ray.h): RTCRay16 is structure-of-arrays,
12 rows of 16 (org x y z, tnear, dir x y z, time, tfar, mask, id, flags),
64-byte aligned; an occluded ray comes back with tfar = -inf.
"""
from __future__ import annotations

import ctypes
import glob
import os

import numpy as np

from skypoint import defaults
from skypoint.jit import numba
from skypoint.light.ray_kernels import RayGeometry, element_direction

RTC_GEOMETRY_TYPE_TRIANGLE = 0
RTC_BUFFER_TYPE_INDEX, RTC_BUFFER_TYPE_VERTEX = 0, 1
RTC_FORMAT_UINT3, RTC_FORMAT_FLOAT3 = 0x5003, 0x9003
#: Embree's BVH build qualities. "high" is for many queries (a colouring's
#: hundreds of millions of rays): a slower build, faster traversal; "medium"
#: (Embree's default) builds quicker, which pays where a few million rays
#: follow (a still image).
RTC_BUILD_QUALITY_MEDIUM, RTC_BUILD_QUALITY_HIGH = 1, 2
BUILD_QUALITIES = {"medium": RTC_BUILD_QUALITY_MEDIUM, "high": RTC_BUILD_QUALITY_HIGH}
PACKET = 16
#: The rows of an RTCRay16 (rtcore_ray.h), each PACKET lanes: field f of lane j
#: is pk[f * PACKET + j] (the integer rows through pk.view(np.uint32)).
ORG_X, ORG_Y, ORG_Z, TNEAR, DIR_X, DIR_Y, DIR_Z, TIME, TFAR, MASK, ID, FLAGS = range(12)


def find_library() -> str | None:
    """Path of libembree4 from the embreex wheel, or None."""
    try:
        import embreex
    except ImportError:
        return None
    root = os.path.dirname(os.path.dirname(embreex.__file__))
    for pattern in ("embreex.libs/libembree4*.so*", "embreex/.dylibs/libembree4*.dylib", "embreex/libembree4*"):
        found = sorted(glob.glob(os.path.join(root, pattern)))
        if found:
            return found[0]
    return None


def _bind(lib: ctypes.CDLL) -> None:
    p = ctypes.c_void_p
    lib.rtcNewDevice.restype, lib.rtcNewDevice.argtypes = p, [ctypes.c_char_p]
    lib.rtcNewScene.restype, lib.rtcNewScene.argtypes = p, [p]
    lib.rtcNewGeometry.restype, lib.rtcNewGeometry.argtypes = p, [p, ctypes.c_int]
    lib.rtcSetSharedGeometryBuffer.argtypes = [p, ctypes.c_int, ctypes.c_uint, ctypes.c_int, p, ctypes.c_size_t,
                                               ctypes.c_size_t, ctypes.c_size_t]
    lib.rtcAttachGeometry.restype, lib.rtcAttachGeometry.argtypes = ctypes.c_uint, [p, p]
    for name in ("rtcCommitGeometry", "rtcReleaseGeometry", "rtcCommitScene", "rtcReleaseScene", "rtcReleaseDevice"):
        getattr(lib, name).argtypes = [p]
    lib.rtcSetSceneBuildQuality.argtypes = [p, ctypes.c_int]
    lib.rtcGetDeviceError.restype, lib.rtcGetDeviceError.argtypes = ctypes.c_int, [p]


@numba.njit(cache=True, inline="always")
def coprime_stride(n, primes):
    """The first of `primes` that does not divide n (so t -> t * stride % n
    visits 0..n-1 once each, scrambled), else 1: the task order of the
    parallel loops, so that both threads get cheap and costly tasks alike."""
    for c in primes:
        if n % c != 0:
            return c
    return 1


@numba.njit(cache=True)
def new_packet():
    """An RTCRay16 (12 rows of PACKET float32, viewed as uint32 where Embree
    wants integers) and its valid mask, both 64-byte aligned."""
    buf = np.empty(12 * PACKET + 16, np.float32)
    pk = buf[((64 - buf.ctypes.data % 64) % 64) // 4:][:12 * PACKET]
    vbuf = np.empty(2 * PACKET, np.int32)
    valid = vbuf[((64 - vbuf.ctypes.data % 64) % 64) // 4:][:PACKET]
    return pk, valid


@numba.njit(cache=True, inline="always")
def set_ray(pk, j, ox, oy, oz, dx, dy, dz):
    """Put a ray (origin, unit direction) in lane j of packet pk."""
    pk[ORG_X * PACKET + j], pk[ORG_Y * PACKET + j], pk[ORG_Z * PACKET + j] = ox, oy, oz
    pk[DIR_X * PACKET + j], pk[DIR_Y * PACKET + j], pk[DIR_Z * PACKET + j] = dx, dy, dz


@numba.njit(cache=True, inline="always")
def lane_visible(pk, j):
    """After trace_packet: whether lane j's ray reached the sky (Embree sets an occluded ray's tfar to -inf)."""
    return pk[TFAR * PACKET + j] >= np.float32(0.0)


@numba.njit(cache=True)
def trace_packet(occluded16, scene, pk, valid, k):
    """Trace a packet whose first k lanes hold origin and direction (set_ray);
    the rest are masked off. Afterwards lane_visible(pk, j) tells each lane's answer."""
    ints = pk.view(np.uint32)
    for j in range(PACKET):
        valid[j] = -1 if j < k else 0
        if j >= k:                                # a harmless ray in an invalid lane
            set_ray(pk, j, np.float32(0.0), np.float32(0.0), np.float32(0.0),
                    np.float32(0.0), np.float32(0.0), np.float32(1.0))
        pk[TNEAR * PACKET + j] = np.float32(0.0)
        pk[TIME * PACKET + j] = np.float32(0.0)
        pk[TFAR * PACKET + j] = np.float32(np.inf)
        ints[MASK * PACKET + j] = np.uint32(0xFFFFFFFF)
        ints[ID * PACKET + j] = np.uint32(j)
        ints[FLAGS * PACKET + j] = np.uint32(0)
    occluded16(valid.ctypes.data, scene, pk.ctypes.data, 0)


@numba.njit(parallel=True, cache=True)
def _occluded_packets(occluded16, rays, out, scene, per_task):
    """rtcOccluded16 (a ctypes function, passed in so the compiled loop caches
    on disk) over rays (M, 6), tasks of per_task consecutive rays in parallel."""
    n = len(rays)
    for task in numba.prange((n + per_task - 1) // per_task):
        pk, valid = new_packet()                 # one packet per task, reused
        end = min(n, (task + 1) * per_task)
        for first in range(task * per_task, end, PACKET):
            k = min(PACKET, end - first)
            for j in range(k):
                i = first + j
                set_ray(pk, j, rays[i, 0], rays[i, 1], rays[i, 2], rays[i, 3], rays[i, 4], rays[i, 5])
            trace_packet(occluded16, scene, pk, valid, k)
            for j in range(k):
                out[first + j] = not lane_visible(pk, j)


class EmbreeScene:
    """One committed Embree scene of the triangles (vertices (V, 3), triangles (T, 3))."""

    def __init__(self, vertices: np.ndarray, triangles: np.ndarray, path: str | None = None,
                 quality: str = "high"):
        if quality not in BUILD_QUALITIES:
            raise ValueError(f"BVH quality must be one of {', '.join(BUILD_QUALITIES)}, got {quality!r}")
        path = path or find_library()
        if path is None:
            raise ImportError("libembree4 not found (pip install embreex)")
        self.lib = ctypes.CDLL(path)
        _bind(self.lib)
        lib = self.lib
        # shared buffers stay alive with this object; Embree reads the last
        # vertex with a 16-byte load, hence one float of padding
        self._v = np.zeros(len(vertices) * 3 + 1, np.float32)
        self._v[:-1] = np.asarray(vertices, np.float32).ravel()
        self._i = np.ascontiguousarray(triangles, np.uint32)
        self.device = lib.rtcNewDevice(None)
        self.scene = lib.rtcNewScene(self.device)
        lib.rtcSetSceneBuildQuality(self.scene, BUILD_QUALITIES[quality])
        geom = lib.rtcNewGeometry(self.device, RTC_GEOMETRY_TYPE_TRIANGLE)
        lib.rtcSetSharedGeometryBuffer(geom, RTC_BUFFER_TYPE_VERTEX, 0, RTC_FORMAT_FLOAT3, self._v.ctypes.data, 0, 12,
                                       len(vertices))
        lib.rtcSetSharedGeometryBuffer(geom, RTC_BUFFER_TYPE_INDEX, 0, RTC_FORMAT_UINT3, self._i.ctypes.data, 0, 12,
                                       len(self._i))
        lib.rtcCommitGeometry(geom)
        lib.rtcAttachGeometry(self.scene, geom)
        lib.rtcReleaseGeometry(geom)
        lib.rtcCommitScene(self.scene)
        err = lib.rtcGetDeviceError(self.device)
        if err:
            self.close()
            raise RuntimeError(f"Embree could not build the scene (RTCError {err})")
        u64 = ctypes.c_uint64
        self.occluded16 = ctypes.CFUNCTYPE(None, u64, u64, u64, u64)(
            ctypes.cast(lib.rtcOccluded16, ctypes.c_void_p).value)

    def occluded(self, rays: np.ndarray) -> np.ndarray:
        """(M,) bool: does each ray (M, 6) float32 [origin, unit direction] hit
        anything?"""
        out = np.empty(len(rays), np.bool_)
        if len(rays):
            # tasks of 64 packets: consecutive rays (one direction) stay in one task
            _occluded_packets(self.occluded16, np.ascontiguousarray(rays, np.float32), out, int(self.scene),
                              64 * PACKET)
        return out

    def element_visibility(self, et: np.ndarray, geometry: RayGeometry, count: np.ndarray) -> None:
        """Cast the ray of every nonzero et[r, p] (the rays ray_kernels.element_rays
        would write, without the buffer) and add 1 to count[r, p] (uint8) where
        it sees the sky."""
        _element_visibility(self.occluded16, int(self.scene), et, geometry, count)

    def close(self) -> None:
        """Release the scene and device (idempotent)."""
        if getattr(self, "scene", None):
            self.lib.rtcReleaseScene(self.scene)
            self.scene = None
        if getattr(self, "device", None):
            self.lib.rtcReleaseDevice(self.device)
            self.device = None

    def __del__(self) -> None:
        try:
            self.close()
        except Exception:
            pass


#: Points per task of the fused element loop (a compile-time global of the loop).
TASK_POINTS = defaults.RAYCAST.element_task_points


@numba.njit(parallel=True, cache=True)
def _element_visibility(occluded16, scene, et, geometry, count):
    rows, n = et.shape
    origins = geometry.origins
    blocks = (n + TASK_POINTS - 1) // TASK_POINTS
    tasks = rows * blocks
    stride = coprime_stride(tasks, (7919, 6151, 4093, 3079, 1543, 769, 389, 193, 97, 53))
    for t in numba.prange(tasks):
        task = (t * stride) % tasks
        r, blk = task // blocks, task % blocks
        pk, valid = new_packet()
        idx = np.empty(PACKET, np.int64)
        k = 0
        p = blk * TASK_POINTS
        end = min(n, p + TASK_POINTS)
        while p < end or k > 0:
            if p < end:
                e = et[r, p]
                if e != 0.0:
                    dx, dy, dz = element_direction(r, p, e, geometry)
                    set_ray(pk, k, origins[p, 0], origins[p, 1], origins[p, 2], dx, dy, dz)
                    idx[k] = p
                    k += 1
                p += 1
                if k < PACKET and p < end:
                    continue
            if k == 0:
                break
            trace_packet(occluded16, scene, pk, valid, k)
            for j in range(k):
                if lane_visible(pk, j):
                    count[r, idx[j]] += 1
            k = 0
