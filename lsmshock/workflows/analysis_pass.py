"""The frame pass of ``lsmshock analyze``: what a run does not change (``RunStatic``) and
one streaming pass over its frames, one frame in memory at a time (``stream``).

Per frame: the y-averaged profile (``analysis.profiles``), crack counts and fragments
(``analysis.damage``), the void free areas (``analysis.voids``), the gauge readings; at the
map frames (``analysis.map_times_s``) also the maps and the export. The tables and the
summary are made from what it returns (``workflows/analyze.py``).

A rotational-law run's frames also hold ``rotation_rad`` and ``angular_velocity_rad_s``
(frames.py SPIN): the pass reads them at the map frames, for the spin map under the
relative velocity and for the export's per-particle columns; a seed-law run has neither.
"""

from __future__ import annotations

import dataclasses
from dataclasses import dataclass
from pathlib import Path

import numpy as np
import pandas as pd

from lsmshock.analysis import damage as dmg
from lsmshock.analysis import fields, gauges, profiles
from lsmshock.analysis import voids as vds
from lsmshock.config import Config
from lsmshock.frames import FIELDS, SPIN
from lsmshock.io.frames_h5 import field_specs, frame_times, iter_frames, read_frame
from lsmshock.io.network_h5 import read_network
from lsmshock.io.sample_h5 import read_sample
from lsmshock.network import build_network
from lsmshock.sample import Sample
from lsmshock.sample.lattice import REGION_SAMPLE
from lsmshock.schema import ConfigError

FRAME_FIELDS = list(FIELDS)  # the fields every run writes (frames.py)
SPIN_FIELDS = list(SPIN)  # what a rotational-law run adds: θ (rad), ω (rad/s)


def spin_fields(path: Path) -> list[str]:
    """The spin fields the run at ``path`` stored: SPIN_FIELDS for a rotational-law run,
    none for a seed-law run (the frames are the truth, not the config)."""
    held = field_specs(path / "frames.h5")
    return [name for name in SPIN_FIELDS if name in held]


@dataclass(frozen=True, eq=False)
class RunStatic:
    """What does not change during a run, as the analyses need it (SI units)."""

    cfg: Config
    sample: Sample
    x0: np.ndarray  # (n, 2) initial positions
    region: np.ndarray  # (n,) uint8
    in_sample: np.ndarray  # (n,) bool: region 0
    neighbour: np.ndarray  # (n, 6) int32
    intact0: np.ndarray  # (n,) uint8
    slot_class: np.ndarray  # (n, 6) uint8
    length_m: float
    width_m: float
    spacing_m: float
    area_m2: float


def check_against_sample(cfg: Config, st: RunStatic) -> None:
    """ConfigError for [analysis] values that do not fit this run's sample."""
    a, problems = cfg.analysis, []
    x0 = st.x0[st.in_sample, 0]
    for i, g in enumerate(a.gauges_x_m):
        if not x0.min() <= g <= x0.max():
            problems.append(
                (
                    f"analysis.gauges_x_m[{i}]",
                    f"got {g:g} m; a gauge must lie in the sample, "
                    f"{x0.min():g} <= x <= {x0.max():g} m",
                )
            )
    span = float(st.x0[:, 0].max() - st.x0[:, 0].min())
    if a.profile_bin_m > span / 4:
        problems.append(
            (
                "analysis.profile_bin_m",
                f"got {a.profile_bin_m:g} m; a profile needs at least 4 bins over the "
                f"scene ({span:g} m long): use <= {span / 4:g} m",
            )
        )
    if problems:
        raise ConfigError(problems, "[analysis]")


def load_static(path: Path, cfg: Config) -> RunStatic:
    """What the run at ``path`` stepped: its sample and its network.h5 (a run directory
    written before network.h5 existed gets the network rebuilt from the sample and the
    config, as the run built it)."""
    sample = read_sample(path / "sample.h5")
    stored = path / "network.h5"
    net = read_network(stored) if stored.is_file() else build_network(sample, cfg)
    bid = net.bond_id
    slot_class = np.where(bid >= 0, sample.bond_class[np.maximum(bid, 0)], 0).astype(np.uint8)
    return RunStatic(
        cfg=cfg,
        sample=sample,
        x0=sample.position_m,
        region=sample.region,
        in_sample=sample.region == REGION_SAMPLE,
        neighbour=net.neighbour,
        intact0=net.intact0,
        slot_class=slot_class,
        length_m=sample.length_m,
        width_m=sample.width_m,
        spacing_m=sample.spacing_m,
        area_m2=net.area_m2,
    )


def nearest_frames(times: np.ndarray, wanted: tuple[float, ...] | list[float]) -> list[int]:
    """Index of the frame nearest to each wanted time, in order, without repeats."""
    out: list[int] = []
    for t in wanted:
        k = int(np.argmin(np.abs(times - t)))
        if k not in out:
            out.append(k)
    return out


