# ---
# jupyter:
#   jupytext:
#     text_representation:
#       extension: .py
#       format_name: percent
# ---

# %% [markdown]
# # Discrete elements: a fibre cross-section and a cube (discrete-element level)
#
# The paper's test case 2: the gel as particles joined by beams. gelfem reads the Gmsh mesh
# of the gel through meshio (no dolfinx): particles at its vertices (mass and volume from the
# dual cells), beams along the cell sides and both diagonals of every quadrilateral
# (Hrennikoff's lattice; in 3D along the edges and face diagonals, corotational with three
# rotations per particle). The beams' stiffness is calibrated numerically to the network's
# small-strain E and nu. Each chemical step
#
# * moves the ions between neighbouring particles (electroneutral Nernst-Planck on the
#   particle graph, implicit and conservative), with the interface particles at the Donnan
#   values of their own diluted charge, c_A = c_A0 V0 / V;
# * gives every particle the stretch at which the network holds its osmotic pressure
#   RT sum_a (c_a - c_a,bath); the beams' rest lengths follow;
# * relaxes the lattice by damped velocity Verlet, below the critical step:
#
#       m x_i'' = sum_j F_ij,   Theta w_i' = sum_j M_ij.
#
# Free swelling is homogeneous, so the lattice must end at the statistical theory's Q of the
# same gel (plane strain in 2D, free in 3D). Scenes: [fiber.toml](fiber.toml) (2D quarter,
# 26 x 26 particles) and [cube_de.toml](cube_de.toml) (3D eighth, 11^3 particles). Under
# `CI=true` the cube's lattice is coarser (6^3 particles) and the runs draw no pictures of
# their own.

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
OUT = Path("out") / "demo_discrete_elements"
CI = bool(os.environ.get("CI"))
SHORT = {"output.png": False}
SCENES = {
    "fiber": ({**SHORT} if CI else {}),
    "cube_de": ({"geometry.interface_size": 5e-4, "geometry.bulk_size": 5e-4, **SHORT} if CI else {}),
}


def history(path: Path) -> dict:
    """history.csv as {column: array}."""
    with open(path, newline="") as fh:
        rows = list(csv.DictReader(fh))
    return {k: np.array([float(r[k]) for r in rows]) for k in rows[0]}


# %% [markdown]
# ## Run both lattices, and the statistical theory of the same gels

# %%
runs, theory = {}, {}
for name, over in SCENES.items():
    runs[name] = gelfem.run(DEMOS / f"{name}.toml", OUT / name, over)
    theory[name] = gelfem.run(DEMOS / f"{name}.toml", overrides={**over, "model": "statistical"})

# %% [markdown]
# ## The result

# %%
fig, ax = plt.subplots(figsize=(6.5, 4))
for (name, s), colour in zip(runs.items(), ("C0", "C1")):
    Q = theory[name]["swelling_ratio"]
    print(
        f"{name:8s} {s['mesh']['particles']} particles: V/V0 = {s['swelling_ratio']:.6f} "
        f"(statistical {Q:.6f}, relative difference {abs(s['swelling_ratio'] / Q - 1):.1e}); "
        f"E = {s['youngs_modulus']:.3g} Pa, nu = {s['poisson_ratio']:.3g}; "
        f"{s['mechanical_steps']} Verlet steps of {s['mechanical_step']:.2e} s "
        f"(critical {s['critical_step']:.2e} s); "
        f"fixed charge moles change {s['fixed_charge_moles_change']:.1e}"
    )
    h = history(OUT / name / "history.csv")
    ax.semilogx(h["t [s]"][1:], h["swelling_ratio"][1:], "o-", ms=3, color=colour, label=name)
    ax.axhline(Q, color=colour, ls=":", lw=1)
ax.set(xlabel="t [s]", ylabel="V/V0", title="discrete-element swelling (dotted: statistical Q)")
ax.legend()
fig.tight_layout()
fig.savefig(OUT / "de_swelling.png", dpi=120)
print(f"figure: {OUT / 'de_swelling.png'}")

# %% [markdown]
# ![V/V0 of the fibre and the cube against time](figures/de_swelling.png)
#
# Both lattices swell as the ions leave (the ions' diffusion time L^2/D ~ 60 s) and settle at
# the statistical theory's ratio (1.0793 in plane strain, 1.1127 in 3D), to ~1e-6: the
# lattice's calibration and its Donnan chemistry reproduce the continuum. The fibre's
# particles at t = 0, 8.9 s and 1000 s (`particles.png`), coloured by the fixed charge c_A
# (diluted where the lattice has swollen) and the co-ions c_Cl (leaving through the surface
# first); at the end both are uniform (the colour bars span 1e-6). `particles.xdmf` opens in
# ParaView, with `displacement [m]` for Warp By Vector:
#
# ![the fibre's particles coloured by c_A and c_Cl](figures/de_particles.png)
