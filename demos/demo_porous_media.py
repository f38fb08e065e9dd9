# ---
# jupyter:
#   jupytext:
#     text_representation:
#       extension: .py
#       format_name: percent
# ---

# %% [markdown]
# # Swelling kinetics of the porous gel (porous-media level)
#
# A gel swells only as fast as solvent can flow into it. The porous-media (TPM, mixture
# theory) level models the gel alone: an incompressible network and an incompressible
# solvent, so that its volume changes only by solvent uptake; Darcy flow driven by the
# solvent's chemical potential mu_w = p - RT sum_a c_a; electroneutral ions carried by the
# solvent plus Nernst-Planck relative to it; the balance of the network's stress (the
# statistical theory's energy W) and the pore pressure:
#
#     dJ/dt = -Div( J F^-1 w ),   w = -k grad mu_w,   Div( dW/dF - p J F^-T ) = 0
#
# On the surface the ions take the Donnan values of the local (diluted) charge and mu_w is
# continuous with the bath. Linearised this is consolidation with c_v = k M (M the
# constrained modulus): for a layer of thickness H drained on one face (Terzaghi)
#
#     U(T) = 1 - sum_m 8/((2m+1)^2 pi^2) exp(-(2m+1)^2 pi^2 T / 4),   T = c_v t / H^2,
#
# half the change at T = 0.197. The paper's gel (k = 1e-14 m^4/(N s), G = 1e4 Pa): the ions
# settle within ~100 s, the solvent takes ~1e4 s, so the gel swells monotonically, with no
# jump, to the statistical theory's Q = 1.0793 (plane strain). Scene:
# [porous_media.toml](porous_media.toml) (2D quarter, 100 cells; 25 under `CI=true`).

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
OUT = Path("out") / "demo_porous_media"
# CI=true: 25 cells instead of 100 (the steady state is the statistical Q on any mesh)
SHORT = {"geometry.bulk_size": 5e-4, "output.png": False} if os.environ.get("CI") else {}


def rank0() -> bool:
    from mpi4py import MPI

    return MPI.COMM_WORLD.rank == 0


def history(path: Path) -> dict:
    """history.csv as {column: array}."""
    with open(path, newline="") as fh:
        rows = list(csv.DictReader(fh))
    return {k: np.array([float(r[k]) for r in rows]) for k in rows[0]}


def terzaghi(T: np.ndarray, terms: int = 200) -> np.ndarray:
    """Degree of consolidation U(T) of a layer drained on one face."""
    m = np.arange(terms)[:, None]
    k = (2 * m + 1) ** 2 * np.pi**2
    return 1 - np.sum(8 / k * np.exp(-k * np.asarray(T)[None, :] / 4), axis=0)


# %% [markdown]
# ## Run

# %%
s = gelfem.run(DEMOS / "porous_media.toml", OUT, SHORT)

# %% [markdown]
# ## The result
#
# The swelling history against the statistical Q, and its remaining fraction
# (Q - V/V0) / (Q - 1) against a Terzaghi curve whose c_v is fitted to the half-time.

# %%
Q = s["statistical"]["swelling_ratio"]
if rank0():
    h = history(OUT / "history.csv")
    t, v = h["t [s]"][1:], h["swelling_ratio"][1:]
    half = float(np.interp(0.5, (v - 1) / (Q - 1), t))
    H = 0.0025  # m, the gel's half side
    c_v = 0.1967 * H**2 / half
    print(f"V/V0 = {s['swelling_ratio']:.6f} (statistical Q = {Q:.6f}), largest {max(v):.6f}")
    print(f"gel centre Na {s['gel_center']['Na']:.6f}, Cl {s['gel_center']['Cl']:.6f} mM")
    modulus = c_v / s["permeability"]
    print(f"half of the swelling after {half:.0f} s: c_v = {c_v:.2e} m^2/s, c_v / k = {modulus:.2e} Pa")
    fig, (ax1, ax2) = plt.subplots(1, 2, figsize=(10, 3.8))
    ax1.semilogx(t, v, label="porous-media")
    ax1.axhline(Q, color="grey", ls=":", label="statistical Q")
    ax1.set(xlabel="t [s]", ylabel="V/V0", title="swelling at the solvent's pace")
    ax1.legend()
    ax2.loglog(t, (Q - v) / (Q - 1), label="gelfem, 2D quarter")
    ax2.loglog(t, 1 - terzaghi(c_v * t / H**2), "k--", label="Terzaghi, c_v fitted")
    ax2.set(xlabel="t [s]", ylabel="(Q - V/V0) / (Q - 1)", ylim=(1e-3, 1.5), title="remaining fraction")
    ax2.legend()
    fig.tight_layout()
    fig.savefig(OUT / "porous_media_swelling.png", dpi=120)
    print(f"figure: {OUT / 'porous_media_swelling.png'}")

# %% [markdown]
# ![swelling history and its remaining fraction](figures/porous_media_swelling.png)
#
# The gel swells monotonically to the statistical Q; the remaining fraction falls like a
# consolidation: slowly at first, while the solvent enters through a surface layer of width
# sqrt(c_v t), then exponentially with the slowest mode. Terzaghi's 1D curve with one c_v
# fitted to the half-time follows the 2D history closely; that c_v is an effective one (the
# square drains through two faces, and c_v / k is a modulus of order G). The level's exact
# checks (a layer on a substrate against Terzaghi with c_v = k M; a sphere against
# Tanaka-Fillmore) are in `tests/test_porous_media.py`. ParaView: `fields.pvd` with
# "Warp By Vector" on `displacement [m]`; `pressure [Pa]` is the pore pressure relative to
# the bath.
