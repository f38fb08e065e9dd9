# ---
# jupytext:
#   text_representation:
#     extension: .py
#     format_name: percent
# ---

# %% [markdown]
# # A gel strip bends between electrodes (chemo-electro-mechanical level)
#
# Gel actuators are charged strips in a salt solution between two electrodes (Doi, Matsumoto,
# Hirose, Macromolecules 25 (1992) 5504). A current across the strip's thickness is carried
# in the gel mostly by its counterions (Na+ here: transport number c+/(c+ + c-) = 0.56 at the
# Donnan state of c_A = 0.25 mM, equal diffusivities) and in the bath by both ions (0.5). At the face the
# current enters the gel through (y-), more Na+ leaves the bath into the gel than migration
# brings, and fewer Cl- come out of the gel than migration takes away: the salt is depleted
# there and piles up at the other face (concentration polarisation). The faces swell
# differently and the strip bends; in the linear theory its curvature is the difference of
# the faces' free swelling strains over its thickness, kappa = (eps_y- - eps_y+) / h.
#
# On this level the gel's solvent is the far bath's (no solvent transport): the local
# osmotic pressure is the ions' excess over the far bath, RT (c+ + c- - 2 c_far), so a face
# with more salt swells (more ions), one with less shrinks. The strip curves towards y-
# (kappa < 0, the tip moves to -y), towards the electrode where the current enters.
#
# The scene: [bending.toml](bending.toml), a weakly charged strip (c_A = 0.25 mM: the double
# layers' own share of the bending, ~ (c_A/c_s) lambda_D/h, stays small) 0.6 mm x 0.1 mm (2D
# plane strain) clamped at x = -0.3 mm, in 1 mM NaCl, reversible electrodes on the bath's faces y- and y+
# (0.1 mm from the strip), 0.1 A/m^2 from 1 ms to 0.5 s, then off. The Debye length is widened to
# 10 um (`physics.permittivity_scaling`, eps x 1.1e6) so that a coarse mesh resolves the
# double layers: it changes only the thin charged layers at the faces.

# %%
import json
import os
from pathlib import Path

import numpy as np

import gelfem
from gelfem.animate import write

DEMOS = Path(__file__).resolve().parent
OUT = Path("out") / "demo_bending"
SHORT = {"time.dt_max": 0.1} if os.environ.get("CI") else {}


def rank0() -> bool:
    from mpi4py import MPI

    return MPI.COMM_WORLD.rank == 0


def history(path: Path) -> dict:
    rows = np.genfromtxt(path / "history.csv", delimiter=",", names=True)
    return {name: rows[name] for name in rows.dtype.names}


# %% [markdown]
# ## Run

# %%
s = gelfem.run(DEMOS / "bending.toml", OUT, SHORT)

# %% [markdown]
# ## The result
#
# The tip deflection and curvature against time (the change since t = 0: the double layers'
# stress already bends a mesh that is not exactly symmetric by a little), the strip at
# five times and its animation.

# %%
if rank0():
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    h = history(OUT)
    t = h["t_s"]
    w = h["tip_deflection_m"] - h["tip_deflection_m"][0]
    k = h["curvature_1m"] - h["curvature_1m"][0]
    mean = h["mean_curvature_1m"] - h["mean_curvature_1m"][0]  # 2 w_tip / L^2
    on = int(np.argmin(np.abs(t - 0.5)))
    result = {
        "tip_deflection_on": float(w[on]),
        "curvature_on": float(k[on]),
        "mean_curvature_on": float(mean[on]),
        "tip_deflection_end": float(w[-1]),
        "curvature_end": float(k[-1]),
        "t_on": float(t[on]),
        "t_end": float(t[-1]),
    }
    (OUT / "bending_result.json").write_text(json.dumps(result, indent=1) + "\n")
    fig, ax = plt.subplots(figsize=(6, 3.5))
    ax.plot(t, w * 1e9, "o-", ms=3)
    ax.axvspan(0, 0.5, color="0.9", label="current on")
    ax.set_xlabel("t [s]")
    ax.set_ylabel("tip deflection [nm]")
    ax.legend()
    fig.tight_layout()
    fig.savefig(OUT / "bending_deflection.png", dpi=120)
    print(f"current on: tip {w[on]:.3e} m, curvature {k[on]:.4f} 1/m at t = {t[on]:.3g} s")
    print(f"current off: tip {w[-1]:.3e} m at t = {t[-1]:.3g} s")
    write(OUT, OUT / "bending_panels.png", "c_Na", [0.0, 0.1, 0.5, 0.6, 1.5], animated=False)
    write(OUT, OUT / "bending.gif", "c_Na", None, animated=True)
    gif = json.loads((OUT / "bending.json").read_text())
    print(f"animation: {gif['frames']} frames, {OUT / 'bending.gif'}; {gif['mp4'] or gif['mp4_note']}")
    print(f"figure: {OUT / 'bending_deflection.png'}")

# %% [markdown]
# ![tip deflection against time](figures/bending_deflection.png)
#
# The strip bends within ~0.1 s (the polarisation crosses the 0.1 mm bath gap and the strip's
# thickness in ~h^2/D with D = 1e-7 m^2/s), holds while the current flows and, when it stops,
# returns to the state before it (the straight strip, up to the double layers' own stress on
# a mesh not exactly symmetric) within ~0.2 s. Its curvature is the linear theory's of the
# local free strains through its thickness (tests/test_bending.py): 2 w_tip/L^2 to ~2 %, the
# fitted w'' of the far half to ~7 %.
#
# ![the strip at five times, coloured by its Na+](figures/bending_panels.png)
#
# The deformation is a linear response of nanometres and the salt polarisation 2e-5 of the
# bath's: neither shows at the panels' scale (displacements drawn 1:1, one colour scale for
# the Donnan contrast); the panels and the animation (`out/demo_bending/bending.gif`) show
# the scene and that nothing else moves.
#
# ## Under a sine current: the Bode plot
#
# [demo_bode.py](demo_bode.py) drives the same strip with a sine current of 0.1 A/m^2 from
# 0.1 to 100 Hz and fits the tip deflection's amplitude and phase after the transient
# ([bode.toml](bode.toml)). Measured (dolfinx 0.5.2, 2026-12-25): the strip follows the
# current quasi-statically below 1 Hz (1.1956e-7 m^3/A, 12 nm at 0.1 A/m^2; -13 deg at
# 1 Hz), falls off diffusion-limited from 3 to 30 Hz (slope -0.58, phase -53 to -56 deg,
# Warburg-like) and towards -90 deg above (-75 deg at 100 Hz). Every point is the response
# the strip's step response predicts by the linear-systems transform, to 2e-3 and 0.5 deg.
#
# ![Bode plot of the tip deflection](figures/bode.png)
#
# ## The levels side by side
#
# `gelfem compare demos/bending.toml --out out/bending_compare --quick` runs the levels that
# take electrodes, chemo-electric (the strip held rigid) and chemo-electro-mechanical, and
# lists each one's electrode potentials, currents and charge passed, the cell voltage and
# the strip's tip deflection (`compare.csv`); the gel-only levels (statistical,
# electroneutral, porous-media, discrete-element) are rows skipped with the reason. After
# 10 ms of the current (tests/test_compare.py, 2026-12-25) the two cell voltages agree to
# 5.3e-4 (3.4672e-5 V against 3.4653e-5 V, of the order of the deforming gel's swelling from
# its reference, V/V0 - 1 = -6e-4) and the charge passed is i L t.
