"""``gelfem compare`` on a scene with ``[[electrodes]]``: the columns of the electrodes and of
a strip's bending, side by side.

Only the levels that take electrodes run such a scene (the others are skipped with their
reason). Each run's row gets, from its summary at the final time, every electrode's
potential (V), current (A/m in 2D, A in 3D) and charge passed, the cell voltage (the first
electrode's potential minus the last one's) and a strip's tip deflection and curvatures.
The rows are compared with the chemo-electric level (the Debye-resolved fixed domain), else
the first level that ran with electrodes (``electrode_reference``): ``diff_voltage`` is the
relative difference of the cell voltage.
"""

from __future__ import annotations

import math

ELECTRODE_KEYS = ("potential", "current", "charge")
STRIP_KEYS = ("tip_deflection", "curvature", "mean_curvature")


def values(summary: dict) -> dict:
    """The electrode and strip columns of a run's summary (empty without them)."""
    out: dict = {}
    found = summary.get("electrodes") or {}
    for name, e in found.items():
        for key in ELECTRODE_KEYS:
            out[f"{name}_{key}"] = e.get(key)
    potentials = [e.get("potential") for e in found.values()]
    if len(potentials) >= 2 and None not in potentials:
        out["voltage"] = potentials[0] - potentials[-1]
    for key in STRIP_KEYS:
        if key in (summary.get("strip") or {}):
            out[key] = summary["strip"][key]
    return out


REFERENCE = "chemo-electric"


def add_diffs(table: list[dict]) -> None:
    """``electrode_reference`` and ``diff_voltage`` of every row against the chemo-electric
    row, else the first row that ran with electrodes."""
    ran = [r for r in table if r.get("voltage") is not None]
    ref = next((r for r in ran if r["level"] == REFERENCE), ran[0] if ran else None)
    if ref is None:
        return
    for r in table:
        if r.get("voltage") is not None and r is not ref:
            r["electrode_reference"] = ref["level"]
            r["diff_voltage"] = abs(r["voltage"] - ref["voltage"]) / max(abs(ref["voltage"]), 1e-300)


def columns(table: list[dict]) -> list[str]:
    """The electrode and strip columns present in the rows, in a fixed order."""
    names = sorted({k for r in table for k in r if k.startswith("electrode") and k != "electrode_reference"})
    names += [
        k
        for k in ("voltage", *STRIP_KEYS, "electrode_reference", "diff_voltage")
        if any(k in r for r in table)
    ]
    return names


def text_cells(row: dict) -> list[str]:
    """The text table's cells: cell voltage and tip deflection ("" without them)."""

    def num(v):
        return "" if v is None or (isinstance(v, float) and math.isnan(v)) else format(v, ".5g")

    return [num(row.get("voltage")), num(row.get("tip_deflection"))]
