# %% [markdown]
# # Calibration of model = "auto": estimated against measured level differences
#
# For each scene the full model runs (the chemo-electro-mechanical level with its Darcy
# solvent in the bath at rest; for a stirred bath the porous medium, the fullest level that
# takes one), then every cheaper candidate of auto that answers the scene's `ask`. Measured:
# the largest relative difference from the full model of what is asked (the gel-mean ions
# for kinetics, V/V0 for deformation; a rigid level has V/V0 = 1) at the asked times
# (`auto.times`, histories interpolated in log t), every level on the full model's mesh (its
# surface cells, `geometry.interface_size`: the meshes' own errors, alike in both, cancel).
# Estimated: the sum of the estimates of what the candidate leaves out and the full model does
# not (`gelfem.estimates`, from the scene alone). The numerical floor of a row is how much its
# measured difference changes on a mesh twice as coarse: a measured difference below it is
# not the omission's.
#
#     python demos/benchmark_auto.py [--out out/benchmark_auto] [--only NAME ...]
#     python demos/benchmark_auto.py --estimate-again OLD.csv --out DIR   (new estimates only)
#
# Writes benchmark_auto.csv and benchmark_auto.png (log-log, y = x and the factor-3 band) in
# --out. Scenes are 1D (half) but two 2D quarters: a coarse one in a stirred bath, and a 2 um
# gel in its bath at rest (its Debye-graded full model: 2162 cells, ~2 min).

# %%
import argparse
import csv
import dataclasses
import math
import time
from pathlib import Path

import numpy as np

import gelfem
from gelfem import auto, levels
from gelfem import scene as scn
from gelfem.geometry.box import mesh_spec

CACL2 = [
    {"name": "Ca", "z": 2, "D": 7.9e-8, "stoichiometry": 1},
    {"name": "Cl", "z": -1, "D": 1.0e-7, "stoichiometry": 2},
]
UNEQUAL = [{"name": "Na", "z": 1, "D": 6.65e-8}, {"name": "Cl", "z": -1, "D": 1.015e-7}]
KD = ["kinetics", "deformation"]


def slab(gel: float, bulk: float | None = None) -> dict:
    """A 1D gel of thickness ``gel`` in a bath three times as wide (half: symmetry)."""
    return {
        "dim": 1,
        "bath": [3 * gel],
        "gel": [gel],
        "symmetry": "half",
        "growth": 1.3,
        "bulk_size": bulk or gel / 25,
    }


