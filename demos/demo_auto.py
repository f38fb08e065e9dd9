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
# `kinetics`, `deformation`, `double_layer`) and a tolerance. Before any solve gelfem
# estimates what each level leaves out:
#
#     electroneutrality:  lambda_D S / V = 2 lambda_D sum_i 1/side_i
#                         (the gel's volume fraction within one Debye length of its surface)
#     rigid gel:          |Q - 1|   (the statistical theory's swelling, missed by a fixed domain)
#
# and runs the cheapest level (statistical < electroneutral < porous-media < chemo-electric <
# chemo-electro-mechanical) that answers every item with its estimated error within the
# tolerance. For the paper's gel lambda_D = 6.4 nm against 5 mm, so electroneutrality costs
# 5e-6; the gel swells by 8 %, so a rigid gel costs 0.08.
#
# Scene: [auto.toml](auto.toml) (the paper's 2D gel, `ask = ["equilibrium"]`); the other
# questions are asked through the API's overrides. The double-layer question runs on the 1D
# cut of the scene (a Debye-resolved, deforming gel in its bath: minutes in 2D); under
# `CI=true` the runs stop after 1 s and the gel-only ones use coarser cells.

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
QUESTIONS = {
    "equilibrium": {},
    "kinetics": {"ask": ["kinetics"], **SHORT},
    "kinetics_tolerance_0.1": {"ask": ["kinetics"], "auto.tolerance": 0.1, **SHORT},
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
        print(f"{name:24s} -> {s['model']:26s} (estimates: {est})")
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
    ax.set_xticks(range(len(alt)), [a["level"].replace("-", "-\n", 1) for a in alt], fontsize=8)
    ax.set(ylabel="estimated error", title='ask = ["kinetics"]: tolerance 1e-2 (left bars), 1e-1 (right)')
    fig.tight_layout()
    fig.savefig(OUT / "auto_choice.png", dpi=120)
    print(f"figure: {OUT / 'auto_choice.png'}")

# %% [markdown]
# ![estimated errors of each level for the kinetics question](figures/auto_choice.png)
#
# Grey bars: levels that cannot answer the question (the statistical theory has no time);
# blue: levels that answer it; green: the one chosen, the cheapest whose estimate is within
# the tolerance (dashed 1e-2, dotted 1e-1; an error of 0 is drawn at 1e-8). At 1e-2 the
# gel's 8 % swelling rules out the rigid electroneutral level and auto runs the porous
# medium; at 1e-1 the electroneutral level is good enough. Only the double layer itself
# needs the Debye-resolved gel in its bath.
# `summary.json` records the choice (`model_choice`: asked, chosen, reason, estimates,
# alternatives); `gelfem check demos/auto.toml` prints it without running.
