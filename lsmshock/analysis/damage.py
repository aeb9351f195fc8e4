"""Damage maps, crack types and fragments (docs/model.md §4 damage / crack type, §8 observables).

- Damage of a particle D_i = broken bonds / bonds at the start, in [0, 1] (written by the
  run). Maps: the mean of D_i per x-segment of the *initial* position (Lagrangian: a
  segment is the same material in every frame) and per cell of a current-position grid,
  y folded periodically into [0, W).
- Crack types: a broken bond is a slot bit set in ``intact0`` and clear in ``bond_state``.
  Slot class 0 (grain) -> transgranular; 1 (low-angle GB) and 2 (high-angle GB) ->
  intergranular. A bond (i, j) sits in a slot of i and of j; it is counted once, from the
  end with the smaller index (its state and class are read there).
- Fragments: connected components of the graph whose edges are the intact bonds between
  two particles of ``mask`` (e.g. the sample, so that the flyer and trap do not count);
  an isolated particle is a fragment of size 1. Labels are ordered by size, 0 the largest;
  particles outside the mask get -1. The "fragments removed" view keeps only particles of
  fragments of at least ``min_particles`` (a recovered sample with the loose fragments
  washed out).
"""

from __future__ import annotations

import numpy as np
from scipy.sparse import coo_matrix
from scipy.sparse.csgraph import connected_components

from lsmshock.analysis.grid import bin_mean_1d, bin_mean_2d, wrap_periodic

N_SLOTS = 6
CLASS_GRAIN, CLASS_LOW_ANGLE_GB, CLASS_HIGH_ANGLE_GB = 0, 1, 2


def _x(x0: np.ndarray) -> np.ndarray:
    x = np.asarray(x0, dtype=np.float64)
    return x[:, 0] if x.ndim == 2 else x


def damage_by_segment(
    x0: np.ndarray, damage: np.ndarray, edges: np.ndarray, mask: np.ndarray | None = None
) -> np.ndarray:
    """(nseg,) mean damage of the particles whose initial x (x0 (n,) or (n, 2), m) lies in
    each segment [edges[k], edges[k+1]); NaN for an empty segment. mask (n,) bool."""
    x, d = _x(x0), np.asarray(damage, dtype=np.float64)
    if mask is not None:
        m = np.asarray(mask, bool)
        x, d = x[m], d[m]
    return bin_mean_1d(x, d, edges)[0]


def damage_grid(
    x: np.ndarray,
    y: np.ndarray,
    damage: np.ndarray,
    x_edges: np.ndarray,
    y_edges: np.ndarray,
    width_m: float,
) -> np.ndarray:
    """(ny, nx) mean damage per cell (row = y bin, as an image), y folded into [0, W);
    NaN for an empty cell."""
    yy = wrap_periodic(np.asarray(y, dtype=np.float64), width_m)
    return bin_mean_2d(np.asarray(x, dtype=np.float64), yy, damage, x_edges, y_edges)[0]


def _slot_bits(bits: np.ndarray) -> np.ndarray:
    """(n,) uint8 bitmask -> (n, 6) bool."""
    b = np.asarray(bits, dtype=np.uint8)
    return ((b[:, None] >> np.arange(N_SLOTS, dtype=np.uint8)) & 1).astype(bool)


def _owned(neighbour: np.ndarray) -> np.ndarray:
    """(n, 6) bool: slots that hold a bond and are its smaller-index end."""
    nb = np.asarray(neighbour)
    return nb > np.arange(len(nb))[:, None]


def crack_counts(
    neighbour: np.ndarray,
    intact0: np.ndarray,
    bond_state: np.ndarray,
    slot_class: np.ndarray,
    mask: np.ndarray | None = None,
) -> dict[str, int]:
    """Broken bonds by type, each bond once: broken_bonds, transgranular, intergranular,
    broken_gb_low_angle, broken_gb_high_angle, and bonds_initial (for fractions); with
    ``mask`` (n,) bool only the bonds with both ends in it (e.g. the sample, not the flyer)."""
    nb = np.asarray(neighbour)
    own = _owned(nb)
    if mask is not None:
        m = np.asarray(mask, bool)
        own &= m[:, None] & m[np.maximum(nb, 0)]
    had = own & _slot_bits(intact0)
    broken = had & ~_slot_bits(bond_state)
    cls = np.asarray(slot_class)[broken]
    low = int(np.count_nonzero(cls == CLASS_LOW_ANGLE_GB))
    high = int(np.count_nonzero(cls == CLASS_HIGH_ANGLE_GB))
    return {
        "bonds_initial": int(np.count_nonzero(had)),
        "broken_bonds": int(cls.size),
        "transgranular": int(np.count_nonzero(cls == CLASS_GRAIN)),
        "intergranular": low + high,
        "broken_gb_low_angle": low,
        "broken_gb_high_angle": high,
    }


def fragments(
    neighbour: np.ndarray, bond_state: np.ndarray, mask: np.ndarray | None = None
) -> tuple[np.ndarray, np.ndarray]:
    """(labels (n,) int64, sizes (m,) int64): connected components of the intact bonds
    between particles of mask (all when None); label 0 is the largest fragment, -1 outside
    the mask."""
    nb = np.asarray(neighbour)
    n = len(nb)
    m = np.ones(n, bool) if mask is None else np.asarray(mask, bool)
    live = _owned(nb) & _slot_bits(bond_state) & m[:, None]
    i, k = np.nonzero(live)
    j = nb[i, k].astype(np.int64)
    keep = m[j]
    i, j = i[keep], j[keep]
    graph = coo_matrix((np.ones(len(i), np.int8), (i, j)), shape=(n, n)).tocsr()
    _, cc = connected_components(graph, directed=False)
    labels = np.full(n, -1, np.int64)
    if not m.any():
        return labels, np.zeros(0, np.int64)
    _, inv = np.unique(cc[m], return_inverse=True)
    sizes = np.bincount(inv)
    order = np.argsort(-sizes, kind="stable")  # new label -> old label
    rank = np.empty_like(order)
    rank[order] = np.arange(len(order))
    labels[m] = rank[inv]
    return labels, sizes[order].astype(np.int64)


def fragment_stats(sizes: np.ndarray, min_size: int = 10) -> dict:
    """Summary of fragment sizes (particles): n_fragments, n_at_least_min_size (size >=
    min_size), min_size, largest, largest_fraction (of all particles), median, and a
    log-binned histogram: hist_edges 1, 2, 4, ... (bins [2^k, 2^(k+1))), hist_counts."""
    s = np.asarray(sizes, dtype=np.int64).reshape(-1)
    largest = int(s.max()) if s.size else 0
    edges = 2 ** np.arange(max(1, largest.bit_length()) + 1, dtype=np.int64)
    counts = np.histogram(s, bins=edges)[0].astype(np.int64)
    total = int(s.sum())
    return {
        "n_fragments": int(s.size),
        "n_at_least_min_size": int(np.count_nonzero(s >= min_size)),
        "min_size": int(min_size),
        "largest": largest,
        "largest_fraction": largest / total if total else float("nan"),
        "median": float(np.median(s)) if s.size else float("nan"),
        "hist_edges": edges,
        "hist_counts": counts,
    }


def fragments_removed(labels: np.ndarray, sizes: np.ndarray, min_particles: int) -> np.ndarray:
    """(n,) bool: particles to KEEP, those in fragments of at least min_particles."""
    lab = np.asarray(labels, dtype=np.int64)
    big = np.asarray(sizes) >= min_particles
    keep = np.zeros(len(lab), bool)
    inside = lab >= 0
    keep[inside] = big[lab[inside]]
    return keep
