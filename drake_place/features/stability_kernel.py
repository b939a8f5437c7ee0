"""The compiled per-candidate kernel of the stability features (`stability_features.py`).

`CandidateFeatures` computes the features of many candidates of one object rotation on one
bucketed base: for each candidate it walks the base buckets under its footprint (the supporting
contacts), then those under the union of its caging space, histogram cylinder and
relative-height cylinder (everything else), in one pass each, without the intermediate arrays
a vectorised version needs. The definitions are those of `stability_features.py` (and of the
naive reference); every floating-point expression is written in the same order as there, so the
two agree to rounding. Compiled with numba (cached on disk after the first call).

All lengths are in metres and relative to the candidate's centroid of O', in the axes of its
placement frame F.
"""

from __future__ import annotations

import math

import numpy as np
from numba import config, njit, prange

# OpenMP first: numba's default order tries TBB first, which warns when the installed TBB is too
# old, and its fallback (workqueue) is not safe to call from several threads at once.
config.THREADING_LAYER_PRIORITY = ["omp", "tbb", "workqueue"]

# Indices into the kernel's float parameters.
F_CONTACT_FRACTION = 0
F_TIE_TOLERANCE = 1
F_SUPPORT_TOLERANCE = 2
F_LEVEL_TOLERANCE = 3
F_NO_SUPPORT_FALLING = 4
F_CAGING_SCALE = 5
F_RATIO_CAP = 6
F_COLUMN_SIZE = 7
F_HULL_AREA = 8
F_RHO_MAX = 9
F_FIELD_STEP = 10
F_HISTOGRAM_RADIUS = 11  # Padded, for gathering.
F_GATHER_PAD = 12
F_BUCKET_SIZE = 13
NUM_FLOAT_PARAMS = 14

# Indices into the kernel's integer parameters.
I_ZONE_FEATURES = 0
I_HEIGHT_N_R = 1
I_HEIGHT_N_THETA = 2
I_HIST_N_RHO = 3
I_HIST_N_Z = 4
I_HIST_RATIO = 5
I_COLUMNS_X = 6
I_COLUMNS_Y = 7
I_BUCKETS_X = 8
I_BUCKETS_Y = 9
NUM_INT_PARAMS = 10


@njit(cache=True, error_model="numpy")
def _Clip(value: int, lo: int, hi: int) -> int:
    return min(max(value, lo), hi)


@njit(cache=True, error_model="numpy")
def _BucketRange(lo_m: float, hi_m: float, origin_m: float, size_m: float, n: int):
    """The buckets [first, last] (clipped to the grid) along one axis that hold [lo, hi]."""
    first = math.floor((lo_m - origin_m) / size_m)
    last = math.floor((hi_m - origin_m) / size_m)
    return _Clip(first, 0, n - 1), _Clip(last, 0, n - 1)


@njit(cache=True, error_model="numpy")
def _OctagonFilter(px: np.ndarray, py: np.ndarray):
    """The points (px, py) that are not strictly inside the octagon of their extreme points in
    the 8 directions of 45 degrees (Akl-Toussaint): a superset of the convex hull's vertices."""
    n = len(px)
    extreme = np.zeros(8, dtype=np.int64)
    best = np.full(8, -np.inf)
    for i in range(n):
        x, y = px[i], py[i]
        projections = (x, x + y, y, y - x, -x, -x - y, -y, x - y)  # Counter-clockwise.
        for d in range(8):
            if projections[d] > best[d]:
                best[d], extreme[d] = projections[d], i
    keep = np.empty(n, dtype=np.bool_)
    for i in range(n):
        inside = True
        for d in range(8):
            a, b = extreme[d], extreme[(d + 1) % 8]
            ex, ey = px[b] - px[a], py[b] - py[a]
            if ex == 0 and ey == 0:
                continue
            if ex * (py[i] - py[a]) - ey * (px[i] - px[a]) <= 1e-15:
                inside = False
                break
        keep[i] = not inside
    for d in range(8):  # Its vertices stay (a lone point too).
        keep[extreme[d]] = True
    count = 0
    for i in range(n):
        count += keep[i]
    qx, qy = np.empty(count), np.empty(count)
    k = 0
    for i in range(n):
        if keep[i]:
            qx[k], qy[k] = px[i], py[i]
            k += 1
    return qx, qy


