"""Void collapse and the shielded region (docs/model.md §2 voids, §8 void collapse / shield ratio).

Tracking. A void moves with the material (up to ~150 µm in x). Its *rim* is the set of
particles whose initial distance r from the void centre satisfies d/2 <= r <= d/2 + rim_m
(periodic in y); its current centre is the initial centre plus the mean displacement of
its rim particles, c(t) = c0 + <x_i(t) - x0_i>_rim.

Free area. Around the current centre, square pixels of side ``pixel_m`` whose centres lie
in the disc of radius R = window d/2 sample the window; a pixel is *covered* when some
particle centre lies within ``cover_radius_m`` of it (0.6 l is a good choice: just above the
triangular lattice's covering radius l/sqrt(3) = 0.577 l, so an intact lattice leaves no
free pixel). The free-area ratio is

    ratio = (free pixels / pixels in the disc) * pi R^2 / (pi d^2 / 4)
          = free fraction * window^2,

so the pixelation of the circle itself does not bias the ratio (an empty window gives
exactly window^2). A fresh void on the lattice gives a little under 1 (the rim particles
cover a ~l/2 strip inside d/2); fragments or a closed lattice over the void give ~0.
y is periodic: particles are shifted into the void's frame (the width must exceed
2 (R + cover_radius_m)).

Collapse. A void is collapsed when ratio_now < threshold * ratio_initial (threshold 0.5);
a NaN ratio is never collapsed. r_collapse per x-segment = collapsed / voids whose
*initial* centre lies in the segment (Lagrangian, so a segment means the same material in
every frame), NaN where the segment holds none.

Shielded region. docs/model.md defines it as running from the rear face (x = L) to where
r_collapse rises from 0 to 1. A plain scan from the rear ("first segment with r >= level")
is fragile: one void near the rear that collapses for another reason (a reflected wave, a
weak grain boundary) would make the whole sample "damaged". We instead fit a step to the
segments: the boundary b (a segment edge, 0 or L) minimises the misclassification cost

    C(b) = level * (intact voids in front of b) + (1 - level) * (collapsed voids behind b),

i.e. the voids in front of b should be collapsed and those behind intact. A single segment
alone is put in front exactly when its r_collapse > level, so on monotone data this is the
rear-scan rule; ties go to the b with fewer segments at or above ``level`` behind it (a
segment with r = level counts as collapsed, as in the scan rule), then to the smallest b.
No collapsed void -> b = 0 (all shielded); all collapsed -> b = L (nothing shielded); no
void at all -> NaN (undetermined; use ``shielded_from_damage``). The same step fit on the
mean damage per segment (cost |D - level| for a segment on the wrong side) gives
``shielded_from_damage``: on monotone data b is the rear edge of the rear-most segment with
D >= level, so a dense sample damaged everywhere has no shielded region (length 0) and an
undamaged sample is all shielded (length L).
"""

from __future__ import annotations

from collections.abc import Mapping, Sequence

import numpy as np
from scipy.spatial import cKDTree

from lsmshock.analysis.grid import bin_index, wrap_periodic

COVER_RADIUS_FACTOR = 0.6  # cover radius / l (just above l / sqrt(3))


def _xy(a: np.ndarray) -> np.ndarray:
    return np.asarray(a, dtype=np.float64).reshape(-1, 2)


def rim_particles(
    x0: np.ndarray,
    centres: np.ndarray,
    diameters: np.ndarray,
    width_m: float,
    rim_m: float,
    mask: np.ndarray | None = None,
) -> list[np.ndarray]:
    """Per void, indices of particles with d/2 <= r <= d/2 + rim_m at the start (periodic y).

    x0 (n, 2) m; centres (k, 2) m; diameters (k,) m; mask (n,) bool: eligible particles
    (e.g. region == sample), all when None. Returns k int64 arrays (sorted indices).
    """
    x0, centres = _xy(x0), _xy(centres)
    diameters = np.asarray(diameters, dtype=np.float64).reshape(-1)
    idx = np.arange(len(x0)) if mask is None else np.flatnonzero(mask)
    pts = x0[idx].copy()
    pts[:, 1] = np.mod(pts[:, 1], width_m)
    tree = cKDTree(pts)
    out = []
    for c, d in zip(centres, diameters, strict=True):
        near = _near(tree, c, width_m, d / 2 + rim_m)
        dx = pts[near, 0] - c[0]
        dy = wrap_periodic(pts[near, 1] - c[1], width_m, -0.5 * width_m)
        r = np.hypot(dx, dy)
        out.append(np.sort(idx[near[(r >= d / 2) & (r <= d / 2 + rim_m)]]))
    return out


