# ---
# jupyter:
#   jupytext:
#     text_representation:
#       extension: .py
#       format_name: percent
# ---

# %% [markdown]
# # A swelling bead against Tanaka and Fillmore (porous-media level, a sphere)
#
# Gel beads are the classic kinetic experiment: a bead swells as fast as solvent can flow
# into it. Tanaka and Fillmore (J. Chem. Phys. 70 (1979) 1214) solved the linear problem of
# a sphere of radius a. With incompressible constituents the volumetric strain e obeys a
# diffusion equation, de/dt = D lap e with D = k M (k the permeability, M the constrained
# modulus), and the free surface (no traction, drained) couples e at r = a to the mean
# strain through the shear modulus G. The remaining fraction of the volume change is
#
#     R(t) = sum_n B_n exp(-alpha_n^2 D t / a^2),
#     alpha_n^2 sin(alpha_n) = 4 (G/M) (sin(alpha_n) - alpha_n cos(alpha_n)),
#     B_n = -6 (K/M) S_n / (alpha_n^3 [cos(alpha_n) - 4 (G/M) (sin(alpha_n)/alpha_n - 2 S_n/alpha_n^3)]),
#
# S_n = sin(alpha_n) - alpha_n cos(alpha_n), K = M - 4G/3 (the residues of the Laplace
# transform; G = 0 gives Crank's sphere, B_n = 6/(n pi)^2, alpha_n = n pi, and
# tau = a^2/(pi^2 D) is Tanaka-Fillmore's time). M and G are the incremental moduli of the
# gel prestretched in its bath, from the free energy of the statistical theory.
#
# The scene: [bead.toml](bead.toml), a bead 5 mm across (an eighth of it, tetrahedra of
# a/4), its osmotic pressure stepped by 0.1 % at t = 0 with the ions held
# (`mechanics.couple_ions = false`: a small, linear load, the ions' own, faster relaxation
# left out), marched to 1e5 s (11 times the slowest mode's time). Under `CI=true` the
# tetrahedra are a/2.5.

# %%
import csv
import json
import os
from pathlib import Path

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402
from scipy.optimize import brentq  # noqa: E402

import gelfem  # noqa: E402
from gelfem.animate import write  # noqa: E402
from gelfem.scene import load  # noqa: E402

DEMOS = Path(__file__).resolve().parent
OUT = Path("out") / "demo_bead"
A = 0.0025  # m, the bead's radius
SHORT = {"geometry.bulk_size": A / 2.5} if os.environ.get("CI") else {}


def rank0() -> bool:
    from mpi4py import MPI

    return MPI.COMM_WORLD.rank == 0


def history(path: Path) -> dict:
    with open(path, newline="") as fh:
        rows = list(csv.DictReader(fh))
    return {k: np.array([float(r[k]) for r in rows]) for k in rows[0]}


def tf_roots(g: float, n: int) -> np.ndarray:
    """The first n roots alpha of alpha^2 sin(alpha) = 4 g (sin(alpha) - alpha cos(alpha))."""

    def f(a):
        return a**2 * np.sin(a) - 4 * g * (np.sin(a) - a * np.cos(a))

    x = np.linspace(1e-3, (n + 1) * np.pi, 200 * (n + 1))
    fx = f(x)
    roots = [brentq(f, a, b, xtol=1e-14) for a, b, fa, fb in zip(x, x[1:], fx, fx[1:]) if fa * fb < 0]
    return np.array(roots[:n])


def tanaka_fillmore(T, g: float, n: int = 400) -> np.ndarray:
    """Remaining fraction R of a sphere's volume change at T = D t / a^2, G/M = g."""
    al = tf_roots(g, n)
    S = np.sin(al) - al * np.cos(al)
    B = -6 * (1 - 4 * g / 3) * S / (al**3 * (np.cos(al) - 4 * g * (np.sin(al) / al - 2 * S / al**3)))
    return np.array([np.sum(B * np.exp(-(al**2) * t)) for t in np.atleast_1d(T)])


def moduli(s) -> tuple[float, float]:
    """M and G of the gel prestretched in its bath: second derivatives (central differences)
    of gelfem's free energy W(I1, J), the one the level uses, for a uniaxial stretch
    (I1 = lam^2 + 2, J = lam) and a simple shear (I1 = 3 + gamma^2, J = 1)."""
    from gelfem.theory.swelling import BathIons, Material, gel_energy, prestretch

    mat = Material.from_scene(s)
    l0 = prestretch(mat, s.gel.fixed_charge, BathIons.from_scene(s))
    h, d = 1e-30, 1e-4  # a complex step inside a central difference

    def second(W):
        return ((W(d + 1j * h) - W(-d + 1j * h)) / (2 * d)).imag / h

    M = second(lambda e: gel_energy((1 + e) ** 2 + 2, 1 + e, mat, l0))
    G = second(lambda e: gel_energy(3 + e**2, 1.0 + 0j, mat, l0))
    return M, G


