"""In-process runs for the benchmarks: one scene -> (wall time, saved history), with the
solvers' progress lines silenced, the files in a temporary directory that is removed, and
the errors of a history against a reference history.

FE runs call the runner functions in this process (dolfinx and the forms are imported and
compiled once); DE and statistical runs are numpy only."""

from __future__ import annotations

import contextlib
import csv
import math
import os
import sys
import tempfile
import time
from dataclasses import dataclass
from pathlib import Path

import numpy as np

SHORT_RUN = 2.0  # s: runs shorter than this are timed as the best of 3


@dataclass(frozen=True)
class History:
    """What a run saved, by name: times (s) and per-quantity series."""

    t: np.ndarray
    series: dict  # quantity name -> array over t
    summary: dict


@contextlib.contextmanager
def quiet():
    """Silence stdout/stderr at the file-descriptor level (the runners print to the
    streams bound at import time and the JIT prints from C)."""
    sys.stdout.flush()
    sys.stderr.flush()
    saved = os.dup(1), os.dup(2)
    null = os.open(os.devnull, os.O_WRONLY)
    os.dup2(null, 1)
    os.dup2(null, 2)
    try:
        yield
    finally:
        sys.stdout.flush()
        sys.stderr.flush()
        os.dup2(saved[0], 1)
        os.dup2(saved[1], 2)
        for fd in (*saved, null):
            os.close(fd)


def run_once(scene) -> tuple[float, History]:
    """Run a scene into a temporary directory; (wall time, its history)."""
    with tempfile.TemporaryDirectory(prefix="gelfem-bench-") as tmp:
        import gelfem

        with quiet():
            t0 = time.perf_counter()
            summary = gelfem.run(scene, Path(tmp))
            wall = time.perf_counter() - t0
        return wall, read_history(Path(tmp) / "history.csv", scene, summary)


def timed(scene) -> tuple[float, History]:
    """Best of 3 for a run under SHORT_RUN seconds, else the one run (no warm-up here: the
    caller warms each method up once)."""
    wall, hist = run_once(scene)
    if wall < SHORT_RUN:
        wall = min([wall] + [run_once(scene)[0] for _ in range(2)])
    return wall, hist


def cation(scene) -> str:
    return next(sp.name for sp in scene.species if sp.z > 0)


def read_history(path: Path, scene, summary: dict) -> History:
    """Gel-centre cation (mol/m^3), gel-centre potential (V, the bath's far boundary is 0)
    and the swelling ratio where the run has one, from history.csv by column name."""
    if not path.is_file():
        return History(np.zeros(0), {}, summary)
    with open(path, newline="") as fh:
        rows = list(csv.reader(fh))
    head, data = rows[0], np.array([[float(v) for v in r] for r in rows[1:]], float)
    col = {name: data[:, k] for k, name in enumerate(head)}
    t = col["t [s]"]
    series = {}
    cat = cation(scene)
    if f"gel_centre_{cat} [mol/m^3]" in col:
        series["cation"] = col[f"gel_centre_{cat} [mol/m^3]"]
    elif "gel_centre_fixed [mol/m^3]" in col:  # DE: c+ = c- + c_A (electroneutral)
        anion = next(k for k in col if k.startswith("gel_centre_") and "fixed" not in k)
        series["cation"] = col[anion] + col["gel_centre_fixed [mol/m^3]"]
    if "gel_centre_psi [V]" in col:
        series["donnan_potential"] = col["gel_centre_psi [V]"]
    if "swelling_ratio" in col and np.all(np.isfinite(col["swelling_ratio"])):
        series["swelling_ratio"] = col["swelling_ratio"]
    return History(t, series, summary)


def relative(a, b) -> np.ndarray:
    return np.abs(np.asarray(a) - b) / np.maximum(np.abs(b), 1e-300)


def errors(hist: History, ref: History) -> dict:
    """{(quantity, "final"|"trajectory"): relative error}. Final: the last saved values.
    Trajectory: RMS over the run's saved times t > 0 of the relative error against the
    reference between its own saved times (monotone cubic in log t, so that the measure is
    not the reference's linear-interpolation error)."""
    from scipy.interpolate import PchipInterpolator

    out = {}
    for name, values in hist.series.items():
        if name not in ref.series:
            continue
        out[(name, "final")] = float(relative(values[-1], ref.series[name][-1]))
        keep = ref.t > 0
        if keep.sum() < 2:
            continue
        f = PchipInterpolator(np.log(ref.t[keep]), ref.series[name][keep])
        late = hist.t >= ref.t[keep][0]
        if late.any():
            e = relative(values[late], f(np.log(hist.t[late])))
            out[(name, "trajectory")] = float(math.sqrt(np.mean(e**2)))
    return out