@njit(cache=True, error_model="numpy")
def _HullDistanceArea(px: np.ndarray, py: np.ndarray):
    """Signed distance of the origin to, and area of, the 2D convex hull of points (px, py)
    (n >= 1): the distance to the nearest edge inside, minus the distance to the hull outside;
    collinear or coincident points give their extreme points (area 0). Andrew's monotone
    chain, collinear points dropped."""
    px, py = _OctagonFilter(px, py)
    n = len(px)
    order_y = np.argsort(py, kind="mergesort")
    order = order_y[np.argsort(px[order_y], kind="mergesort")]
    hx = np.empty(2 * n + 1)
    hy = np.empty(2 * n + 1)
    k = 0
    for sweep in range(2):
        start = k
        for t in range(n):
            i = order[t] if sweep == 0 else order[n - 1 - t]
            while k >= start + 2:
                cross = (hx[k - 1] - hx[k - 2]) * (py[i] - hy[k - 2]) - (hy[k - 1] - hy[k - 2]) * (
                    px[i] - hx[k - 2]
                )
                if cross > 0:
                    break
                k -= 1
            hx[k] = px[i]
            hy[k] = py[i]
            k += 1
        k -= 1  # The sweep's last point starts the next one.
    h = max(k, 1)
    if h < 3:  # Collinear or one point: the segment between the extremes, both ways.
        hx[0], hy[0] = px[order[0]], py[order[0]]
        hx[1], hy[1] = px[order[n - 1]], py[order[n - 1]]
        h = 2
    twice_area = 0.0
    nearest_inward = np.inf
    outside = np.inf
    for a in range(h):
        b = a + 1 if a + 1 < h else 0
        vx, vy = hx[a], hy[a]
        ex, ey = hx[b] - vx, hy[b] - vy
        twice_area += vx * hy[b] - vy * hx[b]
        length_sq = ex * ex + ey * ey
        if length_sq > 0:
            nearest_inward = min(nearest_inward, (vx * ey - vy * ex) / math.sqrt(length_sq))
        t = -(vx * ex + vy * ey) / max(length_sq, 1e-300)
        t = min(max(t, 0.0), 1.0)
        qx, qy = vx + t * ex, vy + t * ey
        outside = min(outside, math.sqrt(qx * qx + qy * qy))
    area = 0.5 * twice_area if h >= 3 else 0.0
    if area > 0 and nearest_inward >= 0:
        return nearest_inward, area
    return -outside, max(area, 0.0)


@njit(cache=True, error_model="numpy")
def _Bilinear(field: np.ndarray, origin: np.ndarray, step: float, x: float, y: float) -> float:
    nx, ny = field.shape
    u = (x - origin[0]) / step
    v = (y - origin[1]) / step
    i = _Clip(math.floor(u), 0, nx - 2)
    j = _Clip(math.floor(v), 0, ny - 2)
    fu, fv = u - i, v - j
    bottom = field[i, j] * (1 - fu) + field[i + 1, j] * fu
    top = field[i, j + 1] * (1 - fu) + field[i + 1, j + 1] * fu
    return bottom * (1 - fv) + top * fv


