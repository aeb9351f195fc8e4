"""Toughness of each spring law at one bond threshold: the first tip-break load of a
centre-cracked dense strip in tension as G / G_c (lsmshock/griffith.py says how), for the
seed law and the rotational law at w = 1/4 (the default: the shear term the seed law's)
and w = 1 (its whole shear energy), at crack half-lengths 6 l and 12 l.

    python scripts/studies/griffith.py > docs/results/griffith.json

The break onset under uniaxial compression (tests/physics/test_rotational_law.py) is the
other calibration measure (docs/rotational-law.md, "Calibration").
"""

from __future__ import annotations

import json

from lsmshock.griffith import griffith_record

#: (law, model.break_shear_weight) of each row, and the crack half-lengths (spacings)
CASES = (("seed", 0.25), ("rotational", 0.25), ("rotational", 1.0))
CRACKS = (6, 12)


def main() -> None:
    for law, weight in CASES:
        for a_l in CRACKS:
            print(json.dumps(griffith_record(law, weight, a_l)), flush=True)


if __name__ == "__main__":
    main()
