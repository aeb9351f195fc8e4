"""The speed-accuracy trade of a scene: one knob at a time against a fine reference
(scripts/studies/tradeoff.py runs it). Here: the figures compared, the variants as --set lists,
and the errors and costs against the reference, from a table of measured figures.
"""

from __future__ import annotations

import math

import pandas as pd

METRICS = {
    "precursor_speed_m_s": ("waves", "precursor_speed_m_s"),
    "deformation_speed_m_s": ("waves", "deformation_speed_m_s"),
    "hel_pa": ("waves", "hel_pa"),
    "hugoniot_stress_pa": ("waves", "hugoniot_stress_pa"),
    "shielded_length_m": ("summary", "shielded_length_m"),
    "mean_damage": ("summary", "mean_damage"),
}


def variants(frame_s: float) -> dict[str, list[str]]:
    """name -> --set overrides on top of the base (the reference has none)."""
    return {
        "reference": [],
        "spacing_2um": ["lattice.spacing_m=2e-6"],
        "spacing_4um": ["lattice.spacing_m=4e-6"],
        "dt_0.5": ["run.dt_safety=0.5"],
        "dt_0.9": ["run.dt_safety=0.9"],
        "absorbing": ["loading.trap_length_m=0", 'loading.right_boundary="absorbing"'],
        "no_friction": ["contact.friction=0"],
        "friction_cap_0.2": ["contact.friction_cap_time=0.2"],
        "frames_x2": [f"output.frame_interval_s={2 * frame_s:g}"],
    }


def recommended(frame_s: float) -> dict[str, list[str]]:
    """The README's settings short of the reference, measured as the variants are (several
    knobs each): a quick look (2 µm lattice, dt 0.9 x the bound, absorbing end, frames half
    as often) and production (1 µm, dt 0.9 x the bound, absorbing end)."""
    cheap_end = ["loading.trap_length_m=0", 'loading.right_boundary="absorbing"']
    return {
        "quick_look": [
            "lattice.spacing_m=2e-6",
            "run.dt_safety=0.9",
            *cheap_end,
            f"output.frame_interval_s={2 * frame_s:g}",
        ],
        "production": ["run.dt_safety=0.9", *cheap_end],
    }


def errors(table: pd.DataFrame) -> pd.DataFrame:
    """Relative errors against the reference row, and cost relative to it."""
    ref = table.set_index("variant").loc["reference"]
    for key in METRICS:
        r = ref[key]
        ok = r is not None and not (isinstance(r, float) and math.isnan(r)) and r != 0
        table[f"err_{key}"] = [
            abs(v - r) / abs(r) if ok and v is not None and not pd.isna(v) else None
            for v in table[key]
        ]
    table["cost_vs_reference"] = table["wall_s"] / ref["wall_s"]
    errs = table[[f"err_{k}" for k in METRICS]].astype(float)
    table["max_error"] = errs.max(axis=1, skipna=True)
    # a figure the reference has and the variant lost (e.g. too few frames for a fit)
    had = [k for k in METRICS if ref[k] is not None and not pd.isna(ref[k])]
    table["lost_metrics"] = [
        " ".join(k for k in had if row[k] is None or pd.isna(row[k])) for _, row in table.iterrows()
    ]
    return table
