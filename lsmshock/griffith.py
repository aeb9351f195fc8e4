"""The toughness a spring law shows at one bond threshold: a centre-cracked dense strip
under quasi-static tension, the load at which its crack-tip bond first breaks, and the
energy release rate that load means (Griffith), against the config's G_c
(docs/rotational-law.md, "Calibration"; scripts/studies/griffith.py writes
docs/results/griffith.json, tests/physics/test_griffith.py holds the code to it).

A dense strip (80 rows wide, W = 69.3 l; 160 l long; free top and bottom, one crystal)
with a crack of half-length a across the middle (the bonds that cross x = L/2 within a
of the mid-height removed) is pulled along x by statics.uniaxial_tension (linear: the
seed law's network, the rotational law's Hessian at the reference state). At ε0 = 1e-3
the largest break energy over the bonds, U_max = ½ kn ⟨δn⟩₊² + ½ k δs² (each law's own
criterion: k = ks for the seed law, w ks for the rotational law, w =
``model.break_shear_weight``), sets the strain at which the first bond breaks, ε_c = ε0
√(U_s / U_max), and the far stress σ_c. Then G = π a σ_c² sec(π a / W) / E (plane
stress, a centre crack in a strip of width W; Irwin's secant finite-width correction) is
the toughness the lattice shows, and G / G_c is what a threshold U_s = G_c l t / 2 means
under that law. This is the first tip break of a static solve, not crack growth.
"""

from __future__ import annotations

import dataclasses
import math

import numpy as np

from lsmshock.config import load_config
from lsmshock.sample import build_sample
from lsmshock.statics import uniaxial_tension

L_OVER_W = 2.0
W_L = 80  # strip width in spacings
STRAIN = 1e-3


def cracked(sample, half_length_m: float):
    """``sample`` with the bonds that cross x = mid-length within ``half_length_m`` of the
    mid-height removed."""
    x, y = sample.position_m[:, 0], sample.position_m[:, 1]
    xc, yc = 0.5 * (x.min() + x.max()), 0.5 * sample.width_m
    i, j = sample.bonds[:, 0], sample.bonds[:, 1]
    cross = (np.minimum(x[i], x[j]) < xc) & (np.maximum(x[i], x[j]) > xc)
    near = np.abs(0.5 * (y[i] + y[j]) - yc) < half_length_m
    keep = ~(cross & near)
    return dataclasses.replace(
        sample,
        bonds=sample.bonds[keep],
        bond_class=sample.bond_class[keep],
        bond_threshold_j=sample.bond_threshold_j[keep],
    )


def max_break_energy(net, u, theta) -> float:
    """Largest ½ kn ⟨δn⟩₊² + ½ k δs² over the bonds (J), each law's criterion."""
    l, best = net.spacing_m, 0.0
    for k in range(6):
        on = net.neighbour[:, k] >= 0
        i = np.flatnonzero(on)
        j = net.neighbour[on, k]
        d = u[j] - u[i]
        n_k = net.directions[k]
        s_k = np.array([-n_k[1], n_k[0]])
        if net.rotational:
            r = l * n_k + d
            dist = np.hypot(r[:, 0], r[:, 1])
            alpha = np.arctan2(n_k[0] * r[:, 1] - n_k[1] * r[:, 0], r @ n_k)
            dn = dist - l
            ds = l * (alpha - 0.5 * (theta[i] + theta[j]))
            kn, ks = net.rot_kn, net.rot_ks_break
        else:
            dn, ds = d @ n_k, d @ s_k
            kn = net.knks[k, net.tri_mask[i, k], 0]
            ks = net.knks[k, net.tri_mask[i, k], 1]
        e = 0.5 * (kn * np.maximum(dn, 0.0) ** 2 + ks * ds**2)
        best = max(best, float(e.max()))
    return best


def griffith_record(law: str, weight: float, crack_half_length_l: int) -> dict:
    """One row of docs/results/griffith.json: σ_c (Pa), G (J/m²) and G / G_c of the
    strip with a crack of half-length ``crack_half_length_l`` spacings under ``law``
    (``weight``: model.break_shear_weight, used by the rotational law)."""
    w = W_L * 1e-6 * math.sqrt(3) / 2  # rows of √3 l / 2
    cfg = load_config(
        None,
        [f"lattice.length_m={L_OVER_W * W_L * 1e-6:g}", f"lattice.width_m={w:.6e}",
         "grains.enabled=false", "voids.porosity=0", f"model.law={law}",
         f"model.break_shear_weight={weight}"],
    )  # fmt: skip
    sample = build_sample(cfg)[0]
    a = crack_half_length_l * sample.spacing_m
    r = uniaxial_tension(cracked(sample, a), cfg, STRAIN)
    net = r["network"]
    u_s = cfg.fracture.grain_energy_j_m2 * sample.spacing_m * sample.thickness_m / 2
    u_max = max_break_energy(net, r["u"], r["theta"])
    eps_c = STRAIN * math.sqrt(u_s / u_max)
    sigma_c = r["stress_pa"] * eps_c / STRAIN
    width = sample.width_m
    g = math.pi * a * sigma_c**2 / math.cos(math.pi * a / width) / cfg.material.youngs_modulus_pa
    rec = {"law": law, "crack_half_length_l": crack_half_length_l, "width_m": width}
    if law == "rotational":
        rec["break_shear_weight"] = weight
    return rec | {
        "sigma_c_pa": sigma_c,
        "g_j_m2": g,
        "g_over_gc": g / cfg.fracture.grain_energy_j_m2,
    }
