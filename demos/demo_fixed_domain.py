# ---
# jupyter:
#   jupytext:
#     text_representation:
#       extension: .py
#       format_name: percent
# ---

# %% [markdown]
# # The Debye layer on a fixed domain (chemo-electric level)
#
# The paper's test case 1 cut to 1D: a 5 mm gel (bound anions c_A = 2 mM) centred in a
# 15 mm NaCl bath, half symmetry, the bath diluted from 2 to 1 mM at t = 0, the domain
# fixed. Nernst-Planck for Na+ and Cl- and Poisson for the potential, on gel and bath:
#
#     dc_a/dt + div( -D_a (grad c_a + z_a c_a F/(RT) grad psi) ) = 0
#     -div( eps grad psi ) = F ( c_Na - c_Cl - c_A ),   c_A = 0 in the bath
#
# The Debye length lambda_D = sqrt(eps RT / (2 F^2 c_s)) is ~10 nm, 1e-6 of the gel: the
# potential jumps by the Donnan potential within a few lambda_D of the interface and is flat
# elsewhere. The mesh resolves that layer on both sides (first cell lambda_D / 4, growing
# geometrically into the bulk); space-time dG(1) slabs follow the transient, from 1 ms slabs
# to 400 s.
#
# What to expect at steady state, in closed form for a 1:1 salt (y = F psi / (RT),
# b = c_A / (2 c_s)):
#
#     gel centre:          c- = (sqrt(c_A^2 + 4 c_s^2) - c_A) / 2,  c+ = c- + c_A
#     Donnan potential:    y_D = -asinh(b)
#     at the interface:    y_i = y_D + (cosh(y_D) - 1) / b   (Poisson-Boltzmann first integral)
#
# Scene: [fixed_domain_1d.toml](fixed_domain_1d.toml); its 2D version is
# [fixed_domain.toml](fixed_domain.toml) (~1 min). Under `CI=true` the bulk cells are coarser.

# %%
import math
import os
import xml.etree.ElementTree as ET
from pathlib import Path

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402

import gelfem  # noqa: E402

DEMOS = Path(__file__).resolve().parent
OUT = Path("out") / "demo_fixed_domain"
# CI=true: a coarser bulk (the layer stays resolved, first cell Debye/4), no pictures of the run
CI = bool(os.environ.get("CI"))
SHORT = {"geometry.bulk_size": 2.5e-4, "geometry.growth": 1.3, "output.png": False} if CI else {}
RT_F = 8.314462618 * 293.0 / 96485.33212  # V


def rank0() -> bool:
    from mpi4py import MPI

    return MPI.COMM_WORLD.rank == 0


# %% [markdown]
# ## Run

# %%
s = gelfem.run(DEMOS / "fixed_domain_1d.toml", OUT, SHORT)

# %% [markdown]
# ## Compare with the closed forms

# %%
c_s, c_A = 1.0, 2.0
b = c_A / (2 * c_s)
c_minus = (math.sqrt(c_A**2 + 4 * c_s**2) - c_A) / 2
y_D = -math.asinh(b)
y_i = y_D + (math.cosh(y_D) - 1) / b
debye = s["mesh"]["debye_length"]
if rank0():
    print(f"gel centre Na {s['gel_center']['Na']:.6f} mM (closed form {c_minus + c_A:.6f})")
    print(f"gel centre Cl {s['gel_center']['Cl']:.6f} mM (closed form {c_minus:.6f})")
    print(f"Donnan potential {1e3 * s['donnan_potential']:.3f} mV (closed form {1e3 * RT_F * y_D:.3f})")
    print(f"interface potential {1e3 * s['interface_potential']:.3f} mV (closed form {1e3 * RT_F * y_i:.3f})")
    print(f"h_min / Debye = {s['mesh']['h_min_over_debye']:.3f}, Debye length {debye:.3e} m")


# %% [markdown]
# ## The fields across the interface
#
# The run wrote `fields.xdmf` (ParaView) with its data in `fields.h5`; here the last time
# step is read with h5py and drawn against the distance from the interface in Debye lengths.


# %%
def last_fields(xdmf: Path) -> tuple[np.ndarray, dict]:
    """(x, {field name: values}) at the last time of a dolfinx XDMF file, sorted by x."""
    import h5py

    root = ET.parse(xdmf).getroot()
    where = root.find(".//Geometry/DataItem").text.strip().split(":")[1]
    fields = {}
    for series in root.iter("Grid"):
        if series.get("CollectionType") == "Temporal":
            last = series.findall("Grid")[-1].find("Attribute/DataItem")
            fields[series.get("Name")] = last.text.strip().split(":")[1]
    with h5py.File(xdmf.with_suffix(".h5"), "r") as h5:
        x = h5[where][:, 0]
        order = np.argsort(x)
        return x[order], {k: h5[p][:, 0][order] for k, p in fields.items()}


if rank0():
    x, f = last_fields(OUT / "fields.xdmf")
    interface = 0.0025  # m: the gel's half thickness
    xi = (x - interface) / debye
    near = np.abs(xi) < 12
    fig, (ax1, ax2) = plt.subplots(1, 2, figsize=(10, 3.8))
    for name, style in (("c_Na [mol/m^3]", "-"), ("c_Cl [mol/m^3]", "--")):
        ax1.plot(1e3 * x, f[name], style, label=name.split()[0])
        ax2.plot(xi[near], f[name][near], style, label=name.split()[0])
    ax1.set(xlabel="x [mm]", ylabel="c [mM]", title="steady state, whole domain")
    ax2b = ax2.twinx()
    ax2b.plot(xi[near], 1e3 * f["psi [V]"][near], "k:", label="psi")
    ax2b.axhline(1e3 * RT_F * y_i, color="grey", lw=0.5)
    ax2b.set_ylabel("psi [mV]")
    ax2.set(xlabel="(x - interface) / Debye length", ylabel="c [mM]", title="the double layer")
    ax1.legend()
    ax2.legend(loc="lower right")
    fig.tight_layout()
    fig.savefig(OUT / "debye_layer.png", dpi=120)
    print(f"figure: {OUT / 'debye_layer.png'}")

# %% [markdown]
# ![steady fields of the 1D paper case, and the Debye layer](figures/debye_layer.png)
#
# Left: the gel (x < 2.5 mm) holds Na+ at 2.414 mM and Cl- at 0.414 mM, the bath 1 mM of
# each. Right: within a few Debye lengths of the interface the concentrations and the
# potential change from the bath's values to the gel's; the potential at the interface itself
# is the Poisson-Boltzmann value (grey line), about half the Donnan potential. gelfem's
# log-concentration variables make this equilibrium exact on any mesh; the run reports
# `h_min/Debye` and warns when the layer is not resolved.
