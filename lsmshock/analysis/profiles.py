"""Wave profiles: y-averaged σxx, σyy, vx and damage in x-bins (docs/model.md §8).

Particles are binned by their *current* x on regular edges (``profile_edges``).

- Stress is an AREA average over the bin's strip, Δx_k × W (W the periodic width):

      σ̄_k = Σ_{i in k} σ_i A / (Δx_k W)

  with A = (√3/2) l² the particle area. Voids, cracks, gaps and empty space count as zero
  stress, so σ̄ is the macroscopic (continuum) stress that obeys the jump conditions
  σ = ρ0 D u_p across a front. A bin half empty gives half the stress of a full one.
  With the reference-area virial this is the Cauchy stress of the strip (under a strain ε
  the strip holds 1/(1 − ε) times the particles).
  Each particle's share is spread over x as a top-hat of width ``particle_width_m`` (the
  spacing l) rather than put whole into the bin of its centre: a bin a non-integer number
  of row spacings wide holds alternately more and fewer particles of every row at once,
  and the centre rule turns that into a comb of ±25 % spikes on a uniform state (2 µm
  bins, l = 1 µm), which biases medians (HEL, Hugoniot) low by about ε.
- vx and damage are plain particle means (NaN where a bin holds no particle): they are
  properties of the material, not fluxes, so empty space must not dilute them.
- ``n_particles`` is the count per bin; ``ux_m`` the mean x displacement (x − x0) when
  the initial positions are given (to map a current x to the material's initial x).

Vectorised: one ``searchsorted`` and a few ``bincount`` calls; 760 000 particles take a
few tens of milliseconds.
"""

from __future__ import annotations

import math

import numpy as np

from lsmshock.analysis.grid import bin_index


def profile_edges(x_min: float, x_max: float, bin_width_m: float) -> np.ndarray:
    """Regular edges x_min, x_min + Δx, … up to the first edge ≥ x_max (m), so the bins
    cover [x_min, x_max]; at least one bin."""
    if not bin_width_m > 0:
        raise ValueError(f"bin_width_m must be > 0, got {bin_width_m}")
    if not x_max >= x_min:
        raise ValueError(f"x_max ({x_max}) must be >= x_min ({x_min})")
    # the small tolerance keeps (x_max - x_min) an exact multiple from adding a bin
    n = max(1, math.ceil((x_max - x_min) / bin_width_m - 1e-9))
    return x_min + bin_width_m * np.arange(n + 1, dtype=np.float64)


def wave_profile(
    x: np.ndarray,
    stress: np.ndarray,
    velocity: np.ndarray,
    damage: np.ndarray,
    edges: np.ndarray,
    width_m: float,
    particle_area_m2: float,
    mask: np.ndarray | None = None,
    particle_width_m: float | None = None,
    x0: np.ndarray | None = None,
) -> dict[str, np.ndarray]:
    """y-averaged profile per x-bin.

    x (n,) current particle x (m); stress (n, 3) (xx, yy, xy) Pa, tension positive;
    velocity (n, 2) m/s (or (n,) = vx); damage (n,); edges (nbins + 1,) m; width_m the
    periodic width W; particle_area_m2 A; mask (n,) bool, the particles to include;
    particle_width_m: spread each particle's stress over this width in x (None: into the
    bin of its centre); x0 (n,) initial x, for ``ux_m``.

    Returns ``x_m`` (bin centres), ``sigma_xx_pa``, ``sigma_yy_pa`` (area averages, zero
    in empty bins), ``vx_m_s``, ``damage`` (particle means, NaN in empty bins),
    ``n_particles`` (int64 count).
    """
    edges = np.asarray(edges, dtype=np.float64)
    x = np.asarray(x, dtype=np.float64).reshape(-1)
    n = len(x)
    stress = np.asarray(stress)
    velocity = np.asarray(velocity)
    damage = np.asarray(damage).reshape(-1)
    vx = velocity[:, 0] if velocity.ndim == 2 else velocity.reshape(-1)
    for name, arr in (("stress", stress), ("velocity", vx), ("damage", damage)):
        if len(arr) != n:
            raise ValueError(f"{name} has {len(arr)} rows, x has {n}")
    if stress.ndim != 2 or stress.shape[1] < 2:
        raise ValueError(f"stress must be (n, 3) (xx, yy, xy), got shape {stress.shape}")
    if not (width_m > 0 and particle_area_m2 > 0):
        raise ValueError("width_m and particle_area_m2 must be > 0")

    k = bin_index(x, edges)
    if mask is not None:
        mask = np.asarray(mask, dtype=bool).reshape(-1)
        if len(mask) != n:
            raise ValueError(f"mask has {len(mask)} rows, x has {n}")
        k = np.where(mask, k, -1)
    keep = k >= 0
    kk = k[keep]
    nbins = len(edges) - 1

    def total(values: np.ndarray) -> np.ndarray:
        return np.bincount(kk, np.asarray(values, dtype=np.float64)[keep], minlength=nbins)

    count = np.bincount(kk, minlength=nbins)
    strip_area = np.diff(edges) * width_m  # Δx_k W
    with np.errstate(invalid="ignore", divide="ignore"):
        vx_mean = np.where(count > 0, total(vx) / count, np.nan)
        d_mean = np.where(count > 0, total(damage) / count, np.nan)
    sel = np.ones(n, bool) if mask is None else mask
    if particle_width_m:
        sxx, syy = _spread(x[sel], stress[sel, :2], edges, particle_width_m)
    else:
        sxx, syy = total(stress[:, 0]), total(stress[:, 1])
    out = {
        "x_m": 0.5 * (edges[:-1] + edges[1:]),
        "sigma_xx_pa": sxx * particle_area_m2 / strip_area,
        "sigma_yy_pa": syy * particle_area_m2 / strip_area,
        "vx_m_s": vx_mean,
        "damage": d_mean,
        "n_particles": count.astype(np.int64),
    }
    if x0 is not None:
        ux = x - np.asarray(x0, dtype=np.float64).reshape(-1)
        with np.errstate(invalid="ignore", divide="ignore"):
            out["ux_m"] = np.where(count > 0, total(ux) / count, np.nan)
    return out


def _spread(x: np.ndarray, values: np.ndarray, edges: np.ndarray, w: float):
    """Σ over particles of values × (overlap of [x − w/2, x + w/2] with each bin) / w,
    per column of ``values`` (n, c); the part outside the edges is dropped."""
    nbins = len(edges) - 1
    lo, hi = x - 0.5 * w, x + 0.5 * w
    k0 = np.searchsorted(edges, lo, side="right") - 1
    span = int(np.ceil(w / np.min(np.diff(edges)))) + 1  # bins a top-hat can touch
    sums = np.zeros((values.shape[1], nbins))
    for j in range(span + 1):
        k = k0 + j
        ok = (k >= 0) & (k < nbins)
        kk = k[ok]
        overlap = np.minimum(hi[ok], edges[kk + 1]) - np.maximum(lo[ok], edges[kk])
        frac = np.clip(overlap, 0.0, None) / w
        for c in range(values.shape[1]):
            sums[c] += np.bincount(kk, frac * values[ok, c], minlength=nbins)
    return sums[0], sums[1]