@njit(cache=True, error_model="numpy")
def _Contacts(
    c: np.ndarray,
    bx: np.ndarray,
    by: np.ndarray,
    bz: np.ndarray,
    b_index: np.ndarray,
    starts: np.ndarray,
    b_origin: np.ndarray,
    lo: np.ndarray,
    bottom_flat: np.ndarray,
    footprint: np.ndarray,
    fp: np.ndarray,
    ip: np.ndarray,
    out: np.ndarray,
):
    """Writes the 10 contact features to out[:10]; returns the lowest contact (x, y, z) and
    the highest contact's z (the object's bottom and (0, 0, bottom) without contacts)."""
    size, nbx, nby = fp[F_BUCKET_SIZE], ip[I_BUCKETS_X], ip[I_BUCKETS_Y]
    ncx, ncy, column = ip[I_COLUMNS_X], ip[I_COLUMNS_Y], fp[F_COLUMN_SIZE]
    pad = 1e-7
    x0, x1 = _BucketRange(
        c[0] + footprint[0, 0] - pad, c[0] + footprint[1, 0] + pad, b_origin[0], size, nbx
    )
    y0, y1 = _BucketRange(
        c[1] + footprint[0, 1] - pad, c[1] + footprint[1, 1] + pad, b_origin[1], size, nby
    )
    n = 0
    for i in range(x0, x1 + 1):
        n += starts[i * nby + y1 + 1] - starts[i * nby + y0]
    gx, gy, gz, gap = np.empty(n), np.empty(n), np.empty(n), np.empty(n)
    gi = np.empty(n, dtype=np.int64)
    n = 0
    eps = 1e-6
    for i in range(x0, x1 + 1):
        for p in range(starts[i * nby + y0], starts[i * nby + y1 + 1]):
            x, y = bx[p] - c[0], by[p] - c[1]
            if (
                x < footprint[0, 0]
                or x > footprint[1, 0]
                or y < footprint[0, 1]
                or y > footprint[1, 1]
            ):
                continue
            u = (x - lo[0]) / column
            v = (y - lo[1]) / column
            if u >= -eps and u <= ncx + eps and v >= -eps and v <= ncy + eps:
                col = _Clip(math.floor(u), 0, ncx - 1) * ncy + _Clip(math.floor(v), 0, ncy - 1)
            else:
                col = len(bottom_flat) - 1
            z = bz[p] - c[2]
            g = bottom_flat[col] - z
            if g >= -fp[F_SUPPORT_TOLERANCE] and g < np.inf:
                gx[n], gy[n], gz[n], gap[n], gi[n] = x, y, z, g, b_index[p]
                n += 1
    lowest = np.array([0.0, 0.0, lo[2]])
    if n == 0:
        out[0] = fp[F_NO_SUPPORT_FALLING]
        out[1:8] = 0.0
        out[8] = -fp[F_RHO_MAX]
        out[9] = 0.0
        return lowest, lo[2]
    smallest = np.min(gap[:n])
    threshold = smallest + fp[F_TIE_TOLERANCE]
    n_tied = 0
    for t in range(n):
        if gap[t] <= threshold:
            n_tied += 1
    k = max(1, math.ceil(fp[F_CONTACT_FRACTION] * n - 1e-9))
    if n_tied < k:
        threshold = np.partition(gap[:n], k - 1)[k - 1]
    m = 0
    for t in range(n):  # Keep the contacts, in order, at the front.
        if gap[t] <= threshold:
            gx[m], gy[m], gz[m], gi[m] = gx[t], gy[t], gz[t], gi[t]
            m += 1
    sx = sy = sz = 0.0
    for t in range(m):
        sx += gx[t]
        sy += gy[t]
        sz += gz[t]
    mean = np.array([sx / m, sy / m, sz / m])
    cov = np.zeros((3, 3))
    best, highest = 0, -np.inf
    for t in range(m):
        d0, d1, d2 = gx[t] - mean[0], gy[t] - mean[1], gz[t] - mean[2]
        cov[0, 0] += d0 * d0
        cov[0, 1] += d0 * d1
        cov[0, 2] += d0 * d2
        cov[1, 1] += d1 * d1
        cov[1, 2] += d1 * d2
        cov[2, 2] += d2 * d2
        if gz[t] < gz[best] or (gz[t] == gz[best] and gi[t] < gi[best]):
            best = t
        highest = max(highest, gz[t])
    for a in range(3):
        for b in range(a, 3):
            cov[a, b] /= m
            cov[b, a] = cov[a, b]
    eig = np.linalg.eigvalsh(cov)
    e1, e2, e3 = max(eig[2], 0.0), max(eig[1], 0.0), max(eig[0], 0.0)
    distance, area = _HullDistanceArea(gx[:m], gy[:m])
    out[0] = smallest
    out[1] = cov[0, 0] + cov[1, 1]
    out[2] = cov[2, 2]
    out[3], out[4], out[5] = e1, e2, e3
    out[6] = e2 / e1 if e1 > 0 else 0.0
    out[7] = e3 / e1 if e1 > 0 else 0.0
    out[8] = distance
    out[9] = area / fp[F_HULL_AREA]
    lowest[0], lowest[1], lowest[2] = gx[best], gy[best], gz[best]
    return lowest, highest


