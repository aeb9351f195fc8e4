"""The periodic triangular lattice: sites, regions along x, and nearest-neighbour bonds.

Rows run along x (a bond family lies along the shock direction); row ``r`` sits at
``y = r h`` with pitch ``h = (sqrt(3)/2) l`` and is shifted by ``l/2`` when ``r`` is odd.
Top and bottom are periodic with period ``H = R h``; ``R`` must be even (so row parity
alternates across the wrap) and at least 4 (so a bond has one nearest periodic image).
Sites are addressed by ``(row, col)``; ``col`` counts from the leftmost column of the
whole scene (piston or flyer, sample, trap). docs/model.md §2.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

REGION_SAMPLE, REGION_PISTON, REGION_FLYER, REGION_TRAP = 0, 1, 2, 3
REGION_NAMES = {
    REGION_SAMPLE: "sample",
    REGION_PISTON: "piston",
    REGION_FLYER: "flyer",
    REGION_TRAP: "trap",
}
MIN_ROWS = 4


@dataclass(frozen=True)
class Grid:
    """Lattice geometry: ``n_rows`` x ``n_cols`` sites, the sample starting at ``col0``."""

    spacing_m: float
    n_rows: int
    n_cols: int
    col0: int  # first sample column
    n_sample_cols: int
    column_region: np.ndarray  # (n_cols,) uint8

    @property
    def row_pitch_m(self) -> float:
        return self.spacing_m * math.sqrt(3) / 2

    @property
    def width_m(self) -> float:
        """Periodic box height H = R h."""
        return self.n_rows * self.row_pitch_m

    def site_x(self, rows: np.ndarray, cols: np.ndarray) -> np.ndarray:
        """x of sites, 0 at the first sample column of even rows (no region shifts)."""
        return ((cols - self.col0) + 0.5 * (rows % 2)) * self.spacing_m

    def site_y(self, rows: np.ndarray) -> np.ndarray:
        return rows * self.row_pitch_m


def rows_for_width(width_m: float, spacing_m: float) -> int:
    """Nearest even row count (at least MIN_ROWS) for a requested width."""
    pitch = spacing_m * math.sqrt(3) / 2
    return max(MIN_ROWS, 2 * round(width_m / (2 * pitch)))


def make_grid(spacing_m: float, n_rows: int, columns: list[tuple[int, int]]) -> Grid:
    """``columns``: (region, count) from left to right; the sample must be among them."""
    regions = np.concatenate([np.full(n, reg, np.uint8) for reg, n in columns if n > 0])
    col0 = 0
    for reg, n in columns:
        if reg == REGION_SAMPLE:
            n_sample = n
            break
        col0 += n
    return Grid(spacing_m, n_rows, len(regions), col0, n_sample, regions)


def bondable(region_a: np.ndarray, region_b: np.ndarray) -> np.ndarray:
    """Bonds join sites of one region, and the piston to the sample (it drives it);
    flyer / sample / trap interfaces carry contact only (docs/model.md §2, §5)."""
    same = region_a == region_b
    piston = ((region_a == REGION_PISTON) & (region_b == REGION_SAMPLE)) | (
        (region_b == REGION_PISTON) & (region_a == REGION_SAMPLE)
    )
    return same | piston


def neighbour_pairs(grid: Grid) -> tuple[np.ndarray, np.ndarray]:
    """Every nearest-neighbour pair once, as flat site ids ``row * n_cols + col``.

    Each site links forward to its east neighbour and its two neighbours in the next row
    (wrapping to row 0), which visits each of the 3 R C (less the x-edges) pairs once.
    """
    R, C = grid.n_rows, grid.n_cols
    rows, cols = np.divmod(np.arange(R * C, dtype=np.int64), C)
    up = ((rows + 1) % R) * C
    odd = rows % 2 == 1
    links = [
        (cols + 1 < C, rows * C + cols + 1),  # east
        ((cols >= 1) | odd, up + cols - 1 + odd),  # up-left (even) / up (odd)
        ((cols + 1 < C) | ~odd, up + cols + odd),  # up (even) / up-right (odd)
    ]
    a = np.concatenate([np.flatnonzero(ok) for ok, _ in links])
    b = np.concatenate([nb[ok] for ok, nb in links])
    return a, b
