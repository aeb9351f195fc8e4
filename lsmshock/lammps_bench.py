"""LAMMPS bond-updates per second on a 2-D triangular lattice: the reference that
lsmshock's benchmark (scripts/bench_solver.py) reports its rate against; the command
line is scripts/bench_lammps.py.

What it measures
----------------
bond_updates_per_s = n_bonds * steps / loop_time_s for LAMMPS integrating a 2-D triangular
(hexagonal) spring lattice struck by a slow piston, so that lsmshock's benchmark can report
its own rate as a ratio against LAMMPS measured in the same run on the same machine.

* ``n_bonds`` is read from LAMMPS's ``Added N bonds, new total = N`` log line.
* ``loop_time_s`` is read from the ``Loop time of X on N procs for S steps`` line of the timed
  run only; a warm-up run precedes it and is not counted.

The set-up (LJ units, mass 1, spring stiffness 1, nearest-neighbour distance 1)
-------------------------------------------------------------------------------
``units lj``, ``dimension 2``, ``boundary f p p``, ``atom_style bond`` (``bpm/sphere`` for
bpm/rotational), ``lattice hex`` scaled so that the nearest-neighbour distance is 1.
``n_rows`` rows of ``n_cols`` sites each run along x (rows sqrt(3)/2 apart, odd rows shifted
by 1/2), so there are exactly ``n_cols * n_rows`` particles; y is periodic, hence ``n_rows``
must be even.  Bonds come from ``create_bonds many all all 1 0.99 1.01`` (6 per interior
particle, (3 n_cols - 2) n_rows in all).  The three leftmost columns are a piston driven by
``fix move linear`` at 0.01 (about 1 % of the sound speed, far below breaking); the rest is
integrated with ``fix nve`` (``fix nve/bpm/sphere disc`` for bpm/rotational); ``fix
enforce2d`` on all.  Time step 0.1 (the highest lattice frequency is below sqrt(12), so
omega * dt < 0.35, well inside velocity-Verlet stability).  Thermo output only at the start
and end of each run.

* ``bond_style="bpm/spring"``: ``bond_style bpm/spring`` (K 1, break strain 0.1, damping 0.1,
  breaking on) with ``pair_style bpm/spring`` (K 1, cutoff 1, damping 0.1) for contact,
  ``special_bonds lj 0 1 1 coul 1 1 1`` (BPM keeps bonded pairs in the neighbour list and
  zeroes their pair force), ``newton on off`` (BPM with breaking requires Newton bond off),
  ``comm_modify vel yes cutoff 1.5``, ``neighbor 0.3 bin``.
* ``bond_style="harmonic"`` (reference, no BPM): ``bond_style harmonic`` (K 0.5, i.e. spring
  stiffness 1, r0 1) with ``pair_style zero 1.0`` (no pair force; bonded pairs excluded from
  the neighbour list by the default ``special_bonds`` 0 0 0), LAMMPS's default ``newton on``,
  ``neighbor 0.3 bin``.
* ``bond_style="bpm/rotational"`` (BPM with shear springs and particle rotations, the
  comparison for lsmshock's rotational law): ``atom_style bpm/sphere`` (radius, omega,
  torque, orientation and bonds) with ``set type 1 diameter 1.0`` and ``set type 1 mass 1.0``
  (it has per-atom mass only), ``bond_style bpm/rotational`` (defaults: breaking and
  smoothing on) with ``bond_coeff 1 1.0 0.5 0.04 0.04 1.0 1.0 1.0 1.0 0.1 0.1 0.01 0.01``:
  stiffness kr 1, ks 0.5, kt 0.04, kb 0.04 (kb about ks l^2 / 12; no twist in 2-D), critical
  force or torque 1 for each of normal, shear, twist and bending (the piston only compresses
  the lattice in a run, so nothing breaks even at 0.001; frc / kr = 1 keeps LAMMPS's bond
  communication estimate at r0), damping gamma_n 0.1 (as bpm/spring), gamma_s 0.1,
  gamma_r 0.01, gamma_t 0.01; ``fix nve/bpm/sphere disc`` (disc inertia m d^2 / 8, integrates
  the orientation) instead of ``fix nve``; contact pair style, special bonds, ``newton on
  off``, ``comm_modify vel yes cutoff 1.5`` (the style needs ghost velocities) and neighbour
  settings as for bpm/spring.  LAMMPS warns "Bond style bpm/rotational not intended for 2d
  use": with ``fix enforce2d`` every spin is about z, which the bond frame turns into bending
  and shear (twist stays 0); dt 0.1 is stable (3000 undamped steps from random spins: no
  growth).

LAMMPS itself
-------------
``pip install "lammps[mpi]==2025.7.22.4.0"`` into its own virtual environment (never the
project's), created on first use at ``$LSMSHOCK_LAMMPS_VENV`` or
``~/.cache/lsmshock-bench/lammps-venv``.  The ``lmp`` binary is ``<site-packages>/lammps/lmp``
and needs the venv's ``lib/`` (MPICH's ``libmpi.so.12``) on ``LD_LIBRARY_PATH``; the
installation is checked with ``lmp -h`` (BPM package and the styles used must be listed).
``ranks > 1`` runs under the MPICH ``mpiexec`` (Hydra) that the ``mpich`` wheel puts in the
venv's ``bin/``.  Each run works in a temporary directory that is removed afterwards.

From Python (only the standard library is imported)::

    from lsmshock.lammps_bench import lammps_rate
    lammps_rate(1000, 1000, steps=1000, ranks=2)
    lammps_rate(1000, 1000, steps=1000, ranks=2, bond_style="bpm/rotational")
"""

