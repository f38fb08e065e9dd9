"""The statistical model as a run: homogeneous gel, final bath state, and the salt curves."""

from __future__ import annotations

import time
from pathlib import Path

import numpy as np

from ..units import thermal_voltage
from .donnan import donnan_state
from .poisson_boltzmann import interface_potential
from .swelling import BathIons, Material, swelling_ratio
from .. import outfile


def equilibrium(scene, salt: float | None = None, fixed_charge: float | None = None) -> dict:
    """Swelling ratio and Donnan state of the scene's gel in a bath of ``salt`` (mol/m^3)."""
    salt = scene.bath.salt if salt is None else salt
    ca0 = scene.gel.fixed_charge if fixed_charge is None else fixed_charge
    mat = Material.from_scene(scene)
    dim = scene.geometry.dim
    dilute = scene.physics.swell_fixed_charge
    ions = BathIons.from_scene(scene, salt)
    Q = swelling_ratio(mat, ca0, ions, dim, dilute)
    ca = ca0 / Q if dilute else ca0
    z, cb = ions.z, ions.final
    T = scene.physics.temperature
    st = donnan_state(z, cb, ca, temperature=T, relative_permittivity=scene.physics.relative_permittivity)
    _, y0 = interface_potential(z, cb, ca)
    return {
        "swelling_ratio": Q,
        "fixed_charge": ca,
        "state": st,
        "interface_potential": y0 * thermal_voltage(T),
    }


def run(scene, out: Path | None, comm=None, workspace=None, resume: bool = False) -> dict:
    """The statistical theory as a run (serial: rank 0 under mpirun); nothing to resume."""
    from ..collective import serial_run

    return serial_run(comm, out, lambda o: _run(scene, o))


def _run(scene, out: Path) -> dict:
    from .. import summary as summaries

    out = Path(out)
    out.mkdir(parents=True, exist_ok=True)
    t0 = time.perf_counter()
    eq = equilibrium(scene)
    st = eq["state"]
    names = [sp.name for sp in scene.species]
    return summaries.build(
        scene.model,
        {"solve": time.perf_counter() - t0},
        final_time=None,
        gel_center=dict(zip(names, st.c_gel)),
        donnan_potential=st.potential,
        interface_potential=eq["interface_potential"],
        swelling_ratio=eq["swelling_ratio"],
        fixed_charge=eq["fixed_charge"],
        osmotic_pressure=st.osmotic_pressure,
        debye_length={"gel": st.debye_gel, "bath": st.debye_bath},
        mesh=None,
        steps=None,
        newton_iterations=None,
    )


def curves(scene, out: Path, n: int = 61) -> Path:
    """Swelling ratio, Donnan potential and osmotic pressure against bath salt (1e-3..1e3 mM)
    and against fixed charge, as CSV and one PNG."""
    out = Path(out)
    out.mkdir(parents=True, exist_ok=True)
    rows_s = [_curve_row(s, lambda s: equilibrium(scene, salt=s)) for s in np.logspace(-3, 3, n)]
    rows_c = [
        _curve_row(c, lambda c: equilibrium(scene.with_(gel={"fixed_charge": c}), salt=scene.bath.salt))
        for c in np.logspace(-2, 1, n) * scene.gel.fixed_charge
    ]
    head = [
        "swelling_ratio",
        "donnan_potential [V]",
        "osmotic_pressure [Pa]",
        "fixed_charge_swollen [mol/m^3]",
    ]
    for name, first, rows in (
        ("salt_curve.csv", "bath_salt [mol/m^3]", rows_s),
        ("fixed_charge_curve.csv", "fixed_charge [mol/m^3]", rows_c),
    ):
        log = outfile.CsvLog(out / name, [first] + head, fmt=lambda v: f"{v:.10g}")
        log.rows(rows)
        log.close()
    png = out / "statistical_curves.png"
    _curves_png(scene, np.array(rows_s), np.array(rows_c), png)
    outfile.raise_pending()  # (the picture, if the disk was full)
    return png


def _curve_row(x, solve) -> tuple:
    """(x, Q, Donnan potential, osmotic pressure, swollen fixed charge); NaN where there is
    no equilibrium (too soft a network for that salt or charge)."""
    try:
        e = solve(float(x))
    except ValueError:  # SceneError: no equilibrium, the network cannot hold that pressure
        return (x, np.nan, np.nan, np.nan, np.nan)
    return (x, e["swelling_ratio"], e["state"].potential, e["state"].osmotic_pressure, e["fixed_charge"])


def _curves_png(scene, rs: np.ndarray, rc: np.ndarray, png: Path) -> None:
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    fig, ax = plt.subplots(2, 3, figsize=(13, 7.4), layout="constrained")
    labels = ("swelling ratio Q = V/V0", "Donnan potential [mV]", "osmotic pressure [Pa]")
    scale = (1.0, 1e3, 1.0)
    for k in range(3):
        ax[0, k].semilogx(rs[:, 0], rs[:, 1 + k] * scale[k], lw=2)
        ax[0, k].set_xlabel("bath salt [mM]")
        ax[1, k].semilogx(rc[:, 0], rc[:, 1 + k] * scale[k], lw=2, color="C1")
        ax[1, k].set_xlabel(f"fixed charge c_A0 [mM] (bath {scene.bath.salt:g} mM)")
        for a in (ax[0, k], ax[1, k]):
            a.set_ylabel(labels[k])
            a.grid(alpha=0.3, which="both")
    ax[0, 0].axhline(rs[-1, 1], color="0.5", ls=":", lw=1, label="approaching the neutral gel")
    ax[0, 0].legend(fontsize=8, loc="upper right")
    for k in range(2):
        ax[0, k].axvline(scene.bath.salt, color="0.6", ls="--", lw=0.8)
    fig.suptitle(
        f"Statistical theory (Flory-Rehner + Donnan), dim = {scene.geometry.dim}, "
        f"G = {scene.gel.shear_modulus:g} Pa, chi = {scene.gel.chi:g}; reference: gel in "
        f"{scene.bath.salt_initial:g} mM\ntop: against the bath salt (dashed: the scene's "
        f"{scene.bath.salt:g} mM); bottom: against the fixed charge (no equilibrium beyond a "
        "curve's end)"
    )
    outfile.savefig(fig, png)
    plt.close(fig)
