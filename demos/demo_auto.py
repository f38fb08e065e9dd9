# ---
# jupyter:
#   jupytext:
#     text_representation:
#       extension: .py
#       format_name: percent
# ---

# %% [markdown]
# # Model no more than the question needs (model = "auto")
#
# A scene with `model = "auto"` lists what it asks (`ask = [...]` of `equilibrium`,
# `kinetics`, `deformation`, `double_layer`), when (`[auto] times`, seconds) and a tolerance.
# Before any solve gelfem estimates what each level leaves out (gelfem/estimates.py; the
# formulas and their calibration against measured level differences: [auto.md](auto.md)):
#
#     double layer:      lambda_D S / V   (the gel's volume fraction within a Debye length)
#     rigid gel:         max |V(t) - 1| over the asked times (Q - 1 at equilibrium), V(t) from
#                        the ions' and the solvent's time scales L^2/D and L^2/(k M_eff)
#     stirred bath:      a bath at rest slows the exchange by its own diffusion resistance
#     instant solvent:   the trapped ions' jump of V at t = 0+ against permeation
#     electro-osmosis:   beta = k RT c_A^2 / sum z^2 D c slows the permeation to k/(1 + beta)
#     Maxwell stress:    eps psi_D^2 S/V / (lambda_D M_eff)
#
# and runs the cheapest level, with the settings auto decides (`bath.transport`,
# `mechanics.solvent`), that answers every item with its estimated error within the
# tolerance. For the paper's gel lambda_D = 6.4 nm against 5 mm, so the double layer costs
# 5e-6; by 100 s the gel has swollen by ~3 % (a rigid gel misses that), and the 5 mm of bath
# at rest halves the ions' pace (a stirred bath misses that).
#
# Scene: [auto.toml](auto.toml) (the paper's 2D gel, `ask = ["equilibrium"]`); the other
# questions are asked through the API's overrides. The double-layer question runs on the 1D
# cut of the scene (a Debye-resolved, deforming gel in its bath: minutes in 2D); under
# `CI=true` the runs stop after 1 s and use coarser cells (the choice, made for the asked
# times 10 s and 100 s, is the same).

# %%
import os
from pathlib import Path

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402

import gelfem  # noqa: E402

DEMOS = Path(__file__).resolve().parent
OUT = Path("out") / "demo_auto"
CI = bool(os.environ.get("CI"))
CUT_1D = {"geometry.dim": 1, "geometry.bath": [0.015], "geometry.gel": [0.005], "geometry.symmetry": "half"}
# CI=true: coarser cells, the first second only (the choice is made before any solve)
BRIEF = {"time.end": 1.0, "output.png": False} if CI else {}
SHORT = {"geometry.bulk_size": 5e-4, **BRIEF} if CI else {}
KINETICS = {"ask": ["kinetics"], "auto.times": [10.0, 100.0]}  # asked at 10 s and 100 s
QUESTIONS = {
    "equilibrium": {},
    "kinetics": {**KINETICS, **SHORT},
    "kinetics_tolerance_0.1": {**KINETICS, "auto.tolerance": 0.1, **SHORT},
    "double_layer_1d": {"ask": ["double_layer"], **CUT_1D, **BRIEF},
}


def rank0() -> bool:
    from mpi4py import MPI

    return MPI.COMM_WORLD.rank == 0


# %% [markdown]
# ## Ask four questions

# %%
runs = {name: gelfem.run(DEMOS / "auto.toml", OUT / name, over) for name, over in QUESTIONS.items()}

# %% [markdown]
# ## What auto chose, and why

# %%
if rank0():
    for name, s in runs.items():
        mc = s["model_choice"]
        est = ", ".join(f"{k} {v:.2g}" for k, v in mc["estimates"].items())
        told = ", ".join(f"{k} = {v['value']}" for k, v in mc["settings"].items())
        print(f"{name:24s} -> {s['model']:26s} ({told})")
        print(f"{'':28s}estimates: {est}")
        print(f"{'':28s}{mc['reason']}")
    fig, ax = plt.subplots(figsize=(7, 3.8))
    for name, shift in (("kinetics", -0.2), ("kinetics_tolerance_0.1", 0.2)):
        mc = runs[name]["model_choice"]
        alt = mc["alternatives"]
        x = [i + shift for i in range(len(alt))]
        err = [max(a["estimated_error"], 1e-8) for a in alt]
        colours = [
            "C2" if a["level"] == mc["chosen"] else ("C0" if a["answers"] else "lightgrey") for a in alt
        ]
        ax.bar(x, err, width=0.38, color=colours, edgecolor="k", log=True)
        tol = 0.1 if "0.1" in name else 0.01
        ax.hlines(tol, min(x) - 0.2, max(x) + 0.2, colors="k", linestyles=":" if tol == 0.1 else "--")
    names = [
        a["level"].replace("-", "-\n", 1) + "".join(f"\n{v}" for v in a["settings"].values()) for a in alt
    ]
    ax.set_xticks(range(len(alt)), names, fontsize=6)
    ax.set(ylabel="estimated error", title='ask = ["kinetics"]: tolerance 1e-2 (left bars), 1e-1 (right)')
    fig.tight_layout()
    fig.savefig(OUT / "auto_choice.png", dpi=120)
    print(f"figure: {OUT / 'auto_choice.png'}")

# %% [markdown]
# ![estimated errors of each level for the kinetics question](figures/auto_choice.png)
#
# Grey bars: levels that cannot answer the question (the statistical theory has no time);
# blue: candidates (a level with its settings) that answer it; green: the one chosen, the
# cheapest whose estimate is within the tolerance (dashed 1e-2, dotted 1e-1). At 1e-2 the
# gel's ~3 % swelling by 100 s rules out the rigid electroneutral level and auto runs the
# porous medium on the bath at rest (`bath.transport = "diffusion"`); at 1e-1 the rigid
# electroneutral level on that bath is good enough. The stirred bath (0.5) is wrong at every
# tolerance here. Only the double layer itself needs the Debye-resolved gel in its bath, and
# as an equilibrium question its instant solvent is exact.
# `summary.json` records the choice (`model_choice`: asked, times, chosen, settings with why,
# reason, estimates, alternatives); `gelfem check demos/auto.toml` prints it without running.
