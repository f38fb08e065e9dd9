# ---
# jupyter:
#   jupytext:
#     text_representation:
#       extension: .py
#       format_name: percent
# ---

# %% [markdown]
# # Every level on the paper's swelling scene (the main demo)
#
# The scene of Wallmersperger et al.: a 5 x 5 mm polyelectrolyte gel (bound anions
# c_A0 = 2 mM) in a 15 x 15 mm NaCl bath, quarter symmetry. At t = 0 the bath is diluted from
# 2 mM to 1 mM. Ions leave the gel, the Donnan balance at its surface shifts, the osmotic
# pressure difference grows and the gel swells; swelling dilutes the bound charge,
# c_A = c_A0 / Q, which lowers the pressure again.
#
# This demo runs every level of gelfem on that one scene (`gelfem.compare`, as
# `gelfem compare demos/swelling.toml --out out/compare --quick` does) and compares their
# steady states:
#
# * on a **fixed domain** (`electroneutral`, `chemo-electric`) the gel settles at the Donnan
#   state of the diluted bath with c_A = c_A0:
#
#       c- = (sqrt(c_A^2 + 4 c_s^2) - c_A) / 2,   c+ = c- + c_A
#       (2.414214 / 0.414214 mM at c_s = 1 mM, c_A = 2 mM);
#
# * with **deformation** (`porous-media`, `chemo-electro-mechanical`, `discrete-element`) it
#   settles at the statistical theory's swelling ratio Q (network + mixing + Donnan pressure
#   in balance) with the charge diluted to c_A0 / Q and the ions at the Donnan state of that
#   charge.
#
# Scene: [swelling.toml](swelling.toml) (the chemo-electro-mechanical level; `compare` sets
# the `model` of each run). Under `CI=true` the demo runs the 1D cut of the scene (the gel's
# thickness only), where the discrete elements do not apply (a row with its reason).

# %%
import math
import os
from pathlib import Path

import matplotlib

matplotlib.use("Agg")

import gelfem.compare  # noqa: E402
from gelfem.scene import load, override  # noqa: E402

DEMOS = Path(__file__).resolve().parent
OUT = Path("out") / "demo_swelling"
CI = bool(os.environ.get("CI"))
CUT_1D = {"geometry.dim": 1, "geometry.bath": [0.015], "geometry.gel": [0.005], "geometry.symmetry": "half"}


def rank0() -> bool:
    from mpi4py import MPI

    return MPI.COMM_WORLD.rank == 0


# %% [markdown]
# ## Run every level
#
# `quick=True` coarsens the bulk cells (at most 10 per gel half-side, growth 2 from the
# Debye layer) and the slab tolerance; the Debye layer stays resolved (first cell
# lambda_D / 4). The porous-media level runs to 50 poroelastic times L^2/(k M). Under
# `mpirun` the finite-element levels run on every rank, the numpy levels on rank 0.

# %%
scene = load(DEMOS / "swelling.toml")
if CI:
    scene = override(scene, CUT_1D)
rows = gelfem.compare.compare(scene, OUT, quick=True)

# %% [markdown]
# ## The result
#
# The closed-form Donnan state for comparison, then one line per level.

# %%
c_s, c_A0 = scene.bath.salt, scene.gel.fixed_charge


def donnan(c_fixed: float) -> tuple[float, float]:
    c_minus = (math.sqrt(c_fixed**2 + 4 * c_s**2) - c_fixed) / 2
    return c_minus + c_fixed, c_minus


def fmt(x) -> str:
    return f"{x:10.6f}" if isinstance(x, float) else f"{'' if x is None else x:>10}"


if rank0():
    na, cl = donnan(c_A0)
    print(f"Donnan state on a fixed domain (closed form): Na {na:.6f}, Cl {cl:.6f} mM")
    print(f"{'level':26s} {'V/V0':>10s} {'Na [mM]':>10s} {'Cl [mM]':>10s} {'c_A [mM]':>10s}  vs reference")
    for r in rows:
        if r["status"] != "ran":
            print(f"{r['level']:26s} {r['reason']}")
            continue
        values = (r["swelling_ratio"], r["gel_center_Na"], r["gel_center_Cl"], r["fixed_charge"])
        diff = f"{r['diff_gel_center']:.1e} ({r['reference']})" if r.get("reference") else ""
        print(f"{r['level']:26s} " + " ".join(fmt(v) for v in values) + f"  {diff}")
    print(f"figures: {OUT / 'figure7.png'}, {OUT / 'swelling.png'}")

# %% [markdown]
# The paper's figure 7 from this run (the full 2D scene): c_A, cations and anions along the
# gel's x-axis at t = 0 and at the end, on a fixed domain and with deformation. Finite-element
# levels are lines, the discrete-element particles circles, the statistical theory dotted.
#
# ![figure 7 of the paper from gelfem compare](figures/compare_figure7.png)
#
# The swelling histories of the deforming levels differ as the models do: the quasi-static
# chemo-electro-mechanical gel (solvent instant) jumps to V/V0 = 1.34 at t = 0+, since the
# ions still trapped in the gel push against the diluted bath; the discrete elements (no
# permeation either) follow it from their first chemical step at 0.3 s; the porous medium
# waits for its solvent (~1e4 s). All end at the statistical Q = 1.0793 (plane strain).
#
# ![swelling histories of the deforming levels](figures/compare_swelling.png)
#
# `OUT/compare.csv` has the numbers, `OUT/compare.pvd` the final states side by side for
# ParaView. Measured wall times per level: [performance](performance.md).