from __future__ import annotations

import glob
import math
import os
import re
import subprocess
import sys
import tempfile
import time
from pathlib import Path

LAMMPS_REQUIREMENT = "lammps[mpi]==2025.7.22.4.0"
DEFAULT_VENV = Path.home() / ".cache" / "lsmshock-bench" / "lammps-venv"
VENV_ENV_VAR = "LSMSHOCK_LAMMPS_VENV"
BOND_STYLES = ("bpm/spring", "harmonic", "bpm/rotational")

PISTON_COLUMNS = 3
PISTON_VELOCITY = 0.01
TIMESTEP = 0.1
X_MARGIN = 2.0  # free space left and right of the lattice inside the fixed-x box

MARKER = ".lsmshock-bench-installed"
_STYLE_NEEDS = {
    "bpm/spring": ("BPM", "bpm/spring", "enforce2d"),
    "harmonic": ("harmonic", "zero", "enforce2d"),
    "bpm/rotational": (
        "BPM",
        "bpm/sphere",
        "bpm/rotational",
        "bpm/spring",
        "nve/bpm/sphere",
        "enforce2d",
    ),
}


def _log(msg: str) -> None:
    print(f"[bench_lammps] {msg}", file=sys.stderr, flush=True)


def venv_dir() -> Path:
    """The LAMMPS venv folder: $LSMSHOCK_LAMMPS_VENV or ~/.cache/lsmshock-bench/lammps-venv."""
    env = os.environ.get(VENV_ENV_VAR)
    return Path(env).expanduser() if env else DEFAULT_VENV


def _venv_python(venv: Path) -> Path:
    return venv / "bin" / "python"


def find_lmp(venv: Path) -> Path | None:
    hits = sorted(glob.glob(str(venv / "lib" / "python3*" / "site-packages" / "lammps" / "lmp")))
    if hits:
        return Path(hits[0])
    py = _venv_python(venv)
    if not py.exists():
        return None
    # find_spec does not execute the package (importing it would load liblammps.so)
    code = "import importlib.util as u; print(u.find_spec('lammps').submodule_search_locations[0])"
    res = subprocess.run([str(py), "-c", code], capture_output=True, text=True)
    if res.returncode != 0:
        return None
    lmp = Path(res.stdout.strip()) / "lmp"
    return lmp if lmp.exists() else None


def _run_env(venv: Path) -> dict[str, str]:
    env = dict(os.environ)
    lib = str(venv / "lib")
    old = env.get("LD_LIBRARY_PATH")
    env["LD_LIBRARY_PATH"] = f"{lib}:{old}" if old else lib
    env["PATH"] = f"{venv / 'bin'}:{env.get('PATH', '')}"
    env["OMP_NUM_THREADS"] = "1"  # one thread per MPI rank; the BPM styles have no OpenMP
    env.pop("PYTHONPATH", None)
    return env


