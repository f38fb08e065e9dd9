# ---
# jupyter:
#   jupytext:
#     text_representation:
#       extension: .py
#       format_name: percent
# ---

# %% [markdown]
# # The gel alone, electroneutral (electroneutral level)
#
# The paper's test case 1 without the bath and without the Debye layer: the 5 x 5 mm gel
# (quarter symmetry, 100 cells of 0.25 mm), its surface held at the Donnan values of the
# stirred bath, diluted from 2 to 1 mM at t = 0. The Debye length (6.4 nm) is 1.3e-6 of the
# gel, so the double layer is a jump: inside the gel the solution is electroneutral, and the
# potential is whatever keeps it so. The unknowns are the electrochemical potentials
# mu_a = ln c_a + z_a F psi/(RT):
#
#     d c_a/dt + div( -D_a c_a grad mu_a ) = 0,     c_Na - c_Cl - c_A = 0  (every node)
#
# with mu_a on the surface equal to the bath's. At equilibrium every node is at the Donnan
# state of the bath, in closed form for a 1:1 salt:
#
#     c- = (sqrt(c_A^2 + 4 c_s^2) - c_A) / 2,   c+ = c- + c_A   (2.414214 / 0.414214 mM).
#
# The same answer as the Debye-resolved chemo-electric level with a stirred bath (to ~1e-5,
# the double layer's share), in seconds instead of a minute. Scene:
# [electroneutral.toml](electroneutral.toml) (under `CI=true` on 25 cells).

# %%
import csv
import math
import os
from pathlib import Path

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402

import gelfem  # noqa: E402

DEMOS = Path(__file__).resolve().parent
OUT = Path("out") / "demo_electroneutral"
# CI=true: 25 cells instead of 100 (the Donnan state is exact on any mesh), no pictures of the run
SHORT = {"geometry.bulk_size": 5e-4, "output.png": False} if os.environ.get("CI") else {}


def rank0() -> bool:
    from mpi4py import MPI

    return MPI.COMM_WORLD.rank == 0


def history(path: Path) -> dict:
    """history.csv as {column: array}."""
    with open(path, newline="") as fh:
        rows = list(csv.DictReader(fh))
    return {k: np.array([float(r[k]) for r in rows]) for k in rows[0]}


# %% [markdown]
# ## Run

# %%
s = gelfem.run(DEMOS / "electroneutral.toml", OUT, SHORT)

# %% [markdown]
# ## The result against the Donnan state

# %%
c_s, c_A = 1.0, 2.0
c_minus = (math.sqrt(c_A**2 + 4 * c_s**2) - c_A) / 2
if rank0():
    na, cl = s["gel_center"]["Na"], s["gel_center"]["Cl"]
    print(f"gel centre Na {na:.6f} mM, Cl {cl:.6f} mM (Donnan: {c_minus + c_A:.6f}, {c_minus:.6f})")
    print(f"electroneutrality at the centre: Na - Cl - c_A = {na - cl - c_A:.2e} mM")
    print(f"{s['steps']} slabs, {s['newton_iterations']} Newton iterations, {s['wall_time']:.1f} s")
    h = history(OUT / "history.csv")
    t = h["t [s]"]
    fig, ax = plt.subplots(figsize=(6, 4))
    for sp, colour in (("Na", "C0"), ("Cl", "C1")):
        ax.semilogx(t[1:], h[f"gel_centre_{sp} [mol/m^3]"][1:], color=colour, label=f"{sp}, gel centre")
        ax.semilogx(t[1:], h[f"gel_mean_{sp} [mol/m^3]"][1:], "--", color=colour, label=f"{sp}, gel mean")
    for value in (c_minus + c_A, c_minus):
        ax.axhline(value, color="grey", lw=0.5)
    ax.set(xlabel="t [s]", ylabel="c [mM]", title="ions leaving the gel (grey: Donnan state)")
    ax.legend()
    fig.tight_layout()
    fig.savefig(OUT / "electroneutral_history.png", dpi=120)
    print(f"figure: {OUT / 'electroneutral_history.png'}")

# %% [markdown]
# ![gel-centre and gel-mean concentrations against time](figures/electroneutral_history.png)
#
# The surface takes the new Donnan values at once; the centre follows after the diffusion
# time L^2/D ~ 60 s (L = 2.5 mm, D = 1e-7 m^2/s). Na+ and Cl- leave together (the gel stays
# electroneutral), so they move at the salt's ambipolar pace. The run writes the same outputs
# as the chemo-electric level (`history.csv`, `fields.xdmf`, `summary.json`); its
# `interface_potential` is the Poisson-Boltzmann estimate for the surface state.
