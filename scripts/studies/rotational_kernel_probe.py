"""The rotational bond kernel alone (kernels/rotational.py ``rotational_forces``) on a dense
lattice at rest and in a deformed, turned state, for the lsmshock on PYTHONPATH.

    for t in /tmp/base . /tmp/base .; do PYTHONPATH=$t python \
        scripts/studies/rotational_kernel_probe.py --threads 1; done

At rest (u = θ = 0, the state of most of scripts/bench_solver.py's dense scene, whose wave
has crossed a few rows when the timing starts) the math library's atan2 takes its fast
path for a zero argument; behind a shock every bond is strained and every particle has
turned, and it does not. "deformed" draws u ~ N(0, 1e-3 l) and θ ~ N(0, 1e-3 rad), no
bond breaking (thresholds infinite). Prints one JSON line: the kernel's best time of 15
calls in each state (ms) and ns per bond.
"""

from __future__ import annotations

import argparse
import json
import time

import numba
import numpy as np

from lsmshock.config import load_config
from lsmshock.kernels import rotational as kr
from lsmshock.loading import build_loading
from lsmshock.network import build_network
from lsmshock.sample.build import build_sample
from lsmshock.state import State

SCENE = [
    "grains.enabled=false",
    "voids.porosity=0",
    "loading.kind=flyer",
    "lattice.length_m=1e-3",
    "lattice.width_m=2.5e-4",
    "model.law=rotational",
]


def best_ms(fn, *args, repeat: int = 15) -> float:
    fn(*args)
    times = []
    for _ in range(repeat):
        t0 = time.perf_counter()
        fn(*args)
        times.append(time.perf_counter() - t0)
    return 1e3 * min(times)


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--threads", type=int, default=1)
    args = ap.parse_args(argv)
    numba.set_num_threads(args.threads)
    cfg = load_config(None, SCENE)
    sample, _ = build_sample(cfg)
    net = build_network(sample, cfg)
    state = State.initial(net, build_loading(sample, cfg))
    bonds = net.record._replace(thr2=np.full((1, 1), np.inf), uniform_thr=True)
    law, p = net.spring_law, state.particles
    rec = {"lsmshock": kr.__file__, "threads": args.threads, "n_particles": net.n}
    rec["n_bonds"] = net.n_bonds
    rec["rest_ms"] = best_ms(kr.rotational_forces, p, bonds, law, 1e-12)
    rng = np.random.default_rng(1)
    p.u[:] = rng.normal(0, 1e-3 * net.spacing_m, p.u.shape)
    p.theta[:] = rng.normal(0, 1e-3, net.n)
    rec["deformed_ms"] = best_ms(kr.rotational_forces, p, bonds, law, 1e-12)
    for key in ("rest", "deformed"):
        rec[f"{key}_ns_per_bond"] = 1e6 * rec[f"{key}_ms"] / net.n_bonds
    print(json.dumps(rec))
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