def _near(tree: cKDTree, c: np.ndarray, width_m: float, radius: float) -> np.ndarray:
    """Indices of tree points (y folded into [0, W)) within radius of c or its y images."""
    cy = np.mod(c[1], width_m)
    q = np.array([[c[0], cy - width_m], [c[0], cy], [c[0], cy + width_m]])
    hits = tree.query_ball_point(q, radius * (1 + 1e-9))  # slack: callers filter exactly
    return np.unique(np.concatenate([np.asarray(h, dtype=np.int64) for h in hits]))


def current_centres(
    position: np.ndarray,
    x0: np.ndarray,
    rims: Sequence[np.ndarray],
    centres: np.ndarray,
    width_m: float | None = None,
) -> np.ndarray:
    """(k, 2) m: initial centres moved by the mean displacement of their rim particles.

    With ``width_m`` the y displacements are folded into [-W/2, W/2) (for wrapped
    positions). A void with an empty rim gets NaN.
    """
    position, x0, centres = _xy(position), _xy(x0), _xy(centres)
    out = np.full_like(centres, np.nan)
    for v, rim in enumerate(rims):
        rim = np.asarray(rim, dtype=np.int64)
        if len(rim) == 0:
            continue
        u = position[rim] - x0[rim]
        if width_m is not None:
            u[:, 1] = wrap_periodic(u[:, 1], width_m, -0.5 * width_m)
        out[v] = centres[v] + u.mean(axis=0)
    return out


def free_area_ratio(
    position: np.ndarray,
    centres_now: np.ndarray,
    diameters: np.ndarray,
    width_m: float,
    cover_radius_m: float,
    pixel_m: float,
    window: float = 1.0,
) -> np.ndarray:
    """(k,) free area in the disc of radius window d/2 around each centre / (pi d^2 / 4).

    position (n, 2) m of every particle that may fill a void (fragments included); a
    pixel is covered when a particle centre lies within cover_radius_m of it. NaN for a
    NaN centre.
    """
    position, centres_now = _xy(position), _xy(centres_now)
    diameters = np.asarray(diameters, dtype=np.float64).reshape(-1)
    pts = position.copy()
    pts[:, 1] = np.mod(pts[:, 1], width_m)
    tree = cKDTree(pts)
    out = np.full(len(centres_now), np.nan)
    for v, (c, d) in enumerate(zip(centres_now, diameters, strict=True)):
        if not np.all(np.isfinite(c)):
            continue
        R = window * d / 2
        n = max(1, int(np.ceil(2 * R / pixel_m)))
        o = (np.arange(n) + 0.5 - n / 2) * pixel_m
        ox, oy = np.meshgrid(o, o)
        inside = ox**2 + oy**2 <= R * R
        pix = np.column_stack([ox[inside], oy[inside]])
        near = _near(tree, c, width_m, R + cover_radius_m)
        if len(near) == 0:
            out[v] = window**2
            continue
        local = np.column_stack(
            [pts[near, 0] - c[0], wrap_periodic(pts[near, 1] - c[1], width_m, -0.5 * width_m)]
        )
        dist, _ = cKDTree(local).query(pix, k=1, distance_upper_bound=cover_radius_m)
        out[v] = np.count_nonzero(~np.isfinite(dist)) / len(pix) * window**2
    return out


def collapsed(ratio_initial: np.ndarray, ratio_now: np.ndarray, threshold: float = 0.5):
    """(k,) bool: ratio_now < threshold * ratio_initial (NaN -> False)."""
    r0 = np.asarray(ratio_initial, dtype=np.float64)
    r1 = np.asarray(ratio_now, dtype=np.float64)
    with np.errstate(invalid="ignore"):
        return r1 < threshold * r0


def collapse_by_segment(
    void_x0: np.ndarray, is_collapsed: np.ndarray, edges: np.ndarray
) -> dict[str, np.ndarray]:
    """Columns segment_start_m, segment_end_m, n_voids, n_collapsed, r_collapse (NaN where
    a segment holds no void). void_x0: initial centre x (k,) or centres (k, 2), m."""
    edges = np.asarray(edges, dtype=np.float64)
    vx = np.asarray(void_x0, dtype=np.float64)
    vx = vx[:, 0] if vx.ndim == 2 else vx.reshape(-1)
    k = bin_index(vx, edges)
    ok = k >= 0
    nseg = len(edges) - 1
    n = np.bincount(k[ok], minlength=nseg)
    nc = np.bincount(k[ok], weights=np.asarray(is_collapsed, bool)[ok], minlength=nseg)
    nc = nc.astype(np.int64)
    with np.errstate(invalid="ignore", divide="ignore"):
        r = np.where(n > 0, nc / np.maximum(n, 1), np.nan)
    return {
        "segment_start_m": edges[:-1].copy(),
        "segment_end_m": edges[1:].copy(),
        "n_voids": n,
        "n_collapsed": nc,
        "r_collapse": r,
    }