# name: (geometry, gel, bath, species, ask, times)
SCENES = {
    "paper_k1e-14": (slab(5e-3), {"shear_modulus": 1e4}, {}, None, KD, [1.0, 10.0, 100.0, 300.0]),
    "paper_kinetics_100s": (slab(5e-3), {"shear_modulus": 1e4}, {}, None, ["kinetics"], [10.0, 100.0]),
    "stiff_5mm_kinetics": (slab(5e-3), {"shear_modulus": 1e6}, {}, UNEQUAL, ["kinetics"], [100.0, 300.0]),
    "paper_k1e-16": (slab(5e-3), {"shear_modulus": 1e4, "permeability": 1e-16}, {}, None, KD, [10.0, 300.0]),
    "paper_k1e-12": (
        slab(5e-3),
        {"shear_modulus": 1e4, "permeability": 1e-12},
        {},
        None,
        KD,
        [1.0, 30.0, 300.0],
    ),
    "paper_k1e-10": (
        slab(5e-3),
        {"shear_modulus": 1e4, "permeability": 1e-10},
        {},
        None,
        KD,
        [0.1, 1.0, 10.0],
    ),
    "soft_G3e3": (slab(5e-3), {"shear_modulus": 3e3, "permeability": 1e-12}, {}, None, KD, [10.0, 300.0]),
    "stiff_G1e6_deform": (
        slab(5e-3),
        {"shear_modulus": 1e6, "permeability": 1e-12},
        {},
        None,
        KD,
        [30.0, 300.0],
    ),
    "gel_200nm": (slab(2e-7, 4e-9), {"shear_modulus": 1e6}, {}, None, ["kinetics"], [3e-8, 1e-7, 1e-6]),
    "gel_2um": (slab(2e-6), {"shear_modulus": 1e5}, {}, None, KD, [1e-5, 1e-4]),
    "gel_50um": (slab(5e-5), {"shear_modulus": 1e5, "permeability": 1e-13}, {}, None, KD, [3e-3, 3e-2, 0.3]),
    "salt_0.1mM": (
        slab(5e-3),
        {"shear_modulus": 1e5},
        {"salt_initial": 0.2, "salt": 0.1},
        None,
        KD,
        [30.0, 300.0],
    ),
    "salt_100mM": (
        slab(5e-4),
        {"shear_modulus": 1e5, "fixed_charge": 50.0},
        {"salt_initial": 200.0, "salt": 100.0},
        None,
        KD,
        [1.0, 10.0],
    ),
    "cacl2_1mM": (slab(5e-3), {"shear_modulus": 1e5}, {}, CACL2, KD, [30.0, 300.0]),
    # 2D: a quarter of a 2 um x 1.6 um gel in its bath at rest, cells of a tenth of the gel
    "rest_2d_2um": (
        {
            "dim": 2,
            "gel": [2e-6, 1.6e-6],
            "bath": [6e-6, 5.6e-6],
            "symmetry": "quarter",
            "growth": 1.3,
            "bulk_size": 2e-7,
        },
        {"shear_modulus": 1e5},
        {},
        None,
        KD,
        [1e-5, 1e-4],
    ),
    # stirred baths: the porous medium on it is the full model, the rigid gel the cheaper one
    "stirred_paper": (
        slab(5e-3),
        {"shear_modulus": 1e4},
        {"transport": "stirred"},
        None,
        ["kinetics"],
        [10.0, 100.0, 300.0],
    ),
    "stirred_k1e-12": (
        slab(5e-3),
        {"shear_modulus": 1e5, "permeability": 1e-12},
        {"transport": "stirred"},
        None,
        ["kinetics"],
        [10.0, 300.0],
    ),
    "stirred_2d": (
        {"dim": 2, "bulk_size": 2.5e-4},
        {"shear_modulus": 1e4, "permeability": 1e-12},
        {"transport": "stirred"},
        None,
        ["kinetics"],
        [10.0, 100.0],
    ),
}
# the test holds these (tests/test_auto.py)
TEST_ROWS = ("stiff_5mm_kinetics", "paper_k1e-14")


def scene_of(name: str, model: str = "auto", **over):
    """The benchmark scene ``name`` for ``model`` (its run from the first asked time / 100 to
    the last, output off)."""
    geometry, gel, bath, species, ask, times = SCENES[name]
    d = {
        "model": model,
        "ask": list(ask),
        "geometry": dict(geometry),
        "gel": dict(gel),
        "bath": dict(bath),
        "auto": {"times": list(times)},
        "time": {"end": times[-1], "dt_initial": times[0] / 100, "dt_max": times[-1] / 20, "tolerance": 1e-3},
        "output": {"png": False, "xdmf": False},
    }
    if species:
        d["species"] = species
    for key, value in over.items():
        section, _, k = key.partition(".")
        d.setdefault(section, {})[k] = value
    return scn.parse(d)


def run_history(scene, out: Path) -> dict:
    """{column: array} of the run's history.csv (names as numpy writes them)."""
    gelfem.run(scene, out)
    h = np.genfromtxt(out / "history.csv", delimiter=",", names=True)
    return {k: np.asarray(h[k], dtype=float) for k in h.dtype.names}


def asked_values(h: dict, ask, times) -> np.ndarray:
    """What is asked at the asked times: the gel-mean ions (kinetics), V/V0 (deformation; 1 for
    a rigid level), interpolated in log t."""
    t = h["t_s"]
    keep = t > 0
    cols = [k for k in h if k.startswith("gel_mean_")] if "kinetics" in ask else []
    rows = [np.interp(np.log(times), np.log(t[keep]), h[c][keep]) for c in cols]
    if "deformation" in ask:
        v = h.get("swelling_ratio")
        rows.append(np.ones(len(times)) if v is None else np.interp(np.log(times), np.log(t[keep]), v[keep]))
    return np.array(rows)


