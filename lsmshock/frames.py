"""What one frame of frames.h5 holds: the fields, their on-disk specs, and how each is
taken from a Simulation. ``lsmshock run`` writes these; ``analyze`` reads them.
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass, replace
from typing import TYPE_CHECKING

import numpy as np

from lsmshock import observables as obs
from lsmshock.config import Config
from lsmshock.io.frames_h5 import FieldSpec, quantum_at_most

if TYPE_CHECKING:
    from lsmshock.solver import Simulation


@dataclass(frozen=True)
class FrameField:
    spec: FieldSpec
    doc: str
    take: Callable[[Simulation], np.ndarray]


FIELDS: dict[str, FrameField] = {
    "position_m": FrameField(
        FieldSpec(2, np.float32, "m"), "current position x0 + u", lambda s: s.positions()
    ),
    "velocity_m_s": FrameField(FieldSpec(2, np.float32, "m/s"), "velocity", lambda s: s.state.v),
    "stress_pa": FrameField(
        FieldSpec(3, np.float32, "Pa"),
        "virial stress (xx, yy, xy), tension positive (observables.stress)",
        lambda s: s.stress(),
    ),
    "damage": FrameField(
        FieldSpec(1, np.float32, "1"),
        "broken / initial bonds of the particle",
        lambda s: s.damage(),
    ),
    "bond_state": FrameField(
        FieldSpec(1, np.uint8, "bitmask"),
        "bit k set: the bond of slot k (direction 60° k) holds",
        lambda s: s.state.intact,
    ),
}
#: what the rotational law adds (model.law = "rotational")
SPIN: dict[str, FrameField] = {
    "rotation_rad": FrameField(
        FieldSpec(1, np.float32, "rad"), "particle rotation θ", lambda s: s.state.theta
    ),
    "angular_velocity_rad_s": FrameField(
        FieldSpec(1, np.float32, "rad/s"), "particle angular velocity ω", lambda s: s.state.omega
    ),
}
OPTIONAL: dict[str, FrameField] = {
    "bond_force_n": FrameField(
        FieldSpec(12, np.float32, "N"),
        "force on the particle from each slot's bond, (fx, fy) x 6 (output.bond_forces)",
        lambda s: obs.slot_forces(s.net, s.state).reshape(s.net.n, 12),
    ),
}


def resolutions(cfg: Config) -> dict[str, float]:
    """The resolution each quantised field is stored to (its unit), from ``[output]``:
    velocity and stress as set; ω at the velocity resolution over l/2 (a particle's rim
    speed), θ at output.rotation_resolution_rad. Positions, damage and bond states are
    stored as they are."""
    o = cfg.output
    return {
        "velocity_m_s": o.velocity_resolution_m_s,
        "stress_pa": o.stress_resolution_pa,
        "rotation_rad": o.rotation_resolution_rad,
        "angular_velocity_rad_s": o.velocity_resolution_m_s / (0.5 * cfg.lattice.spacing_m),
    }


def frame_fields(cfg: Config) -> dict[str, FrameField]:
    """The fields a run of ``cfg`` writes, in order, each spec with its quantum
    (io/frames_h5.py: the largest power of two within the field's resolution)."""
    out = dict(FIELDS)
    if cfg.model.law == "rotational":
        out |= SPIN
    if cfg.output.bond_forces:
        out["bond_force_n"] = OPTIONAL["bond_force_n"]
    for name, resolution in resolutions(cfg).items():
        if name in out:
            field = out[name]
            spec = replace(field.spec, quantum=quantum_at_most(resolution))
            out[name] = replace(field, spec=spec)
    return out
