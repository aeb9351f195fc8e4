"""The rotational law's free choices, measured: the bending stiffness kb (its effect on the
shear-wave speed and on the time step) and the surface bonds' constants (the static E of
porous samples against the seed law's exact FE value).

    python scripts/studies/rotational_constants.py > docs/results/rotational_constants.json

Per bending ratio kb / (ks l²) in 0, 1/12, 1: the stability bound (network.stable_dt, the
Gershgorin bound), the true limit 2 / ω_max of a dense periodic patch (mass-weighted
Hessian with the spin modes, statics.max_frequency) and c_T from a 10 m/s transverse
piston on a 300 x 5.2 µm dense strip (the half-amplitude point between 30 % and 60 % of
the strip). Per porosity (0, 2, 5 %; 60 x 40 µm, 4 µm voids, one grain): E from
statics.uniaxial_tension under each law (10 % leaves loose particles in this small
strip: the seed law's solve is singular). One JSON record per line.
"""

from __future__ import annotations

import json

import numpy as np

from lsmshock.config import load_config
from lsmshock.loading import wave_speeds
from lsmshock.sample import build_sample
from lsmshock.solver import Simulation
from lsmshock.statics import max_frequency, uniaxial_tension

ROT = "model.law=rotational"


def shear_front_speed(ratio: float) -> tuple[float, float]:
    """(c_T measured, c_T of the continuum), m/s."""
    cfg = load_config(
        None,
        ["lattice.length_m=300e-6", "lattice.width_m=5.2e-6", "grains.enabled=false",
         "loading.velocity_m_s=10", ROT, f"model.bending_ratio={ratio}"],
    )  # fmt: skip
    sim = Simulation(build_sample(cfg)[0], cfg)
    sim.drive.set_velocity([0.0, 10.0])
    _, c_t = wave_speeds(cfg)
    steps = round(90e-6 / c_t / sim.dt_s)
    col = sim.sample.lattice_col
    count = np.maximum(np.bincount(col), 1)
    x = np.bincount(col, sim.net.reference_m[:, 0]) / count
    fronts = []
    for _ in range(2):
        sim.advance(steps)
        v = np.bincount(col, sim.state.v[:, 1]) / count
        k = int(np.argmax(v < 5.0))
        fronts.append(
            (sim.time_s, x[k - 1] + (5.0 - v[k - 1]) * (x[k] - x[k - 1]) / (v[k] - v[k - 1]))
        )
    (t1, x1), (t2, x2) = fronts
    return (x2 - x1) / (t2 - t1), c_t


def main() -> None:
    for ratio in (0.0, 1 / 12, 1.0):
        cfg = load_config(
            None,
            ["lattice.length_m=12e-6", "lattice.width_m=12e-6", "grains.enabled=false", ROT,
             f"model.bending_ratio={ratio}"],
        )  # fmt: skip
        sim = Simulation(build_sample(cfg)[0], cfg)
        exact = 2.0 / max_frequency(sim.net)
        c_t, c_t_continuum = shear_front_speed(ratio)
        rec = {"bending_ratio": ratio, "dt_bound_s": sim.dt_bound_s, "dt_exact_s": exact}
        rec |= {"bound_over_exact": sim.dt_bound_s / exact, "c_t_m_s": c_t}
        rec |= {"c_t_continuum_m_s": c_t_continuum, "c_t_error": c_t / c_t_continuum - 1}
        print(json.dumps(rec), flush=True)
    seed_dense = load_config(
        None, ["lattice.length_m=12e-6", "lattice.width_m=12e-6", "grains.enabled=false"]
    )
    seed = Simulation(build_sample(seed_dense)[0], seed_dense)
    print(json.dumps({"seed_dt_bound_s": seed.dt_bound_s,
                      "seed_dt_exact_s": 2.0 / max_frequency(seed.net)}), flush=True)  # fmt: skip
    for porosity in (0.0, 0.02, 0.05):
        sets = ["lattice.length_m=60e-6", "lattice.width_m=40e-6", "grains.enabled=false",
                f"voids.porosity={porosity}", "voids.diameter_m=4e-6",
                "voids.tolerance=0.01"]  # fmt: skip
        rec = {"porosity": porosity}
        for law in ("seed", "rotational"):
            cfg = load_config(None, [*sets, f"model.law={law}"])
            rec[f"{law}_youngs_pa"] = uniaxial_tension(build_sample(cfg)[0], cfg, 1e-3)[
                "youngs_modulus_pa"
            ]
        rec["rotational_over_seed"] = rec["rotational_youngs_pa"] / rec["seed_youngs_pa"]
        print(json.dumps(rec), flush=True)


if __name__ == "__main__":
    main()