def difference(a: np.ndarray, b: np.ndarray) -> float:
    return float(np.max(np.abs(a / b - 1)))


def full_candidate(scene):
    """The fullest candidate of the scene that answers its ask and runs (the last one)."""
    rows, _ = auto._ranked(scene)
    return [c for c, answers, _, why in rows if answers and why is None][-1]


def matched(name: str, full, **over):
    """The scene ``name`` with the full model's surface cells (``geometry.interface_size``):
    every level on the same nodes, so that the meshes' own errors, alike in both, cancel from
    the difference (the Debye-graded full model's are ~3e-4 at 10 s on its cells of a 25th of
    the gel; a level with the double layer as a jump, on its default surface cells of an 8th
    of those, differs from it by ~2e-3 on those alone)."""
    first = auto._as(scene_of(name, **over), full)
    cells = {"geometry.interface_size": mesh_spec(first).interface_size} if _debye(first) else {}
    return lambda cand: with_stops(auto._as(scene_of(name, **over, **cells), cand))


def _debye(scene) -> bool:
    return levels.compose(scene).resolves_debye


def with_stops(scene):
    """Slabs below 1 us on a level that resolves the double layer: the Newton stops the runner
    asks for there (a level without it keeps the defaults: the tight ones are below its
    residual's round-off floor)."""
    if scene.time.dt_initial >= 1e-6 or not _debye(scene):
        return scene
    stops = {"newton_atol": 1e-14, "newton_rtol": 1e-12, "newton_stol": 1e-12, "newton_max_it": 40}
    return dataclasses.replace(scene, numerics=dataclasses.replace(scene.numerics, **stops))


def _asked(scene, where: Path, base):
    """What ``scene`` answers at the asked times, or None when its level cannot run it."""
    try:
        return asked_values(run_history(scene, where), base.ask, base.auto.times)
    except Exception as err:  # a level that cannot run the scene: a row that says so
        print(f"{where}: failed ({str(err).splitlines()[-1][:120]})", flush=True)
        return None


def measure(name: str, out: Path) -> list[dict]:
    """The scene's rows: each cheaper candidate's measured difference from the full model at
    the asked times (both on the same mesh), its estimate, and the numerical floor: how much
    that difference changes on a mesh twice as coarse."""
    base = scene_of(name)
    rows, est = auto._ranked(base)
    full = full_candidate(base)
    on_fine = matched(name, full)
    on_coarse = matched(name, full, **{"geometry.bulk_size": 2 * base.geometry.bulk_size})
    t0 = time.perf_counter()
    ref = _asked(on_fine(full), out / "full", base)
    full_wall = time.perf_counter() - t0
    ref_coarse = _asked(on_coarse(full), out / "coarse", base)
    out_rows = []
    for cand, answers, _, why in rows:
        if cand is full or not answers or why is not None or cand.cost >= full.cost:
            continue
        omitted = [k for k in cand.leaves_out if k not in full.leaves_out]
        estimate = sum(est[k] for k in omitted)
        where = out / cand.label.replace(" ", "_").replace(",", "")
        t0 = time.perf_counter()
        values = _asked(on_fine(cand), where, base)
        wall = time.perf_counter() - t0
        measured = math.nan if values is None else difference(values, ref)
        coarse = None if values is None else _asked(on_coarse(cand), where / "coarse", base)
        floor = math.nan if coarse is None else abs(difference(coarse, ref_coarse) - measured)
        out_rows.append(
            {
                "scene": name,
                "level": cand.label,
                "full": full.label,
                "omits": " + ".join(k for k in omitted if est[k] > 0) or "-",
                "estimate": estimate,
                "measured": measured,
                "ratio": estimate / measured if measured > 0 else math.inf,
                "floor": floor,
                "wall_s": round(wall, 2),
                "full_wall_s": round(full_wall, 2),
            }
        )
    return out_rows


def verdict(row: dict) -> str:
    if not math.isfinite(float(row["measured"])):
        return "failed"
    return _band(row)


def _band(row: dict) -> str:
    """in (the band: 1/3 <= estimate/measured <= 30), floor (below the band, but the measured
    difference is within 3x the numerical floor: the meshes' own, not the omission's), low or
    high."""
    if row["ratio"] < 1 / 3:
        return "floor" if row["measured"] <= 3 * row["floor"] else "low"
    return "high" if row["ratio"] > 30 else "in"


