# %% [markdown]
# # A parameter sweep in one process
#
# `gelfem.run` keeps a workspace in the process: an unchanged mesh is not rebuilt, and a
# scene that differs only in `bath.salt` (or the time stepping besides the scheme, or the
# outputs) reuses the compiled forms and solvers. This benchmark times a sweep of
# `--runs` bath salts (0.2 .. 1.8 mM) on one level, each run to `time.end`, and prints the
# first run's time (mesh, form compilation, solve) against the median of the others.
#
#     python demos/benchmark_sweep.py [--model electroneutral] [--runs 10] [--end 300]
#
# Writes `out/benchmark/sweep_<model>.csv`.

# %%
from __future__ import annotations

import argparse
import csv
import os
import statistics
import time
from pathlib import Path

import gelfem

SCENES = {
    "electroneutral": "electroneutral.toml",
    "porous-media": "porous_media.toml",
    "chemo-electric": "fixed_domain_1d.toml",
}


def sweep(model: str, runs: int, end: float) -> list[dict]:
    scene = Path(__file__).with_name(SCENES[model])
    rows = []
    for k in range(runs):
        salt = 0.2 + 1.6 * k / max(runs - 1, 1)
        over = {"model": model, "bath.salt": salt, "time.end": end, "output.png": False}
        t0 = time.perf_counter()
        s = gelfem.run(scene, overrides=over)
        rows.append({"run": k, "salt [mM]": salt, "wall [s]": time.perf_counter() - t0, "steps": s["steps"]})
    return rows


# %%
def main() -> None:
    ap = argparse.ArgumentParser(description="a bath-salt sweep through gelfem.run in one process")
    ap.add_argument("--model", default="electroneutral", choices=sorted(SCENES))
    ap.add_argument("--runs", type=int, default=10)
    ap.add_argument("--end", type=float, default=300.0)
    ap.add_argument("--out", default="out/benchmark")
    a = ap.parse_args()
    runs = 3 if os.environ.get("CI") else a.runs
    rows = sweep(a.model, runs, a.end)
    later = [r["wall [s]"] for r in rows[1:]]
    total = sum(r["wall [s]"] for r in rows)
    print(
        f"{a.model}: {runs} runs in {total:.1f} s; first {rows[0]['wall [s]']:.2f} s, "
        f"the others {statistics.median(later):.2f} s (median)"
    )
    out = Path(a.out)
    out.mkdir(parents=True, exist_ok=True)
    with open(out / f"sweep_{a.model}.csv", "w", newline="") as fh:
        w = csv.DictWriter(fh, fieldnames=list(rows[0]))
        w.writeheader()
        w.writerows(rows)


if __name__ == "__main__":
    main()
