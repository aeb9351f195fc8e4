"""Per-particle stress and motion maps (docs/model.md §8; the source's Figs. 4a and 8).

- Maximum in-plane shear stress, the radius of Mohr's circle of the 2-D stress tensor:
  τ_max = √(((σxx − σyy)/2)² + σxy²)  (Pa). It does not depend on the sign convention
  (tension positive here) nor on the orientation of the axes.
- Relative velocity field: the particle velocities averaged in square cells of side
  ``cell_m`` over a window, minus the LOCAL mean velocity, the moving average of the cell
  means over the (2·mean_cells + 1)² block of cells centred on each cell. Each non-empty
  cell counts once in that average (cells are the unit of the map, so a dense fragment
  does not outweigh a loose one); empty cells (voids, cracks, outside the body) are left
  out of it instead of counting as zero velocity, and the block is cut at the window's x
  edges. A uniform translation then gives zero arrows, while fragments that slip or spin
  against their neighbours show as vortices. Subtracting a local (not the global) mean
  removes the bulk particle velocity behind the shock, which varies along x.
- Spin map (rotational law): the particles' angular velocity ω (rad/s) averaged in the
  same cells as the relative velocity (``cell_mean``), drawn under the arrows. It is the
  particles' own rotation, not the vorticity of v: a fragment turning rigidly shows its
  turn both as a vortex of arrows and as a patch of ω of the same sign and rate.
- Scalar maps: the mean of any per-particle value on a regular grid (as an image, row =
  y bin), with y folded into the period.

y is periodic with period W (``width_m``); positions are not wrapped on disk, so every map
folds y into [y_lo, y_lo + W) before binning.
"""

from __future__ import annotations

import numpy as np
from scipy.ndimage import uniform_filter

from lsmshock.analysis.grid import bin_mean_2d, wrap_periodic


def max_shear_stress(stress: np.ndarray) -> np.ndarray:
    """τ_max (n,) Pa of stresses (n, 3) given as (σxx, σyy, σxy) in Pa."""
    s = np.asarray(stress, dtype=np.float64)
    if s.ndim != 2 or s.shape[1] != 3:
        raise ValueError(f"stress must have shape (n, 3) as (xx, yy, xy), not {s.shape}")
    return np.hypot(0.5 * (s[:, 0] - s[:, 1]), s[:, 2])


def field_map(
    x: np.ndarray,
    y: np.ndarray,
    values: np.ndarray,
    x_edges: np.ndarray,
    y_edges: np.ndarray,
    width_m: float,
) -> np.ndarray:
    """Mean of ``values`` (n,) per grid cell, (ny, nx) with row = y bin; NaN in empty cells.

    y is folded into [y_edges[0], y_edges[0] + width_m) first, so particles that drifted
    across the periodic boundary land in the right bin.
    """
    y_edges = np.asarray(y_edges, dtype=np.float64)
    yf = wrap_periodic(y, width_m, float(y_edges[0]))
    mean, _ = bin_mean_2d(x, yf, values, x_edges, y_edges)
    return mean


def cell_edges(
    window: tuple[float, float, float, float], cell_m: float, width_m: float
) -> tuple[np.ndarray, np.ndarray, bool]:
    """(x_edges, y_edges, periodic): the cells of the relative-velocity map of ``window`` =
    (x0, x1, y0, y1) m. Cells of side ``cell_m`` start at (x0, y0) and are as many as cover
    the window (the last ones may reach past x1, y1); when the window spans the whole
    width (y1 − y0 >= W, ``periodic``), the y cells are resized to tile the period."""
    x0, x1, y0, y1 = (float(v) for v in window)
    if not (x1 > x0 and y1 > y0):
        raise ValueError(f"window (x0, x1, y0, y1) = {window} must have x1 > x0 and y1 > y0")
    if cell_m <= 0:
        raise ValueError(f"cell_m must be positive, not {cell_m}")
    nx = max(1, int(np.ceil((x1 - x0) / cell_m - 1e-9)))
    periodic = y1 - y0 >= width_m * (1 - 1e-9)
    if periodic:
        ny = max(1, int(round(width_m / cell_m)))
        cell_y = width_m / ny
    else:
        ny = max(1, int(np.ceil((y1 - y0) / cell_m - 1e-9)))
        cell_y = cell_m
    return x0 + cell_m * np.arange(nx + 1), y0 + cell_y * np.arange(ny + 1), periodic