def picture(rows: list[dict], png: Path) -> None:
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    fig, ax = plt.subplots(figsize=(6, 5.4))
    lo, hi = 1e-8, 3.0
    x = np.geomspace(lo, hi, 10)
    ax.fill_between(x, x / 3, 30 * x, color="0.9", label="band: estimate within [1/3, 30] x measured")
    ax.plot(x, x, "k-", lw=0.8, label="y = x")
    ax.plot(x, 3 * x, "k:", lw=0.6, label="factor 3")
    ax.plot(x, x / 3, "k:", lw=0.6)
    marks = {"in": ("C0", "o"), "floor": ("0.6", "s"), "low": ("C3", "v"), "high": ("C1", "^")}
    for kind, (colour, marker) in marks.items():
        pts = [(r["measured"], r["estimate"]) for r in rows if verdict(r) == kind]
        if pts:
            m, e = np.array(pts).T
            ax.loglog(np.clip(m, lo, None), np.clip(e, lo, None), marker, color=colour, ls="none", label=kind)
    ax.set(xlim=(lo, hi), ylim=(lo, hi), xlabel="measured difference from the full model", ylabel="estimated")
    ax.set_title("model = auto: estimates against measured level differences", fontsize=10)
    ax.legend(fontsize=7, loc="upper left")
    fig.tight_layout()
    fig.savefig(png, dpi=120)


def write_csv(rows: list[dict], path: Path) -> None:
    path.parent.mkdir(parents=True, exist_ok=True)
    with open(path, "w", newline="") as f:
        w = csv.DictWriter(f, fieldnames=[*rows[0], "verdict"])
        w.writeheader()
        for r in rows:
            w.writerow({**r, "verdict": verdict(r)})


def estimated_again(rows: list[dict]) -> list[dict]:
    """The rows of a written CSV with their estimates from today's gelfem.estimates (the
    measured differences and floors as they were measured): after a change of an estimate."""
    out = []
    for r in rows:
        base = scene_of(r["scene"])
        found, est = auto._ranked(base)
        full = full_candidate(base)
        cand = next(c for c, *_ in found if c.label == r["level"])
        omitted = [k for k in cand.leaves_out if k not in full.leaves_out]
        estimate = sum(est[k] for k in omitted)
        measured = float(r["measured"])
        out.append(
            {
                **{k: v for k, v in r.items() if k != "verdict"},
                "omits": " + ".join(k for k in omitted if est[k] > 0) or "-",
                "estimate": estimate,
                "measured": measured,
                "ratio": estimate / measured if measured > 0 else math.inf,
                "floor": float(r["floor"]),
            }
        )
    return out


def main() -> None:
    ap = argparse.ArgumentParser()
    ap.add_argument("--out", type=Path, default=Path("out") / "benchmark_auto")
    ap.add_argument("--only", nargs="*", default=None)
    ap.add_argument("--estimate-again", type=Path, default=None, help="a CSV written before: new estimates")
    args = ap.parse_args()
    names = args.only or list(SCENES)
    rows = []
    if args.estimate_again:
        with open(args.estimate_again, newline="") as f:
            rows = estimated_again(list(csv.DictReader(f)))
        write_csv(rows, args.out / "benchmark_auto.csv")
        names = []
    for name in names:
        t0 = time.perf_counter()
        rows += measure(name, args.out / name)
        write_csv(rows, args.out / "benchmark_auto.csv")  # after every scene
        print(f"{name}: {time.perf_counter() - t0:.0f} s", flush=True)
    for r in rows:
        print(
            f"{r['scene']:20s} {r['level']:55s} est {r['estimate']:9.2e} meas {r['measured']:9.2e} "
            f"ratio {r['ratio']:8.2g} floor {r['floor']:8.1e} {verdict(r)}"
        )
    picture(rows, args.out / "benchmark_auto.png")
    print(f"wrote {args.out / 'benchmark_auto.csv'}, {args.out / 'benchmark_auto.png'}")


if __name__ == "__main__":
    main()