def _lmp_help(lmp: Path, venv: Path) -> str:
    res = subprocess.run(
        [str(lmp), "-h"], capture_output=True, text=True, env=_run_env(venv), timeout=120
    )
    if res.returncode != 0 or "Large-scale Atomic/Molecular" not in res.stdout:
        raise RuntimeError(
            f"'{lmp} -h' failed (rc {res.returncode}):\n{res.stdout[-2000:]}{res.stderr[-2000:]}"
        )
    return res.stdout


def installed_lmp(venv: Path | None = None) -> Path | None:
    """The ``lmp`` binary of ``venv`` (default ``venv_dir()``) if ``ensure_lammps``
    installed LAMMPS_REQUIREMENT there (its ``MARKER`` file says so), else None;
    installs nothing."""
    venv = venv_dir() if venv is None else Path(venv)
    marker = venv / MARKER
    if not marker.exists() or marker.read_text().strip() != LAMMPS_REQUIREMENT:
        return None
    return find_lmp(venv)


def ensure_lammps(venv: Path | None = None) -> dict[str, str]:
    """Create the LAMMPS venv if needed, verify ``lmp -h``; return paths and version."""
    venv = venv_dir() if venv is None else Path(venv)
    lmp = installed_lmp(venv)
    if lmp is None:
        if not _venv_python(venv).exists():
            _log(f"creating venv {venv}")
            venv.parent.mkdir(parents=True, exist_ok=True)
            subprocess.run([sys.executable, "-m", "venv", str(venv)], check=True)
        _log(f"pip install {LAMMPS_REQUIREMENT!r} into {venv} (first use only)")
        subprocess.run(
            [str(_venv_python(venv)), "-m", "pip", "install", "-q", LAMMPS_REQUIREMENT],
            check=True,
        )
        lmp = find_lmp(venv)
        if lmp is None:
            raise RuntimeError(f"no lammps/lmp binary found in {venv} after installing")
    help_text = _lmp_help(lmp, venv)
    marker = venv / MARKER
    if not marker.exists() or marker.read_text().strip() != LAMMPS_REQUIREMENT:
        marker.write_text(LAMMPS_REQUIREMENT + "\n")
    first = next((ln for ln in help_text.splitlines() if ln.startswith("Large-scale")), "")
    mpiexec = venv / "bin" / "mpiexec"
    return {
        "venv": str(venv),
        "lmp": str(lmp),
        "mpiexec": str(mpiexec) if mpiexec.exists() else "",
        "version": first.split(" - ", 1)[-1].strip(),
        "help": help_text,
    }


def _check_styles(help_text: str, bond_style: str) -> None:
    words = set(help_text.split())
    missing = [w for w in _STYLE_NEEDS[bond_style] if w not in words]
    if missing:
        raise RuntimeError(f"this LAMMPS build lacks {missing} needed for {bond_style}")


