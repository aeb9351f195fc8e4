"""Which stress measure of each spring law is the linear continuum's C ε at finite strain?

    python scripts/studies/stress_measures.py > docs/results/stress_measures.jsonl

A dense periodic-in-y patch (30 x 24 um, one crystal) under homogeneous uniaxial strain
F = [[1 + ε, 0], [0, 1]] or simple shear F = [[1, γ], [0, 1]] (particles turned by −γ/2
under the rotational law), as tests/physics/test_stress.py sets it up. The code's
per-particle stress (``Simulation.stress``: the virial per reference area, the Kirchhoff
stress τ) is averaged over the interior particles and turned into Cauchy's σ = τ / J and
the nominal P = τ F⁻ᵀ. Each is compared with C ε of the small-strain tensor ε = sym(F) − I
(λ, μ of the config, plane stress): the largest component's difference over the largest
component of C ε. For shear also the normal stresses over σxy, and Rivlin's ratio
(σxx − σyy) / (γ σxy), which is 1 for every isotropic elastic material in simple shear
(Rivlin's universal relation). docs/model.md §8a, "Which stress this is".
"""

from __future__ import annotations

import json

import numpy as np

from lsmshock.scenes import strained_patch
from lsmshock.springs import lame


def patch_stress(law: str, kind: str, strain: float) -> tuple[np.ndarray, np.ndarray, object]:
    """(interior mean of the code's stress as a 2x2 tensor (Pa), F, the config)."""
    sim, f, inner = strained_patch(law, kind, strain)
    s = sim.stress()[inner].mean(axis=0)
    return np.array([[s[0], s[2]], [s[2], s[1]]]), f, sim.cfg


def components(t: np.ndarray) -> np.ndarray:
    return np.array([t[0, 0], t[1, 1], 0.5 * (t[0, 1] + t[1, 0])])


def main() -> None:
    for law in ("seed", "rotational"):
        for kind in ("uniaxial", "shear"):
            for strain in (1e-5, 0.005, 0.02, 0.04):
                tau, f, cfg = patch_stress(law, kind, strain)
                lam, mu = lame(
                    cfg.material.youngs_modulus_pa, cfg.material.shear_modulus_pa, "stress"
                )
                e = 0.5 * (f + f.T) - np.eye(2)
                linear = components(lam * np.trace(e) * np.eye(2) + 2 * mu * e)
                scale = np.abs(linear).max()
                measures = {
                    "kirchhoff": tau,
                    "cauchy": tau / np.linalg.det(f),
                    "nominal": tau @ np.linalg.inv(f).T,
                }
                row = {"law": law, "kind": kind, "strain": strain}
                row["stress_pa"] = components(tau).tolist()
                row["c_eps_pa"] = linear.tolist()
                for name, t in measures.items():
                    row[f"{name}_off_c_eps"] = float(np.abs(components(t) - linear).max() / scale)
                if kind == "shear":
                    s = components(tau)
                    row["sxx_over_sxy"] = float(s[0] / s[2])
                    row["syy_over_sxy"] = float(s[1] / s[2])
                    row["rivlin_ratio"] = float((s[0] - s[1]) / (strain * s[2]))
                print(json.dumps(row), flush=True)


if __name__ == "__main__":
    main()
