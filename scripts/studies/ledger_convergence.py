"""How the energy left unaccounted in a shattering run falls with the step, under the
rotational law (which itself conserves energy through fracture, so what is left over is
integration error; negative: the ledger holds more than was put in).

    python scripts/studies/ledger_convergence.py > docs/results/ledger_convergence.jsonl

configs/small.toml (a 300 m/s flyer into a 9.3 % porous polycrystal) under the
rotational law for 30 ns at dt = 0.9, 0.45 and 0.225 x the stability bound, the friction
cap's time held at its default 0.9 x; one JSON line per step: unaccounted, dissipated
and fracture energy as fractions of the energy put in (docs/model.md §8b).
"""

from __future__ import annotations

import json
from pathlib import Path

from lsmshock.config import load_config
from lsmshock.sample import build_sample
from lsmshock.solver import Simulation

SMALL = Path(__file__).resolve().parents[2] / "configs" / "small.toml"
END_S = 3e-8


def main() -> None:
    for dt in (0.9, 0.45, 0.225):
        sets = ["model.law=rotational", f"run.dt_safety={dt}", f"run.duration_s={END_S}"]
        cfg = load_config(SMALL, sets)
        sim = Simulation(build_sample(cfg)[0], cfg)
        while sim.time_s < END_S:
            sim.advance(round(1e-9 / sim.dt_s))
        d = sim.diagnostics()
        put_in = d["work_done_j"] + d["initial_kinetic_energy_j"]
        rec = {"dt_safety": dt, "time_s": sim.time_s}
        for key in ("unaccounted_energy_j", "dissipated_energy_j", "fracture_energy_j"):
            rec[key.replace("_energy_j", "_fraction")] = d[key] / put_in
        print(json.dumps(rec), flush=True)


if __name__ == "__main__":
    main()