def input_script(n_cols: int, n_rows: int, steps: int, warmup: int, bond_style: str) -> str:
    """The LAMMPS input for an n_cols x n_rows triangular lattice (rows along x)."""
    rho = 2.0 / math.sqrt(3.0)  # LJ reduced density giving nearest-neighbour distance 1
    dy = math.sqrt(3.0) / 2.0  # row spacing
    ylo = -dy / 2.0
    yhi = ylo + n_rows * dy  # periodic length: n_rows rows (n_rows even)
    xlo, xhi = -X_MARGIN, n_cols - 1 + X_MARGIN
    # sites: x = 0..n_cols-1 on even rows, 0.5..n_cols-0.5 on odd rows
    sxlo, sxhi = -0.25, n_cols - 0.25
    px = PISTON_COLUMNS - 0.25
    bpm = bond_style in ("bpm/spring", "bpm/rotational")
    rot = bond_style == "bpm/rotational"
    lines = [
        "units lj",
        "dimension 2",
        "boundary f p p",
        "atom_style bpm/sphere" if rot else "atom_style bond",
        "newton on off" if bpm else "newton on",
        "comm_modify vel yes cutoff 1.5" if bpm else "",
        f"lattice hex {rho:.17g}",
        f"region box block {xlo:.17g} {xhi:.17g} {ylo:.17g} {yhi:.17g} -0.5 0.5 units box",
        "create_box 1 box bond/types 1 extra/bond/per/atom 6 extra/special/per/atom 8",
        f"region solid block {sxlo:.17g} {sxhi:.17g} EDGE EDGE -0.5 0.5 units box",
        "create_atoms 1 region solid",
    ]
    if rot:  # per-atom radius and mass (bpm/sphere has no per-type mass)
        lines += ["set type 1 diameter 1.0", "set type 1 mass 1.0"]
    else:
        lines.append("mass 1 1.0")
    if bpm:
        lines += [
            # create_bonds needs 1-2 weights 0; BPM then needs coul 1 1 1 (see docstring)
            "special_bonds lj 0.0 1.0 1.0 coul 0.0 1.0 1.0",
            "pair_style bpm/spring",
            "pair_coeff 1 1 1.0 1.0 0.1",
            "create_bonds many all all 1 0.99 1.01",
            "special_bonds lj 0.0 1.0 1.0 coul 1.0 1.0 1.0",
        ]
        if rot:
            # kr ks kt kb, critical fr fs tau_t tau_b, damping gamma_n gamma_s gamma_r gamma_t
            lines += [
                "bond_style bpm/rotational",
                "bond_coeff 1 1.0 0.5 0.04 0.04 1.0 1.0 1.0 1.0 0.1 0.1 0.01 0.01",
            ]
        else:
            lines += ["bond_style bpm/spring", "bond_coeff 1 1.0 0.1 0.1"]
    else:
        lines += [
            "pair_style zero 1.0",
            "pair_coeff * *",
            "bond_style harmonic",
            "bond_coeff 1 0.5 1.0",
            "create_bonds many all all 1 0.99 1.01",
        ]
    lines += [
        "neighbor 0.3 bin",
        f"region pist block INF {px:.17g} EDGE EDGE -0.5 0.5 units box",
        "group piston region pist",
        "group mobile subtract all piston",
        "fix 1 mobile nve/bpm/sphere disc" if rot else "fix 1 mobile nve",
        f"fix 2 piston move linear {PISTON_VELOCITY} 0.0 0.0",
        "fix 3 all enforce2d",
        "compute nb all nbond/atom",
        "compute tb all reduce sum c_nb",
        "thermo_style custom step temp pe c_tb",
        "thermo 0",
        "thermo_modify norm no",
        f"timestep {TIMESTEP}",
    ]
    if warmup > 0:
        lines.append(f"run {warmup}")
    lines.append(f"run {steps}")
    return "\n".join(ln for ln in lines if ln) + "\n"


_ADDED_RE = re.compile(r"^\s*Added (\d+) bonds, new total = (\d+)", re.M)
_LOOP_RE = re.compile(
    r"^Loop time of ([0-9.eE+-]+) on (\d+) procs for (\d+) steps with (\d+) atoms", re.M
)
_SECTION_RE = re.compile(
    r"^(Pair|Bond|Neigh|Comm|Output|Modify|Other)\s*\|.*\|\s*([0-9.]+)\s*$", re.M
)


def _parse_log(log: str, steps: int, ranks: int) -> dict:
    added = _ADDED_RE.findall(log)
    loops = list(_LOOP_RE.finditer(log))
    if not added or not loops:
        raise RuntimeError("could not find 'Added N bonds' or 'Loop time' in the LAMMPS log")
    last = loops[-1]  # the timed run; the warm-up run's line comes before it
    loop_time = float(last.group(1))
    if int(last.group(3)) != steps or int(last.group(2)) != ranks:
        raise RuntimeError(f"unexpected last loop line: {last.group(0)!r}")
    n_bonds = int(added[-1][1])
    timed = log[loops[-2].end() if len(loops) > 1 else 0 : last.start()]
    # last thermo row of the timed run: step temp pe c_tb (c_tb counts each bond twice)
    rows = [ln.split() for ln in timed.splitlines()]
    rows = [r for r in rows if len(r) == 4 and r[0].isdigit()]
    bonds_end = round(float(rows[-1][3]) / 2) if rows else None
    tail = log[last.end() :]
    breakdown = {m.group(1): float(m.group(2)) for m in _SECTION_RE.finditer(tail)}
    return {
        "n_particles": int(last.group(4)),
        "n_bonds": n_bonds,
        "n_bonds_end": bonds_end,
        "loop_time_s": loop_time,
        "breakdown_pct": breakdown,
    }