def map_frames(cfg: Config, times: np.ndarray) -> list[int]:
    a = cfg.analysis
    wanted = list(a.map_times_s) or [*a.profile_times_s, float(times[-1])]
    return sorted(nearest_frames(times, wanted))


def gauge_positions(cfg: Config, length_m: float) -> list[float]:
    g = cfg.analysis.gauges_x_m
    return list(g) if g else [0.25 * length_m, 0.5 * length_m, 0.75 * length_m]


def velocity_window(cfg: Config, st: RunStatic) -> tuple[float, float, float, float]:
    """(x0, x1, y0, y1) of the relative-velocity map in INITIAL positions (the window
    follows its material); default: a 100 µm square at the impact face."""
    w = cfg.analysis.velocity_window_m
    if w:
        return tuple(w)  # type: ignore[return-value]
    side = min(100e-6, st.width_m, st.length_m)
    return (0.0, side, 0.0, side)


def _velocity_map(pos, vel, st: RunStatic, omega=None) -> tuple[tuple, tuple, tuple | None]:
    """(X, Y, U, V) of the sample particles that started in the window, the window moved
    by their mean displacement (where that material is now), and, given their angular
    velocities ``omega`` (n,) rad/s, the spin map on the same cells (fields.cell_mean:
    (mean ω (ny, nx), the cells' extent)); None without."""
    a = st.cfg.analysis
    x0, x1, y0, y1 = velocity_window(st.cfg, st)
    yy = np.mod(st.x0[:, 1] - y0, st.width_m) + y0
    sel = st.in_sample & (st.x0[:, 0] >= x0) & (st.x0[:, 0] < x1) & (yy < y1)
    if not sel.any():
        raise ConfigError(
            [("analysis.velocity_window_m", f"holds no sample particle: {[x0, x1, y0, y1]}")]
        )
    dx, dy = np.mean(pos[sel] - st.x0[sel], axis=0)
    now = (x0 + dx, x1 + dx, y0 + dy, y1 + dy)
    quiver = fields.relative_velocity(
        pos[sel], vel[sel], now, a.velocity_cell_m, a.velocity_mean_cells, st.width_m
    )
    spin = None
    if omega is not None:
        spin = fields.cell_mean(pos[sel], omega[sel], now, a.velocity_cell_m, st.width_m)
    return quiver, now, spin


@dataclass
class MapFrame:
    """What the figures need of one map frame (float32, so several fit in memory)."""

    time_s: float
    x: np.ndarray
    y: np.ndarray
    damage: np.ndarray
    tau_max_pa: np.ndarray
    labels: np.ndarray  # fragment labels, −1 outside the sample
    keep: np.ndarray  # the 'fragments removed' view
    quiver: tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]
    quiver_window: tuple[float, float, float, float]  # where the window's material is now
    #: rotational law: (cell-mean ω (ny, nx) rad/s on the quiver's cells, their extent (m));
    #: None for a seed-law run
    spin: tuple[np.ndarray, tuple[float, float, float, float]] | None = None


def _map_frame(t, pos, vel, stress, damage, labels, sizes, st: RunStatic, omega=None) -> MapFrame:
    a = st.cfg.analysis
    f32 = np.float32
    quiver, window, spin = _velocity_map(pos, vel, st, omega)
    return MapFrame(
        time_s=t,
        x=pos[:, 0].astype(f32),
        y=pos[:, 1].astype(f32),
        damage=damage.astype(f32),
        tau_max_pa=fields.max_shear_stress(stress).astype(f32),
        labels=labels.astype(np.int32),
        keep=dmg.fragments_removed(labels, sizes, a.fragment_min_particles) & st.in_sample,
        quiver=quiver,
        quiver_window=window,
        spin=spin,
    )


