"""`gelfem bench SCENE --out DIR [--quick] [--stability]`: work-precision (error against wall
time, one curve per method, one point per setting) and the stability map of the solvers.

Writes DIR/work_precision.csv + .png and, with ``stability``, DIR/stability.csv + .png.
Every run is in this process (dolfinx imported and forms compiled once), serial."""

from __future__ import annotations

import csv
import math
import time
from pathlib import Path


def _write_csv(path: Path, columns, rows: list[dict]) -> None:
    with open(path, "w", newline="") as fh:
        w = csv.DictWriter(fh, fieldnames=list(columns), extrasaction="ignore")
        w.writeheader()
        for r in rows:
            w.writerow(
                {
                    k: (
                        ""
                        if v is None or (isinstance(v, float) and math.isnan(v))
                        else f"{v:.6g}"
                        if isinstance(v, float)
                        else v
                    )
                    for k, v in r.items()
                }
            )


def bench(
    scene, out: Path, quick: bool = False, stability: bool = False, log=print, only=None, grid=None
) -> dict:
    """Run the work-precision chart (and the stability map); return the paths written.
    ``only``: names of the methods to run; ``grid``: a ``stability.Grid`` instead of the
    default one."""
    from . import plots
    from .work_precision import COLUMNS, time_to, work_precision

    out = Path(out)
    out.mkdir(parents=True, exist_ok=True)
    t0 = time.perf_counter()
    rows = work_precision(scene, quick, log, only)
    written = {"work_precision_csv": out / "work_precision.csv"}
    _write_csv(written["work_precision_csv"], COLUMNS, [r.as_dict() for r in rows])
    written["work_precision_png"] = plots.work_precision_png(rows, out / "work_precision.png")
    log(f"work-precision: {len(rows)} rows in {time.perf_counter() - t0:.1f} s")
    for kind in ("cation_trajectory", "swelling_ratio_final"):
        reach = {m: time_to(rows, m, kind, 1e-3) for m in dict.fromkeys(r.method for r in rows)}
        reach = {m: t for m, t in reach.items() if math.isfinite(t)}
        if reach:
            log(
                f"  {kind} error 1e-3 first reached: "
                + ", ".join(f"{m} {t:.3g} s" for m, t in sorted(reach.items(), key=lambda kv: kv[1]))
            )
    if stability:
        from .stability import COLUMNS as SCOLS, stability as stability_map

        t1 = time.perf_counter()
        srows = stability_map(scene, quick, log, grid)
        written["stability_csv"] = out / "stability.csv"
        _write_csv(written["stability_csv"], SCOLS, srows)
        written["stability_png"] = plots.stability_png(srows, out / "stability.png")
        log(f"stability: {len(srows)} rows in {time.perf_counter() - t1:.1f} s")
    return written