def cell_mean(
    position: np.ndarray,
    values: np.ndarray,
    window: tuple[float, float, float, float],
    cell_m: float,
    width_m: float,
) -> tuple[np.ndarray, tuple[float, float, float, float]]:
    """(mean, extent): the mean of ``values`` (n,) per cell of the relative-velocity map's
    grid (``cell_edges``; the same (ny, nx) as its X, Y), NaN in empty cells, and the
    grid's extent (x_lo, x_hi, y_lo, y_hi) m, which the last cells may take past the
    window. y is folded into the period first. The spin map: ``values`` = ω (rad/s)."""
    position = np.asarray(position, dtype=np.float64)
    values = np.asarray(values, dtype=np.float64)
    if position.ndim != 2 or position.shape[1] != 2 or values.shape != position.shape[:1]:
        raise ValueError(f"position {position.shape} must be (n, 2), values {values.shape} (n,)")
    x_edges, y_edges, _ = cell_edges(window, cell_m, width_m)
    yf = wrap_periodic(position[:, 1], width_m, float(y_edges[0]))
    mean, _ = bin_mean_2d(position[:, 0], yf, values, x_edges, y_edges)
    extent = (float(x_edges[0]), float(x_edges[-1]), float(y_edges[0]), float(y_edges[-1]))
    return mean, extent


def relative_velocity(
    position: np.ndarray,
    velocity: np.ndarray,
    window: tuple[float, float, float, float],
    cell_m: float,
    mean_cells: int,
    width_m: float,
) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
    """(X, Y, U, V), each (ny, nx): cell centres (m) and v − local mean v (m/s) for a quiver.

    ``window`` = (x0, x1, y0, y1) in m. Cells of side ``cell_m`` start at (x0, y0) and are
    as many as cover the window (the last ones may reach past x1, y1). When the window
    spans the whole width (y1 − y0 >= W), the y cells are resized to tile the period
    exactly and the moving average wraps around in y; otherwise it is cut at the window's
    edges like in x. U, V are NaN in empty cells.
    """
    x_edges, y_edges, periodic = cell_edges(window, cell_m, width_m)
    if mean_cells < 0:
        raise ValueError(f"mean_cells must be >= 0, not {mean_cells}")
    position = np.asarray(position, dtype=np.float64)
    velocity = np.asarray(velocity, dtype=np.float64)
    if position.shape != velocity.shape or position.ndim != 2 or position.shape[1] != 2:
        raise ValueError(
            f"position {position.shape} and velocity {velocity.shape} must both be (n, 2)"
        )

    yf = wrap_periodic(position[:, 1], width_m, float(y_edges[0]))
    cell_v, count = bin_mean_2d(position[:, 0], yf, velocity, x_edges, y_edges)  # (ny, nx, 2)
    occupied = count > 0
    filled = np.where(occupied[..., None], cell_v, 0.0)

    # Box sums over the block as uniform_filter means times the block size; the ratio of
    # the two filtered arrays is then the mean over the occupied cells of the block.
    size = 2 * mean_cells + 1
    modes = ("wrap" if periodic else "constant", "constant")
    n_occ = uniform_filter(occupied.astype(np.float64), size=size, mode=modes)
    local = np.stack(
        [uniform_filter(filled[..., c], size=size, mode=modes) for c in range(2)], axis=-1
    )
    with np.errstate(invalid="ignore", divide="ignore"):
        local = local / n_occ[..., None]
    rel = np.where(occupied[..., None], cell_v - local, np.nan)

    xc = 0.5 * (x_edges[:-1] + x_edges[1:])
    yc = 0.5 * (y_edges[:-1] + y_edges[1:])
    X, Y = np.meshgrid(xc, yc)
    return X, Y, rel[..., 0], rel[..., 1]