def stream(path: Path, st: RunStatic, say, export) -> dict:
    """One pass over the frames; returns the per-frame collections. ``export(mf, pos, vel,
    stress, st, spin)`` is called at each map frame, ``spin`` the frame's SPIN fields as
    stored ({} for a seed-law run)."""
    a, l, W, L = st.cfg.analysis, st.spacing_m, st.width_m, st.length_m
    _, times = frame_times(path / "frames.h5")
    if a.end_time_s is not None:
        times = times[times <= a.end_time_s * (1 + 1e-9) + 1e-15]
        if not len(times):
            raise ConfigError([("analysis.end_time_s", "is before the first frame")])
    maps_at = set(map_frames(st.cfg, times))
    edges = profiles.profile_edges(
        float(st.x0[:, 0].min()) - 10 * l, float(st.x0[:, 0].max()) + 0.1 * L, a.profile_bin_m
    )
    centres0, diam = st.sample.void_center_m, st.sample.void_diameter_m
    rims = vds.rim_particles(st.x0, centres0, diam, W, 3 * l, mask=st.in_sample)
    gx = gauge_positions(st.cfg, L)
    members = gauges.gauge_members(st.x0, st.region, gx, a.gauge_half_width_m)
    sfs_edges = profiles.profile_edges(0.0, L, a.sfs_bin_m)
    out: dict = {"t": [], "sxx": [], "vx": [], "ux": [], "profiles": [], "cracks": []}
    out.update(sfs_edges=sfs_edges, sfs_damage=[])
    out["gauges"] = []
    out.update(collapse_history=[], maps=[], ratio0=None, times=times, x_bins=None)
    spin_names = spin_fields(path)
    for k, (step, t, fr) in enumerate(iter_frames(path / "frames.h5", FRAME_FIELDS)):
        if k >= len(times):  # past analysis.end_time_s
            break
        pos = fr["position_m"].astype(np.float64)
        vel = fr["velocity_m_s"].astype(np.float64)
        stress = fr["stress_pa"].astype(np.float64)
        damage = fr["damage"].astype(np.float64)
        state = fr["bond_state"]
        prof = profiles.wave_profile(
            pos[:, 0], stress, vel, damage, edges, W, st.area_m2, None, l, st.x0[:, 0]
        )
        out["x_bins"] = prof["x_m"]
        out["t"].append(t)
        out["sxx"].append(prof["sigma_xx_pa"])
        out["vx"].append(prof["vx_m_s"])
        out["ux"].append(prof["ux_m"])
        out["profiles"].append(
            pd.DataFrame({"time_s": t, **{c: prof[c] for c in PROFILE_COLUMNS[1:]}})
        )
        out["sfs_damage"].append(
            dmg.damage_by_segment(st.x0[:, 0], damage, sfs_edges, mask=st.in_sample)
        )
        cracks = dmg.crack_counts(st.neighbour, st.intact0, state, st.slot_class, st.in_sample)
        every = dmg.crack_counts(st.neighbour, st.intact0, state, st.slot_class)
        cracks["broken_bonds_all_regions"] = every["broken_bonds"]  # = series.csv's count
        labels, sizes = dmg.fragments(st.neighbour, state, st.in_sample)
        fs = dmg.fragment_stats(sizes, a.fragment_min_particles)
        row = {"time_s": t, "step": step, **cracks, "n_fragments": fs["n_fragments"]}
        row.update(largest_fragment=fs["largest"], n_large_fragments=fs["n_at_least_min_size"])
        out["cracks"].append(row)
        centres = vds.current_centres(pos, st.x0, rims, centres0)
        ratio = vds.free_area_ratio(pos, centres, diam, W, a.cover_radius * l, a.void_pixel * l)
        if out["ratio0"] is None:
            out["ratio0"] = ratio
        flags = vds.collapsed(out["ratio0"], ratio, a.collapse_threshold)
        out["collapse_history"].append({"time_s": t, "n_collapsed": int(flags.sum())})
        out["gauges"] += _gauge_rows(t, gx, members, pos, stress, vel, prof)
        if k in maps_at:
            # read at the map frames only (a few of the run's frames)
            spin = read_frame(path / "frames.h5", k, spin_names)[2] if spin_names else {}
            omega = spin.get("angular_velocity_rad_s")
            omega = None if omega is None else omega.astype(np.float64)
            mf = _map_frame(t, pos, vel, stress, damage, labels, sizes, st, omega)
            out["maps"].append(mf)
            export(mf, pos, vel, stress, st, spin)
        out["final"] = (pos, damage, labels, sizes, centres, ratio, flags)
        say(
            f"frame {k + 1}/{len(times)}  t = {t * 1e9:7.1f} ns  broken bonds "
            f"{cracks['broken_bonds']:,}  collapsed voids {int(flags.sum())}/{len(diam)}"
        )
    return out


PROFILE_COLUMNS = ["time_s", "x_m", "sigma_xx_pa", "sigma_yy_pa", "vx_m_s", "damage", "ux_m"]


def _gauge_rows(t, gx, members, pos, stress, vel, prof) -> list[dict]:
    """Gauge rows: the gauge material's current x and mean vx, and the macroscopic
    (area-averaged) stress of the profile at that x — what an embedded gauge reads; the
    particle mean would read the matrix stress, too high by 1/(1 − local porosity)."""
    r = gauges.gauge_readings(members, pos, stress, vel)
    x, sxx, syy = prof["x_m"], prof["sigma_xx_pa"], prof["sigma_yy_pa"]
    r = dataclasses.replace(
        r, sigma_xx_pa=np.interp(r.x_m, x, sxx), sigma_yy_pa=np.interp(r.x_m, x, syy)
    )
    return gauges.gauge_rows(t, gx, r)
