# ---
# jupyter:
#   jupytext:
#     text_representation:
#       extension: .py
#       format_name: percent
# ---

# %% [markdown]
# # Swelling with the solvent's permeation (chemo-electro-mechanical level, Darcy)
#
# The paper's scene with domain deformation: the gel in its bath, Nernst-Planck, Poisson and
# the gel's finite-strain balance solved monolithically on a Debye-resolved mesh, all pulled
# back to the gel equilibrated in the initial bath (amounts J c_a, c_A = c_A0 / J):
#
#     Div P = 0,   P = dW/dF - (m + pi) J F^-T,   pi = RT sum_a (c_a - c_a,bath)
#
# `mechanics.solvent` says how the solvent follows the network:
#
# * `"instant"` ([swelling.toml](swelling.toml), the paper's model): at once, m = 0. The ions
#   still trapped in the gel at t = 0+ push against the diluted bath and the gel swells at
#   once (V/V0 = 1.34 in plane strain), then deswells as they diffuse out;
# * `"darcy"` ([swelling_darcy.toml](swelling_darcy.toml)): the solvent permeates the gel.
#   One more field, the solvent's chemical potential m, with
#
#       dJ/dt + Div( -k K Grad m ) = 0   in the gel (k = gel.permeability = 1e-14 m^4/(N s)),
#       m = 0 in the bath (its solvent at rest).
#
#   The ions settle in ~100 s, the solvent takes ~1e4 s (H^2 / (k M)): the gel swells
#   monotonically, without the jump.
#
# Both end at the statistical theory's Q with the charge diluted to c_A0 / Q. The full 2D
# runs take a few minutes each; under `CI=true` the demo runs the 1D cut of both scenes.

# %%
import csv
import os
from pathlib import Path

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402

import gelfem  # noqa: E402

DEMOS = Path(__file__).resolve().parent
OUT = Path("out") / "demo_swelling_darcy"
CI = bool(os.environ.get("CI"))
CUT_1D = {"geometry.dim": 1, "geometry.bath": [0.015], "geometry.gel": [0.005], "geometry.symmetry": "half"}
SHORT = {**CUT_1D, "output.png": False} if CI else {}


def rank0() -> bool:
    from mpi4py import MPI

    return MPI.COMM_WORLD.rank == 0


def history(path: Path) -> dict:
    """history.csv as {column: array}."""
    with open(path, newline="") as fh:
        rows = list(csv.DictReader(fh))
    return {k: np.array([float(r[k]) for r in rows]) for k in rows[0]}


# %% [markdown]
# ## Run both solvent models

# %%
runs = {}
for solvent, scene in (("instant", "swelling.toml"), ("darcy", "swelling_darcy.toml")):
    runs[solvent] = gelfem.run(DEMOS / scene, OUT / solvent, SHORT)

# %% [markdown]
# ## The result

# %%
if rank0():
    Q = runs["darcy"]["statistical"]["swelling_ratio"]
    print(f"statistical Q = {Q:.6f}")
    fig, ax = plt.subplots(figsize=(6.5, 4))
    for solvent, s in runs.items():
        print(
            f"{solvent:8s} V/V0 = {s['swelling_ratio']:.6f}, largest {s['swelling_ratio_max']:.6f}, "
            f"monotone {s['swelling_monotone']}, gel centre Na {s['gel_center']['Na']:.6f} mM, "
            f"c_A change {s['fixed_charge_change']:.1e}, {s['steps']} slabs, {s['wall_time']:.0f} s"
        )
        h = history(OUT / solvent / "history.csv")
        ax.semilogx(h["t [s]"][1:], h["swelling_ratio"][1:], label=f"solvent {solvent}")
    ax.axhline(Q, color="grey", ls=":", label="statistical Q")
    ax.set(xlabel="t [s]", ylabel="V/V0", title="the paper's gel after the bath is diluted")
    ax.legend()
    fig.tight_layout()
    fig.savefig(OUT / "swelling_darcy.png", dpi=120)
    print(f"figure: {OUT / 'swelling_darcy.png'}")

# %% [markdown]
# ![V/V0 against time with the instant and the Darcy solvent](figures/swelling_darcy.png)
#
# With the instant solvent the gel jumps at t = 0+ and relaxes within the ions' diffusion time
# (~60 s); with permeation it rises monotonically over ~1e4 s, a consolidation layer of width
# sqrt(k M t) growing from the surface. The steady states are the same (m = 0 everywhere is
# the instant model's state). The fields (`fields.xdmf`, `fields.pvd` for ParaView) have
# `displacement [m]` and, for the Darcy run, `solvent potential [Pa]`. The gel-only
# counterpart, without the bath and its Debye layer, is
# [demo_porous_media.py](demo_porous_media.py).