def lammps_rate(
    n_cols: int,
    n_rows: int,
    steps: int = 1000,
    warmup: int = 100,
    ranks: int = 1,
    bond_style: str = "bpm/spring",
    timeout: float | None = None,
) -> dict:
    """Run LAMMPS on an n_cols x n_rows triangular lattice; return its bond-update rate.

    n_rows rows of n_cols particles each (rows along x), n_cols * n_rows particles in all;
    n_rows must be even (y is periodic); bond_style is one of BOND_STYLES ("bpm/spring",
    "harmonic", "bpm/rotational": the module docstring).  The result holds bond_style, ranks,
    n_particles, n_bonds, steps, loop_time_s (timed run only) and bond_updates_per_s
    = n_bonds * steps / loop_time_s, plus warmup, n_bonds_end (intact bonds at the end),
    breakdown_pct (LAMMPS's %total per section), wall_s, lammps_version and the command.
    """
    if bond_style not in BOND_STYLES:
        raise ValueError(f"bond_style must be one of {BOND_STYLES}, not {bond_style!r}")
    if n_cols < PISTON_COLUMNS + 2 or n_rows < 4 or n_rows % 2:
        raise ValueError("need n_cols >= 5 and an even n_rows >= 4 (y is periodic)")
    if steps < 1 or warmup < 0 or ranks < 1:
        raise ValueError("need steps >= 1, warmup >= 0, ranks >= 1")
    info = ensure_lammps()
    _check_styles(info["help"], bond_style)
    venv = Path(info["venv"])
    cmd = [info["lmp"], "-in", "in.bench", "-log", "log.lammps", "-screen", "none", "-nocite"]
    if ranks > 1:
        if not info["mpiexec"]:
            raise RuntimeError(f"no mpiexec in {venv / 'bin'}; is the mpich wheel installed?")
        cmd = [info["mpiexec"], "-n", str(ranks), *cmd]
    with tempfile.TemporaryDirectory(prefix="lsmshock-lammps-") as tmp:
        tmpdir = Path(tmp)
        (tmpdir / "in.bench").write_text(input_script(n_cols, n_rows, steps, warmup, bond_style))
        t0 = time.perf_counter()
        res = subprocess.run(
            cmd, cwd=tmp, env=_run_env(venv), capture_output=True, text=True, timeout=timeout
        )
        wall = time.perf_counter() - t0
        logfile = tmpdir / "log.lammps"
        log = logfile.read_text() if logfile.exists() else ""
        if res.returncode != 0:
            raise RuntimeError(
                f"LAMMPS failed (rc {res.returncode}): {' '.join(cmd)}\n"
                f"--- log tail ---\n{log[-3000:]}\n--- stdout/stderr ---\n"
                f"{res.stdout[-2000:]}{res.stderr[-2000:]}"
            )
    parsed = _parse_log(log, steps, ranks)
    if parsed["n_particles"] != n_cols * n_rows:
        raise RuntimeError(f"created {parsed['n_particles']} atoms, expected {n_cols * n_rows}")
    return {
        "bond_style": bond_style,
        "ranks": ranks,
        "n_cols": n_cols,
        "n_rows": n_rows,
        "n_particles": parsed["n_particles"],
        "n_bonds": parsed["n_bonds"],
        "n_bonds_end": parsed["n_bonds_end"],
        "steps": steps,
        "warmup": warmup,
        "loop_time_s": parsed["loop_time_s"],
        "bond_updates_per_s": parsed["n_bonds"] * steps / parsed["loop_time_s"],
        "breakdown_pct": parsed["breakdown_pct"],
        "wall_s": round(wall, 3),
        "lammps_version": info["version"],
        "command": " ".join(Path(c).name if i == 0 else c for i, c in enumerate(cmd)),
    }
