# ---
# jupyter:
#   jupytext:
#     text_representation:
#       extension: .py
#       format_name: percent
# ---

# %% [markdown]
# # A strip held at one end swells (porous-media level)
#
# Gel strips and films are glued to something: a substrate, a clamp, an electrode. Held at
# one end, a strip cannot expand there, but a few thicknesses away it does not feel the
# clamp (Saint-Venant): it swells as a free strip would. In 2D plane strain a free strip
# swells by the same stretch lambda in length and thickness, lambda^2 = Q, the statistical
# theory's plane-strain swelling ratio: the network's stress balances the Donnan osmotic
# pressure of the diluted fixed charge,
#
#     sigma(lambda) = G (lambda_t^2 - 1)/J_t + RT/v1 (ln(1 - phi) + phi + chi phi^2) = Pi_D(c_A0 / Q).
#
# On the porous-media level the ions leave through the faces within ~100 s (the thickness is
# 1 mm), and the solvent, which must flow in before the strip can swell, follows (k = 1e-12
# m^4/(N s): within seconds). The clamp holds every displacement component of the end
# x = -5 mm (`mechanics.boundary = "clamped-end"`); solvent and ions pass it as they pass the
# other faces. The scene: [strip.toml](strip.toml), the whole strip (no symmetry plane),
# triangles of 0.25 mm (0.5 mm under `CI=true`).

# %%
import json
import os
from pathlib import Path

import numpy as np

import gelfem
from gelfem.animate import write
from gelfem.view import read_xdmf

DEMOS = Path(__file__).resolve().parent
OUT = Path("out") / "demo_strip"
L, T = 0.01, 0.001  # m, the strip's length and thickness
SHORT = {"geometry.bulk_size": 5e-4} if os.environ.get("CI") else {}


def rank0() -> bool:
    from mpi4py import MPI

    return MPI.COMM_WORLD.rank == 0


def displacement_at(snap, x, y) -> np.ndarray:
    """The displacement of the node at (x, y) of a saved state."""
    k = np.flatnonzero(np.hypot(snap.points[:, 0] - x, snap.points[:, 1] - y) < 1e-9)
    return snap.fields["displacement [m]"][k[0], :2]


# %% [markdown]
# ## Run

# %%
s = gelfem.run(DEMOS / "strip.toml", OUT, SHORT)

# %% [markdown]
# ## The result
#
# The free end's thickness against the free strip's lambda T, the clamped end's
# displacement, the picture of the strip at four times and its animation.

# %%
if rank0():
    Q = s["statistical"]["swelling_ratio"]  # the free strip's (plane strain)
    lam = Q**0.5
    end = read_xdmf(OUT / "fields.xdmf", None)
    top, bottom = displacement_at(end, L / 2, T / 2), displacement_at(end, L / 2, -T / 2)
    held = max(np.abs(displacement_at(end, -L / 2, y)).max() for y in (T / 2, -T / 2))
    thickening = (top[1] - bottom[1]) / ((lam - 1) * T)
    result = {
        "free_end_thickness": float(T + top[1] - bottom[1]),
        "free_end_axial_displacement": float(top[0]),
        "free_end_thickening_over_free_strip": float(thickening),
        "free_end_axial_over_free_strip": float(top[0] / ((lam - 1) * L)),
        "clamped_end_displacement": float(held),
        "swelling_ratio": s["swelling_ratio"],
        "free_strip_swelling_ratio": Q,
    }
    (OUT / "strip_result.json").write_text(json.dumps(result, indent=1) + "\n")
    print(f"free strip: lambda = sqrt(Q) = {lam:.6f}; V/V0 = {s['swelling_ratio']:.6f} (held at one end)")
    print(f"free end: thickened by {thickening:.6f} x (lambda - 1) T; clamped end moved {held:.1e} m")
    write(OUT, OUT / "strip_panels.png", "c_Na", [0.0, 1.0, 3.0, 3000.0], animated=False)
    write(OUT, OUT / "strip.gif", "c_Na", None, animated=True)
    gif = json.loads((OUT / "strip.json").read_text())
    print(f"animation: {gif['frames']} frames, {OUT / 'strip.gif'}; {gif['mp4'] or gif['mp4_note']}")
    print(f"figure: {OUT / 'strip_panels.png'}")

# %% [markdown]
# ![the strip at four times, coloured by its Na+](figures/strip_panels.png)
#
# The ions leave first (the colour: Na+ falls from the 2 mM bath's Donnan value to the 1 mM
# bath's), the strip swells as they go, and ten thicknesses from the clamp its thickness is
# the free strip's lambda T to 1e-6; its free end moves by about (lambda - 1) L. At the clamp
# the strip cannot expand along its length, so the end near it stays narrow: the shape of a
# glued film's edge. `gelfem view out/demo_strip --animate --out strip.gif` draws every saved
# time.
