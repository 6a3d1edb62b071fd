"""The road's "speed effect" (§5.3, Figure 16) as a table.

Peak responses of the pavement to a constant load moving at steady speed, from the
closed-form moving-load solution (:func:`roadviz.pavement.moving_load_steady_state`),
normalised by the static (Hetényi) peak.
"""

from __future__ import annotations

import numpy as np
import polars as pl

from roadviz.pavement import moving_load_steady_state

#: Quantity → column of its peak (SI units in the name).
QUANTITIES = {
    "deflection": "peak_deflection_m",
    "strain": "peak_strain",
    "subgrade_stress": "peak_subgrade_stress_pa",
}


def moving_load_table(
    beam, speeds_mps, *, load_n: float = 4.0e4, contact_length_m: float | None = 0.2
) -> pl.DataFrame:
    """Peak deflection, bottom-fibre strain and subgrade stress under a moving load.

    Returns a frame with ``speed_mps`` and, per quantity, its peak (columns of
    :data:`QUANTITIES`) and ``peak_<quantity>_over_static``; the peaks are maxima over ``|ξ| ≤ 10/λ`` of the steady
    solution in the moving frame.
    """
    xi = np.linspace(-10.0 / beam.lam, 10.0 / beam.lam, 4001)
    rows = {"speed_mps": np.asarray(speeds_mps, float)}
    for q, column in QUANTITIES.items():
        static = (
            load_n
            * moving_load_steady_state(beam, q, 0.0, xi, contact_length_m=contact_length_m).max()
        )
        peaks = np.array(
            [
                load_n
                * moving_load_steady_state(beam, q, v, xi, contact_length_m=contact_length_m).max()
                for v in rows["speed_mps"]
            ]
        )
        rows[column] = peaks
        rows[f"peak_{q}_over_static"] = peaks / static
    return pl.DataFrame(rows)