@njit(cache=True, error_model="numpy", parallel=True)
def CandidateFeatures(
    centroids: np.ndarray,
    bx: np.ndarray,
    by: np.ndarray,
    bz: np.ndarray,
    b_index: np.ndarray,
    starts: np.ndarray,
    b_origin: np.ndarray,
    lo: np.ndarray,
    hi: np.ndarray,
    bottom_flat: np.ndarray,
    hull_vertices: np.ndarray,
    z_sorted: np.ndarray,
    object_histogram: np.ndarray,
    field: np.ndarray,
    field_origin: np.ndarray,
    footprint: np.ndarray,
    space: np.ndarray,
    caging: np.ndarray,
    fp: np.ndarray,
    ip: np.ndarray,
    out: np.ndarray,
):
    """Writes the stability features of the candidates with O' centroids `centroids` (m, 3)
    (base frame F's axes) to out (m, D).

    Base: its points rotated into F's axes and sorted by XY bucket (bx, by, bz, their base
    indices b_index, the buckets' `starts`, the grid's origin). Object rotation: its bounding
    box lo, hi, flattened column map (+inf appended), XY hull vertices, sorted z, histogram,
    distance field, padded footprint (2, 2) and caging space (2, 3) boxes; `caging` (4, 3) the
    caging space and its middle zone (lo, hi, middle lo, middle hi). `fp` and `ip` hold the
    scalar parameters (indices F_* and I_* of this module)."""
    n_r, n_theta = ip[I_HEIGHT_N_R], ip[I_HEIGHT_N_THETA]
    n_rho, n_z = ip[I_HIST_N_RHO], ip[I_HIST_N_Z]
    zone_features, hist_ratio = ip[I_ZONE_FEATURES] != 0, ip[I_HIST_RATIO] != 0
    size, nby, nbx = fp[F_BUCKET_SIZE], ip[I_BUCKETS_Y], ip[I_BUCKETS_X]
    tie, level_tol, scale = fp[F_TIE_TOLERANCE], fp[F_LEVEL_TOLERANCE], fp[F_CAGING_SCALE]
    height = hi[2] - lo[2]
    centre_z = 0.5 * (lo[2] + hi[2])
    half_height = 0.5 * scale * height
    n_cells = n_rho * n_z
    eps = 1e-9
    shrink = 1 - 2 * eps
    s_factor = shrink * (n_rho - 2) / fp[F_RHO_MAX]
    u_factor = shrink * (n_z - 2) / height
    u_offset = eps * (n_z - 2) + 1
    theta_factor = n_theta / (2 * np.pi)
    empty_height = -0.5 * (scale - 1) * height
    empty_distance = scale * math.hypot(hi[0] - lo[0], hi[1] - lo[1])
    n_object = len(z_sorted)
    cage_lo, cage_hi, mid_lo, mid_hi = caging[0], caging[1], caging[2], caging[3]
    column = 10 + (2 + 9 + 12 if zone_features else 2)
    hist = column + n_r * n_theta
    for m in prange(len(centroids)):
        heights = np.empty(9)
        distances = np.empty(12)
        top = np.empty(n_r * n_theta)
        counts = np.empty(n_cells)
        c = centroids[m]
        row = out[m]
        axis, highest_contact = _Contacts(
            c, bx, by, bz, b_index, starts, b_origin, lo, bottom_flat, footprint, fp, ip, row
        )
        radius_sq = 0.0
        for v in range(len(hull_vertices)):
            dx, dy = hull_vertices[v, 0] - axis[0], hull_vertices[v, 1] - axis[1]
            radius_sq = max(radius_sq, dx * dx + dy * dy)
        radius = math.sqrt(radius_sq)
        reach = radius * (1 + 1e-9) + fp[F_GATHER_PAD] + 1e-7
        h_reach = fp[F_HISTOGRAM_RADIUS] + fp[F_GATHER_PAD] + 1e-7
        x_lo = min(space[0, 0], -h_reach, axis[0] - reach) - 1e-7
        x_hi = max(space[1, 0], h_reach, axis[0] + reach) + 1e-7
        x0, x1 = _BucketRange(c[0] + x_lo, c[0] + x_hi, b_origin[0], size, nbx)
        # Each bucket column only spans the rows the three shapes cross there.
        row_lo = np.empty(x1 - x0 + 1, dtype=np.int64)
        row_hi = np.empty(x1 - x0 + 1, dtype=np.int64)
        n = 0
        for i in range(x0, x1 + 1):
            xa = b_origin[0] + i * size - c[0]
            xb = xa + size
            lo_y, hi_y = np.inf, -np.inf
            if xb >= space[0, 0] - 1e-7 and xa <= space[1, 0] + 1e-7:
                lo_y, hi_y = space[0, 1], space[1, 1]
            for ox, oy, r in ((0.0, 0.0, h_reach), (axis[0], axis[1], reach)):
                dx = max(0.0, xa - ox, ox - xb)
                if dx <= r:
                    half = math.sqrt(max(r * r - dx * dx, 0.0))
                    lo_y, hi_y = min(lo_y, oy - half), max(hi_y, oy + half)
            if lo_y > hi_y:
                row_lo[i - x0], row_hi[i - x0] = 0, -1
                continue
            y0, y1 = _BucketRange(c[1] + lo_y - 1e-7, c[1] + hi_y + 1e-7, b_origin[1], size, nby)
            row_lo[i - x0], row_hi[i - x0] = y0, y1
            n += starts[i * nby + y1 + 1] - starts[i * nby + y0]
        hx, hy, hz, hd = np.empty(n), np.empty(n), np.empty(n), np.empty(n)
        h_index = np.empty(n, dtype=np.int64)
        n_h = 0
        area_z = -np.inf
        heights[:] = -np.inf
        distances[:] = np.inf
        counts[:] = 0.0
        for i in range(x0, x1 + 1):
            y0, y1 = row_lo[i - x0], row_hi[i - x0]
            if y1 < y0:
                continue
            for p in range(starts[i * nby + y0], starts[i * nby + y1 + 1]):
                x, y, z = bx[p] - c[0], by[p] - c[1], bz[p] - c[2]
                # Caging space.
                if (
                    x >= cage_lo[0]
                    and x <= cage_hi[0]
                    and y >= cage_lo[1]
                    and y <= cage_hi[1]
                    and z >= cage_lo[2]
                    and z <= cage_hi[2]
                ):
                    area_z = max(area_z, z)
                    if zone_features:
                        zx = (1 if x > mid_lo[0] else 0) + (1 if x > mid_hi[0] else 0)
                        zy = (1 if y > mid_lo[1] else 0) + (1 if y > mid_hi[1] else 0)
                        zz = (1 if z > mid_lo[2] else 0) + (1 if z > mid_hi[2] else 0)
                        cell = zx * 3 + zy
                        heights[cell] = max(heights[cell], z)
                        if abs(z - lo[2]) > tie and (zx != 1 or zy != 1):
                            d = _Bilinear(field, field_origin, fp[F_FIELD_STEP], x, y)
                            key = zz * 4
                            if zx == 0:
                                distances[key] = min(distances[key], d)
                            elif zx == 2:
                                distances[key + 1] = min(distances[key + 1], d)
                            if zy == 0:
                                distances[key + 2] = min(distances[key + 2], d)
                            elif zy == 2:
                                distances[key + 3] = min(distances[key + 3], d)
                # Relative-height cylinder about the lowest contact.
                ox, oy = x - axis[0], y - axis[1]
                d_sq = ox * ox
                d_sq += oy * oy
                if d_sq <= radius * radius and z >= centre_z - half_height:
                    if z <= centre_z + half_height:
                        hx[n_h], hy[n_h], hz[n_h], hd[n_h] = ox, oy, z, d_sq
                        h_index[n_h] = b_index[p]
                        n_h += 1
                # Histogram cylinder.
                s = x * x
                s += y * y
                s = math.sqrt(s) * s_factor
                u = (z - lo[2]) * u_factor + u_offset
                if s < n_rho and u >= 0 and u < n_z:
                    ring = int(min(s, n_rho - 1))
                    level = int(min(max(u, 0.0), n_z - 1))
                    counts[ring * n_z + level] += 1.0
        # Fractions below/above the area, column heights, horizontal distances.
        if area_z == -np.inf:
            area_z = highest_contact
        below = np.searchsorted(z_sorted, area_z - level_tol)
        above = n_object - np.searchsorted(z_sorted, area_z + level_tol, side="right")
        row[10] = below / n_object
        row[11] = above / n_object
        if zone_features:
            for k in range(9):
                row[12 + k] = heights[k] - lo[2] if heights[k] > -np.inf else empty_height
            for k in range(12):
                row[21 + k] = distances[k] if distances[k] < np.inf else empty_distance
        # Relative heights.
        top[:] = -np.inf
        if n_h > 0:
            best = 0
            for t in range(1, n_h):
                if hz[t] > hz[best] or (hz[t] == hz[best] and h_index[t] < h_index[best]):
                    best = t
            reference = 0.0
            if math.sqrt(hd[best]) > 1e-12:
                reference = math.atan2(hy[best], hx[best])
            ring_factor = n_r * n_r / (radius * radius)
            # A point no higher than every cell of its ring so far cannot raise a cell: its
            # sector (an atan2) is not needed.
            ring_low = np.full(n_r, -np.inf)
            for t in range(n_h):
                ring = int(min(math.sqrt(hd[t] * ring_factor), n_r - 1))
                if hz[t] <= ring_low[ring]:
                    continue
                azimuth = math.atan2(hy[t], hx[t]) - reference
                sector = int(math.floor(azimuth * theta_factor + 0.5)) % n_theta
                cell = ring * n_theta + sector
                if hz[t] > top[cell]:
                    top[cell] = hz[t]
                    low = top[ring * n_theta]
                    for k in range(1, n_theta):
                        low = min(low, top[ring * n_theta + k])
                    ring_low[ring] = low
        for k in range(n_r * n_theta):
            row[column + k] = (top[k] - axis[2]) / height if top[k] > -np.inf else 0.0
        # Histograms.
        cap = fp[F_RATIO_CAP]
        for k in range(n_cells):
            o, b = object_histogram[k], counts[k]
            row[hist + k] = o
            row[hist + n_cells + k] = b
            if hist_ratio:
                if b > 0:
                    ratio = min(o / max(b, 1.0), cap)
                elif o > 0:
                    ratio = cap
                else:
                    ratio = 0.0
                row[hist + 2 * n_cells + k] = ratio
