"""Round voids: random non-overlapping placement to a target porosity, and carving.

Porosity is measured on the lattice: removed sample sites / sample sites (each site
stands for the same area (sqrt(3)/2) l^2, docs/model.md §2). A site is removed when its
centre lies strictly inside a void (periodic in y).

Placement is random sequential addition: candidate centres uniform over the sample
(a radius away from the left and right faces), rejected when closer than
``d + min_gap`` to a placed void (periodic in y), found through a uniform cell grid.
Voids are added while adding one brings the porosity closer to the target.
"""

from __future__ import annotations

import math

import numpy as np

from lsmshock.sample.lattice import Grid


class PorosityUnreachable(Exception):
    """Placement gave up before the target porosity was reached."""


def carve(grid: Grid, cx: float, cy: float, d: float) -> np.ndarray:
    """Flat site ids (``row * n_cols + col``) of sample sites strictly inside a void."""
    r, h, l = d / 2, grid.row_pitch_m, grid.spacing_m
    out = []
    for k in range(math.floor((cy - r) / h), math.ceil((cy + r) / h) + 1):
        dy = k * h - cy
        if dy * dy >= r * r:
            continue
        s = math.sqrt(r * r - dy * dy)
        row = k % grid.n_rows
        off = 0.5 * (row % 2)
        lo = math.floor((cx - s) / l - off) + 1  # first col index with x > cx - s
        hi = math.ceil((cx + s) / l - off) - 1  # last with x < cx + s
        lo, hi = max(lo, 0), min(hi, grid.n_sample_cols - 1)
        if hi >= lo:
            cols = np.arange(lo, hi + 1) + grid.col0
            # exact test guards the floor/ceil against rounding at the rim
            x = (cols - grid.col0 + off) * l
            keep = (x - cx) ** 2 + dy * dy < r * r
            out.append(row * grid.n_cols + cols[keep])
    return np.concatenate(out) if out else np.zeros(0, np.int64)


def place_random(
    grid: Grid,
    porosity: float,
    d: float,
    gap: float,
    tolerance: float,
    max_attempts: int,
    rng: np.random.Generator,
) -> tuple[np.ndarray, list[np.ndarray]]:
    """Random voids to ``porosity``; returns (centres (k, 2) in m, carved ids per void)."""
    length = grid.n_sample_cols * grid.spacing_m
    H = grid.width_m
    n_sites = grid.n_sample_cols * grid.n_rows
    target = porosity * n_sites
    r, sep = d / 2, d + gap
    nx = max(1, math.floor((length) / sep))
    ny = max(1, math.floor(H / sep))
    cells: dict[tuple[int, int], list[int]] = {}
    centres: list[tuple[float, float]] = []
    carved: list[np.ndarray] = []
    removed = 0
    attempts = 0
    while attempts < max_attempts:
        attempts += 1
        x, y = rng.uniform(r, length - r), rng.uniform(0.0, H)
        i, j = min(int(x / length * nx), nx - 1), min(int(y / H * ny), ny - 1)
        if _collides(cells, centres, x, y, i, j, nx, ny, H, sep):
            continue
        ids = carve(grid, x, y, d)
        if abs(removed + len(ids) - target) >= abs(removed - target):
            break
        cells.setdefault((i, j), []).append(len(centres))
        centres.append((x, y))
        carved.append(ids)
        removed += len(ids)
    if abs(removed / n_sites - porosity) > tolerance:
        raise PorosityUnreachable(
            f"placed {len(centres)} voids (porosity {removed / n_sites:.4f}) in {attempts} "
            f"attempts without reaching {porosity:g} +- {tolerance:g}; lower the porosity "
            f"or the gap, use smaller voids, or raise voids.max_attempts"
        )
    return np.array(centres, dtype=np.float64).reshape(-1, 2), carved


def _collides(cells, centres, x, y, i, j, nx, ny, H, sep) -> bool:
    seen = set()
    for di in (-1, 0, 1):
        ii = i + di
        if not 0 <= ii < nx:
            continue
        for dj in (-1, 0, 1):
            key = (ii, (j + dj) % ny)
            if key in seen:
                continue
            seen.add(key)
            for k in cells.get(key, ()):
                px, py = centres[k]
                dy = abs(y - py) % H
                dy = min(dy, H - dy)
                if (x - px) ** 2 + dy * dy < sep * sep:
                    return True
    return False