# %% [markdown]
# ## Run

# %%
s = gelfem.run(DEMOS / "bead.toml", OUT, SHORT)

# %% [markdown]
# ## The result
#
# The remaining fraction of the volume change, 1 - (V/V0 - 1)/(Q - 1) with Q the final
# V/V0, against the series; the picture of the bead at four times and its animation.

# %%
if rank0():
    scene = load(DEMOS / "bead.toml")
    M, G = moduli(scene)
    D = scene.gel.permeability * M
    tau = A**2 / (np.pi**2 * D)
    h = history(OUT / "history.csv")
    t, v = h["t [s]"], h["swelling_ratio"]
    Q = v[-1]
    remaining = 1 - (v - 1) / (Q - 1)
    series = tanaka_fillmore(D * t / A**2, G / M)
    window = (t / tau >= 0.01) & (t / tau <= 3)
    worst = float(np.abs(remaining - series)[window].max())
    print(f"G/M = {G / M:.4f}, D = k M = {D:.4e} m^2/s, tau = a^2/(pi^2 D) = {tau:.1f} s")
    print(f"V/V0 = {Q:.8f}; remaining fraction against Tanaka-Fillmore over t/tau = 0.01..3: {worst:.4f}")
    fig, ax = plt.subplots(figsize=(6.4, 4.2))
    T = np.geomspace(1e-3, 10, 300)
    ax.semilogx(T, tanaka_fillmore(T * tau * D / A**2, G / M), "k-", lw=1, label="Tanaka-Fillmore")
    ax.semilogx(T, tanaka_fillmore(T * tau * D / A**2, 0.0), "k:", lw=1, label="G = 0 (Crank)")
    ax.semilogx(t[1:] / tau, remaining[1:], "o", ms=4, color="C0", label="gelfem, eighth bead")
    ax.set(xlabel="t / tau", ylabel="remaining fraction of the volume change", title="a bead swelling")
    ax.legend(loc="lower left")
    fig.tight_layout()
    fig.savefig(OUT / "bead_kinetics.png", dpi=120)
    # pictures through animate.write: pyvista in a fresh interpreter (dolfinx is loaded here)
    write(OUT, OUT / "bead_panels.png", "c_A", [0.0, 0.03 * tau, 0.3 * tau, 3 * tau], animated=False)
    write(OUT, OUT / "bead.gif", "c_A", None, animated=True)
    gif = json.loads((OUT / "bead.json").read_text())
    print(f"animation: {gif['frames']} frames, {OUT / 'bead.gif'}; {gif['mp4'] or gif['mp4_note']}")
    print(f"figure: {OUT / 'bead_kinetics.png'}")

# %% [markdown]
# ![remaining fraction against Tanaka-Fillmore](figures/bead_kinetics.png)
#
# ![the bead at four times, coloured by its diluted fixed charge](figures/bead_panels.png)
#
# The bead swells first in a surface layer of width sqrt(D t) (the early points), then in
# its slowest mode. The shear modulus slows that mode down against Crank's diffusion
# (alpha_1 = 2.0 instead of pi, since G/M = 0.52): the swollen shell is held in tension by the
# core it pulls on. On tetrahedra of a/4 the history follows the series to within 0.9 % of
# the change over t/tau = 0.01..3 (measured 2026-12-25; 2.2 % on the a/2.5 tetrahedra of
# `CI=true`). The picture is the fixed charge c_A, diluted by the swelling (c_A0 / J): the
# solvent enters from the surface, and the bead grows by 0.007 % in radius (the warp shows
# it only in the numbers). `gelfem view out/demo_bead --animate --out bead.gif` draws every
# saved time.
#
# With the ions coupled and fast (in Donnan equilibrium as the bead swells) the same series
# holds with the constrained modulus M_eff = M + RT c_A^2 / sqrt(c_A^2 + 4 c_s^2), G
# unchanged; a long cylinder has a series of its own (Bessel modes J1(alpha r / a),
# alpha J0(alpha) = 2 (G/M) J1(alpha)). Both are checked in `tests/test_shape_kinetics.py`:
# [verification](verification.md#a-bead-and-a-cylinder-against-their-series).