def _step_boundary(start, end, cost_front, cost_behind, positive, length) -> float:
    """Boundary b (segment edge, 0 or L) of the least-cost step 'front | behind'; ties to
    fewer positive segments behind, then to the smallest b."""
    cand = np.unique(np.clip(np.concatenate([[0.0, length], start, end]), 0.0, length))
    mid = 0.5 * (start + end)
    front = mid[None, :] < cand[:, None]  # (candidates, segments)
    cost = np.where(front, cost_front, cost_behind).sum(axis=1)
    pos_behind = (~front & positive).sum(axis=1)
    scale = max(1.0, float(np.abs(cost).max()))
    best = np.lexsort((cand, pos_behind, np.round(cost / scale, 9)))[0]
    return float(cand[best])


def shielded_from_collapse(
    segments: Mapping, sample_length_m: float, level: float = 0.5
) -> tuple[float, float]:
    """(boundary_x_m, shielded_length_m) from ``collapse_by_segment`` output (dict or
    DataFrame) by the step fit of the module docstring; (NaN, NaN) when no segment holds a
    void."""
    n = np.asarray(segments["n_voids"], dtype=np.float64)
    nc = np.asarray(segments["n_collapsed"], dtype=np.float64)
    has = n > 0
    if not has.any():
        return float("nan"), float("nan")
    start = np.asarray(segments["segment_start_m"], dtype=np.float64)[has]
    end = np.asarray(segments["segment_end_m"], dtype=np.float64)[has]
    n, nc = n[has], nc[has]
    b = _step_boundary(
        start, end, level * (n - nc), (1 - level) * nc, nc >= level * n, sample_length_m
    )
    return b, float(sample_length_m - b)


def shielded_from_damage(
    segment_damage: np.ndarray, edges: np.ndarray, sample_length_m: float, level: float
) -> tuple[float, float]:
    """(boundary_x_m, shielded_length_m) from the mean damage per segment (NaN segments
    skipped) by the step fit (cost |D - level| on the wrong side); (NaN, NaN) if all NaN."""
    D = np.asarray(segment_damage, dtype=np.float64).reshape(-1)
    edges = np.asarray(edges, dtype=np.float64)
    ok = np.isfinite(D)
    if not ok.any():
        return float("nan"), float("nan")
    D, start, end = D[ok], edges[:-1][ok], edges[1:][ok]
    b = _step_boundary(
        start, end, np.maximum(level - D, 0), np.maximum(D - level, 0), D >= level, sample_length_m
    )
    return b, float(sample_length_m - b)


def region_damage(
    x0: np.ndarray, damage: np.ndarray, boundary_x_m: float, sample_mask: np.ndarray
) -> tuple[float, float]:
    """(mean damage of the damaged region x0 < b, of the shielded region x0 >= b) over the
    particles in sample_mask; NaN for an empty region (or a NaN boundary)."""
    x = np.asarray(x0, dtype=np.float64)
    x = x[:, 0] if x.ndim == 2 else x
    dmg = np.asarray(damage, dtype=np.float64)
    m = np.asarray(sample_mask, bool)
    front = m & (x < boundary_x_m)
    behind = m & (x >= boundary_x_m)
    return (
        float(dmg[front].mean()) if front.any() else float("nan"),
        float(dmg[behind].mean()) if behind.any() else float("nan"),
    )


def collapse_transition(segments: Mapping) -> dict[str, float]:
    """docs/model.md §8 read literally, seen from the rear face (x = L) over the segments that
    hold voids: ``rise_start_x_m`` = rear edge of the rear-most segment with r_collapse > 0
    (the shielded region of "from the rear face to where r_collapse rises from 0"), and
    ``rise_end_x_m`` = rear edge of the rear-most segment with r_collapse = 1 (where the
    rise reaches 1). NaN where no segment qualifies."""
    n = np.asarray(segments["n_voids"], dtype=np.float64)
    nc = np.asarray(segments["n_collapsed"], dtype=np.float64)
    end = np.asarray(segments["segment_end_m"], dtype=np.float64)
    has = n > 0
    rising, full = has & (nc > 0), has & (nc == n)
    return {
        "rise_start_x_m": float(end[rising].max()) if rising.any() else float("nan"),
        "rise_end_x_m": float(end[full].max()) if full.any() else float("nan"),
    }
