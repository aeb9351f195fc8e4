"""The ``[analysis]`` section: what ``lsmshock analyze`` measures and how (docs/model.md §8).

Kept apart from config.py because it is read from a run directory's resolved config, with
``--set analysis.*`` applied at analysis time; a run ignores it.
"""

from __future__ import annotations

from dataclasses import dataclass

from lsmshock.schema import key


@dataclass(frozen=True)
class Analysis:
    profile_bin_m: float = key(
        2e-6,
        "x-bin width of the y-averaged wave profiles (docs/model.md §8: 2-5 l)",
        unit="m",
        gt=0,
    )
    profile_times_s: tuple[float, ...] = key(
        (130e-9, 240e-9, 350e-9),
        "times of the profile figure (nearest frame; the source's Fig. 11c times)",
        unit="s",
        ge=0,
    )
    map_times_s: tuple[float, ...] = key(
        (),
        "times of the damage, shear-stress, fragment and velocity maps and of the OVITO "
        "export (nearest frame); empty: the profile times and the last frame",
        unit="s",
        ge=0,
    )
    front_smoothing_m: float = key(
        6e-6, "moving-average length applied to the profile before front detection", unit="m", gt=0
    )
    front_window_m: float = key(
        10e-6,
        "half-width h of the jump s(x - h) - s(x + h) that locates a front",
        unit="m",
        gt=0,
    )
    front_min_jump_fraction: float = key(
        0.1,
        "a front is a jump of at least this fraction of the run's peak compressive stress",
        gt=0,
        lt=1,
    )
    hugoniot_window_m: float = key(
        30e-6,
        "length behind the deformation front over which the Hugoniot state is taken",
        unit="m",
        gt=0,
    )
    sfs_damage_level: float = key(
        0.2,
        "the severely fractured state's front (the deformation wave, tracked by damage): "
        "the rear edge of the mean damage at this level or more, reached from the impact "
        "face across dips shorter than sfs_gap_m",
        gt=0,
        lt=1,
    )
    sfs_bin_m: float = key(
        1e-5, "x-bin (initial x) of the damage profiles the SFS front is found in", unit="m", gt=0
    )
    sfs_smoothing_m: float = key(
        5e-5,
        "running-mean length over those bins (a void diameter: a collapsed void is one step "
        "of the front)",
        unit="m",
        gt=0,
    )
    sfs_gap_m: float = key(
        1e-4,
        "the SFS region runs on across dips below sfs_damage_level shorter than this (two "
        "void diameters); a longer stretch ends it",
        unit="m",
        gt=0,
    )
    sfs_stall_m: float = key(
        5e-5,
        "the SFS front has stopped at the first frame after which it never gets further "
        "than this past where it is",
        unit="m",
        gt=0,
    )
    segment_m: float = key(
        1e-4, "x-segment length of the collapse ratio and the damage per segment", unit="m", gt=0
    )
    collapse_threshold: float = key(
        0.5,
        "a void is collapsed when its free area falls below this fraction of its initial free area",
        gt=0,
        lt=1,
    )
    cover_radius: float = key(
        0.6,
        "a point is covered by a particle closer than this x l (> 1/sqrt(3) = 0.577, the "
        "covering radius of the triangular lattice)",
        ge=0.58,
        le=2,
    )
    void_pixel: float = key(0.25, "pixel of the free-area raster, x l", gt=0, le=1)
    shield_collapse_level: float = key(
        0.5,
        "the shielded region is behind the segment edge that best splits the voids into "
        "collapsed in front and intact behind, at this collapse-ratio level (README)",
        gt=0,
        le=1,
    )
    shield_damage_level: float = key(
        0.05,
        "with too few voids: the same split on the mean damage per segment, at this level"
        " (almost intact: under 5 % of the bonds broken)",
        gt=0,
        le=1,
    )
    min_voids_for_collapse: int = key(
        5, "fewer voids than this: the shielded region is taken from the damage instead", ge=1
    )
    damage_grid_m: float = key(
        1e-5, "cell size of the gridded damage map (damage_grid.csv)", unit="m", gt=0
    )
    fragment_min_particles: int = key(
        200, "the 'fragments removed' view keeps fragments of at least this many particles", ge=1
    )
    gauges_x_m: tuple[float, ...] = key(
        (),
        "initial x of the virtual stress gauges (Lagrangian); empty: 1/4, 1/2 and 3/4 of the "
        "sample length",
        unit="m",
        ge=0,
    )
    gauge_half_width_m: float = key(
        2e-6, "a gauge averages the particles within this distance of its x", unit="m", gt=0
    )
    velocity_window_m: tuple[float, ...] = key(
        (),
        "x0, x1, y0, y1 of the relative-velocity map; empty: 100 um square at the impact face",
        unit="m",
    )
    velocity_cell_m: float = key(4e-6, "cell of the relative-velocity arrows", unit="m", gt=0)
    velocity_mean_cells: int = key(
        3, "local mean velocity over (2 n + 1)^2 cells around each arrow", ge=1, le=50
    )
    ovito: bool = key(True, "export the map frames as extended XYZ for OVITO")
    end_time_s: float | None = key(
        None,
        "analyse the frames up to this time only (the 'final' state is the frame nearest "
        "below it); unset: all frames",
        unit="s",
        ge=0,
    )


def check_analysis(a: Analysis) -> list[tuple[str, str]]:
    """Cross-field checks of the [analysis] section, as (dotted key, message)."""
    w = a.velocity_window_m
    if w and (len(w) != 4 or not (w[0] < w[1] and w[2] < w[3])):
        return [
            (
                "analysis.velocity_window_m",
                f"got {list(w)}; give [] or four values x0, x1, y0, y1 with x0 < x1, y0 < y1",
            )
        ]
    return []
