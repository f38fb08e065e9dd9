# ---
# jupyter:
#   jupytext:
#     text_representation:
#       extension: .py
#       format_name: percent
# ---

# %% [markdown]
# # Equilibrium swelling against the bath salt (statistical theory)
#
# A homogeneous gel in equilibrium: its total swelling pressure is zero. With the network
# (neo-Hookean, G/2 (I1 - 3 - 2 ln J)), Flory-Huggins mixing (chi) and the Donnan pressure of
# the ions, in a free direction of principal stretch L (J = L^dim relative to the prepared
# state, phi = phi0 / J):
#
#     G (L^2 - 1) / J + RT/v1 (ln(1 - phi) + phi + chi phi^2) = Delta pi(c_A, c_s)
#     Delta pi = RT sum_a (c_a,gel - c_a,bath),   c_A = c_A0 / Q
#
# The ions are at the Donnan state of the diluted charge: the one root y = F psi_D/(RT) of
# sum_a z_a c_a,bath exp(-z_a y) - c_A = 0 (for a 1:1 salt, c+ c- = c_s^2 and
# c+ = c- + c_A). The reference (Q = 1) is the gel equilibrated in the initial 2 mM bath, as
# in every level of gelfem.
#
# This demo sweeps the bath salt from 0.1 to 100 mM through the Python API (each call
# ~10 ms, no files) for two salts: NaCl and CaCl2 (`bath.salt` is the formula unit's
# concentration: 1 mM CaCl2 = 1 mM Ca2+ + 2 mM Cl-). Scene:
# [statistical.toml](statistical.toml) (3D free swelling; `gelfem curves` draws the same
# curves from the command line).

# %%
import csv
from pathlib import Path

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402

import gelfem  # noqa: E402

DEMOS = Path(__file__).resolve().parent
OUT = Path("out") / "demo_statistical"
SALTS = {
    "NaCl": [{"name": "Na", "z": 1, "D": 1.33e-9}, {"name": "Cl", "z": -1, "D": 2.03e-9}],
    "CaCl2": [{"name": "Ca", "z": 2, "D": 0.79e-9}, {"name": "Cl", "z": -1, "D": 2.03e-9}],
}

# %% [markdown]
# ## The sweep

# %%
scene = DEMOS / "statistical.toml"
rows = []
for salt_name, species in SALTS.items():
    for c_s in np.logspace(-1, 2, 31):
        s = gelfem.run(scene, overrides={"bath.salt": float(c_s), "species": species})
        cation, anion = (sp["name"] for sp in species)
        rows.append(
            {
                "salt": salt_name,
                "c_s [mM]": float(c_s),
                "Q": s["swelling_ratio"],
                "c_A [mM]": s["fixed_charge"],
                "cation [mM]": s["gel_center"][cation],
                "anion [mM]": s["gel_center"][anion],
                "psi_D [V]": s["donnan_potential"],
                "pi [Pa]": s["osmotic_pressure"],
            }
        )
OUT.mkdir(parents=True, exist_ok=True)
with open(OUT / "salt_curves.csv", "w", newline="") as fh:
    w = csv.DictWriter(fh, fieldnames=list(rows[0]))
    w.writeheader()
    w.writerows(rows)

# %% [markdown]
# ## The result

# %%
for r in rows:
    if abs(r["c_s [mM]"] - 1.0) < 1e-9:
        print(
            f"{r['salt']:6s} at 1 mM: Q = {r['Q']:.6f}, c_A = {r['c_A [mM]']:.4f} mM, "
            f"gel cation {r['cation [mM]']:.4f} / anion {r['anion [mM]']:.4f} mM, "
            f"psi_D = {1e3 * r['psi_D [V]']:.2f} mV, pi = {r['pi [Pa]']:.0f} Pa"
        )
fig, axes = plt.subplots(1, 3, figsize=(12, 3.6))
for salt_name, style in (("NaCl", "-"), ("CaCl2", "--")):
    sel = [r for r in rows if r["salt"] == salt_name]
    c = [r["c_s [mM]"] for r in sel]
    axes[0].semilogx(c, [r["Q"] for r in sel], style, label=salt_name)
    axes[1].semilogx(c, [1e3 * r["psi_D [V]"] for r in sel], style, label=salt_name)
    axes[2].semilogx(c, [r["pi [Pa]"] for r in sel], style, label=salt_name)
axes[0].axhline(1.0, color="grey", lw=0.5)
axes[0].set(xlabel="bath salt [mM]", ylabel="Q = V/V0", title="swelling (Q = 1 at 2 mM)")
axes[1].set(xlabel="bath salt [mM]", ylabel="psi_D [mV]", title="Donnan potential")
axes[2].set(xlabel="bath salt [mM]", ylabel="Delta pi [Pa]", title="ionic osmotic pressure")
for ax in axes:
    ax.legend()
fig.tight_layout()
fig.savefig(OUT / "salt_curves.png", dpi=120)
print(f"figure: {OUT / 'salt_curves.png'}, numbers: {OUT / 'salt_curves.csv'}")

# %% [markdown]
# ![swelling ratio, Donnan potential and osmotic pressure against the bath salt](figures/salt_curves.png)
#
# Diluting the bath swells the gel: the fewer the ions outside, the larger the Donnan excess
# inside and its osmotic pressure; at high salt the bath screens the charge and the gel
# deswells towards its neutral state. The divalent Ca2+ neutralises the bound anions with
# half as many ions, so its Donnan pressure is smaller and the gel's volume changes less with
# the salt (each curve is relative to its own gel equilibrated in 2 mM of that salt). The
# same energy gives every field level its stress, so their steady states reproduce these
# numbers (see [demo_swelling.py](demo_swelling.py)).
