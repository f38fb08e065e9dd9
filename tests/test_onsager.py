"""Issue 33: Onsager reciprocity of the electrokinetic coupling on a 1D charged membrane.

A charged gel membrane (thickness l, fixed anions X) between two baths of the same salt, on
the chemo-electro-mechanical level with the Darcy solvent (``bath.other_face``): (a) a small
pressure difference on the second bath (``bath.other_pressure``) at zero current gives the
streaming potential; (b) a small current through the membrane (``bath.other_current``) at
zero pressure difference gives the electro-osmotic solvent flux Q (history/summary
``solvent_flux``: the gel's mean of the Darcy flux, which at steady state in 1D is the flux
through every section). Onsager: the cross-coefficients are equal, i.e. Saxen's relation
(dpsi/dp)_{I=0} = -(Q/I)_{dp=0}.

The reference, derived here from the Nernst-Planck + Darcy equations (not from gelfem). In
the gel: Q = -k (p' + rho_e psi'), rho_e = F sum_a z_a c_a = F X (electroneutral), and
J_a = c_a Q - D_a c_a (ln c_a + z_a F psi / RT)'. With mu_a = ln c_a + z_a F psi / RT and
mu_w = p - RT sum c_a, p' + rho_e psi' = mu_w' + RT sum_a c_a mu_a'. Linearised about the
no-flux state (both baths equal: the gel uniform in its Donnan state c_a), every flux is
uniform at steady state, the coefficients are uniform, so every gradient is uniform. The
double layers are Donnan jumps (mu_a, mu_w continuous across them), and the bath layers at
rest between the gel and the far faces are LAYER / GEL = 2e-7 of the gel (they add that
fraction of the gel's resistances: far below 1e-6). So across the gel Delta mu_w = Delta p
and Delta mu_a = z_a F Delta psi / RT (the far faces' values, the same salt), and
  Q = -(k / l) (Delta p + F X Delta psi),
  I = F sum_a z_a J_a = F X Q - kappa Delta psi / l,  kappa = F^2 sum_a z_a^2 D_a c_a / RT.
(a) I = 0: Delta psi / Delta p = -k F X / (kappa + k F^2 X^2) = -lam,
    Q / Delta p = -(k / l) kappa / (kappa + k F^2 X^2);
(b) Delta p = 0: Q / I = lam, Delta psi / I = -l / (kappa + k F^2 X^2).
The Debye layers are made thin (physics.permittivity_scaling = 1e-4: 96 pm in the baths)
so that the bath layers can be 21 Debye lengths and still 2e-7 of the gel: the model's bath
is at rest (its ions are not carried by the solvent crossing it), which breaks the pair by
the bath layers' share of the resistances (see the report in demos/verification.md).
"""

import math

import pytest

import gelfem
from conftest import summaries_serial_and_two_ranks
from gelfem import scene as scn

R, F, T = 8.314462618, 96485.33212, 293.0
GEL, LAYER = 1e-2, 2e-9  # m: a 1 cm membrane, 2 nm of bath at rest each side (21 Debye lengths)
X, SALT, K = 5.0, 1.0, 1e-13  # mol/m^3 fixed anions, mol/m^3 NaCl in both baths, m^4/(N s)
NACL = [{"name": "Na", "z": 1, "D": 1.33e-9}, {"name": "Cl", "z": -1, "D": 2.03e-9}]
DP, CURRENT = 0.25, 1.3e-6  # Pa, A/m^2: each moves the membrane potential by ~1e-5 RT/F


def closed_form() -> dict:
    """The linearised electrokinetic membrane (module docstring)."""
    cm = (math.sqrt(X * X + 4 * SALT * SALT) - X) / 2  # the gel's Donnan state (1:1 salt)
    c = {"Na": cm + X, "Cl": cm}
    kappa = F * F / (R * T) * sum(sp["z"] ** 2 * sp["D"] * c[sp["name"]] for sp in NACL)
    total = kappa + K * F * F * X * X
    return {
        "psi_per_p": -K * F * X / total,
        "q_per_p": -K / GEL * kappa / total,
        "q_per_i": K * F * X / total,
        "psi_per_i": -GEL / total,
        "coupling": K * F * F * X * X / kappa,  # not small: the electro-osmotic back-flow matters
    }


def membrane(pressure: float = 0.0, current: float = 0.0) -> dict:
    return {
        "model": "chemo-electro-mechanical",
        "geometry": {
            "dim": 1,
            "bath": [GEL + 2 * LAYER],
            "gel": [GEL],
            "symmetry": "none",
            "bulk_size": GEL / 50,
            "interface_size": 1e-11,  # Debye / 9.6
            "growth": 1.15,
        },
        "gel": {"fixed_charge": X, "permeability": K, "shear_modulus": 1e6},  # stiff: strains ~1e-3
        "bath": {
            "salt_initial": SALT,
            "salt": SALT,
            "other_face": "x+",
            "other_salt": SALT,
            "other_pressure": pressure,
            "other_current": current,
        },
        "physics": {"permittivity_scaling": 1e-4},
        "mechanics": {"solvent": "darcy"},
        # the Donnan start is within 1e-6 of the equilibrium's residual, and the first Newton
        # step raises it to ~1 before Newton converges (so on one bath too, either solvent):
        # PETSc's divergence test (1e4 x the first residual) would stop it there
        "numerics": {
            "newton_rtol": 1e-14,
            "newton_atol": 1e-15,
            "petsc": {"snes_divergence_tolerance": 1e30},  # (-1 is "the default" in PETSc 3.22)
        },
        "species": NACL,
        # the steady state is the t < 0 solve (both baths held then); one slab of 1e6 s (13
        # ion times l^2 / D, 100 consolidation times) after it must leave it unchanged
        "time": {"end": 1e6, "adaptive": False, "dt_initial": 1e6, "dt_max": 1e6, "scheme": "dG0"},
        "output": {"png": False, "xdmf": False},
    }


def steady_response(tmp_path, name: str, **drive) -> tuple[float, float]:
    """(membrane potential in V, solvent flux in m/s) of the steady membrane; the slab after
    the steady solve changes the potential by less than 1e-6 of the response (reached 1.2e-8
    with a pressure, 2.1e-7 with a current)."""
    import numpy as np

    out = tmp_path / name
    summary = gelfem.run(scn.parse(membrane(**drive)), out)
    hist = np.genfromtxt(out / "history.csv", delimiter=",", names=True)
    psi, q = summary["membrane_potential"], summary["solvent_flux"]
    print(name, "slab change:", hist["membrane_potential_V"][0] / psi - 1)
    assert hist["membrane_potential_V"][0] == pytest.approx(psi, rel=1e-6)
    return psi, q


@pytest.fixture(scope="module")
def runs(tmp_path_factory):
    """Steady responses to +-DP at zero current and +-CURRENT at zero pressure difference, and
    to half of each (the linearity check)."""
    tmp = tmp_path_factory.mktemp("onsager")
    out = {}
    for s in (1.0, -1.0, 0.5):
        out["p", s] = steady_response(tmp, f"p{s:g}", pressure=s * DP)
        out["i", s] = steady_response(tmp, f"i{s:g}", current=s * CURRENT)
    return out


def _coefficient(runs, drive: str, which: int, size: float) -> float:
    """The response's odd part per unit drive (the even, quadratic part cancels)."""
    return (runs[drive, 1.0][which] - runs[drive, -1.0][which]) / (2 * size)


def test_saxen_relation_holds(runs):
    """(dpsi/dp)_{I=0} = -(Q/I)_{dp=0} to 1e-6 (reached 4.0e-7: the bath layers' share of the
    cell, 2 LAYER / GEL = 4e-7, whose ions the crossing solvent does not carry: measured with
    thicker layers, the ratio is GEL / (GEL + 2 LAYER) to 1e-7 for LAYER = 2e-8 ... 1e-4 m)."""
    streaming = _coefficient(runs, "p", 0, DP)
    osmotic = _coefficient(runs, "i", 1, CURRENT)
    print("streaming potential per Pa", streaming, "electro-osmotic flux per A/m^2", osmotic)
    print("Saxen: ", streaming / -osmotic - 1)
    assert streaming == pytest.approx(-osmotic, rel=1e-6)


def test_coefficients_are_the_linear_electrokinetic_membrane(runs):
    """Each coefficient against the closed form to 3e-5 (reached: dpsi/dp 1.6e-7, Q/dp 2.0e-8,
    Q/I 2.4e-7, dpsi/I 3.4e-6, the bath layers' resistance 1.6e-6 of it); the coupling is not
    small (k F^2 X^2 / kappa = 0.83), and the responses are linear: half the drive gives the
    same one-sided coefficient to 5e-10 (reached up to 5.1e-11)."""
    ref = closed_form()
    assert ref["coupling"] > 0.5
    got = {
        "psi_per_p": _coefficient(runs, "p", 0, DP),
        "q_per_p": _coefficient(runs, "p", 1, DP),
        "q_per_i": _coefficient(runs, "i", 1, CURRENT),
        "psi_per_i": _coefficient(runs, "i", 0, CURRENT),
    }
    for key, value in got.items():
        print(key, value, ref[key], value / ref[key] - 1)
        assert value == pytest.approx(ref[key], rel=3e-5), key
    for drive, size, which in (("p", DP, 0), ("i", CURRENT, 1)):
        full, half = runs[drive, 1.0][which] / size, runs[drive, 0.5][which] / (0.5 * size)
        print(drive, "halved:", half / full - 1)
        assert half == pytest.approx(full, rel=5e-10)


@pytest.mark.mpi
def test_two_ranks_equal_serial(tmp_path):
    """The current-driven membrane under ``mpirun -n 2`` gives the serial response (2e-10;
    reached 1.1e-11, 2.3e-11)."""
    ser, par = summaries_serial_and_two_ranks(tmp_path, membrane(current=CURRENT))
    for key in ("membrane_potential", "solvent_flux"):
        print(key, par[key] / ser[key] - 1)
        assert par[key] == pytest.approx(ser[key], rel=2e-10), key


NO_SOLVENT = {"mechanics": {"solvent": None}, "physics": {"permittivity_scaling": None}}
BAD = [
    ({"bath": {"other_pressure": 1e12}}, "bath.other_pressure"),  # out of bounds
    ({"bath": {"other_current": math.inf}}, "bath.other_current"),
    ({"bath": {"other_face": None, "other_salt": None}}, "bath.other_pressure"),  # no second bath
    ({"mechanics": {"solvent": "instant"}, "bath": {"other_pressure": 0.0}}, "bath.other_face"),
    ({"model": "chemo-electric", "mechanics": {"solvent": None}}, "bath.other_pressure"),  # no solvent
    (
        {"model": "electroneutral", "bath": {"transport": "diffusion", "other_pressure": 0.0}, **NO_SOLVENT},
        "bath.other_current",  # the stagnant rung's face holds zero current
    ),
]


@pytest.mark.parametrize("change,key", BAD, ids=[f"{k}-{i}" for i, (_, k) in enumerate(BAD)])
def test_scene_errors_name_the_key(change, key):
    d = membrane(pressure=DP, current=CURRENT)
    d["model"] = change.get("model", d["model"])
    for section, values in change.items():
        if section != "model":
            d[section].update(values)
            d[section] = {k: v for k, v in d[section].items() if v is not None}
    with pytest.raises(scn.SceneError, match=key.replace(".", r"\.")):
        scn.parse(d)


def test_bad_values_exit_2_naming_the_key(tmp_path):
    """``gelfem check``: a pressure on a level without a permeating solvent, and a current
    out of bounds, exit 2 with one line naming the key (no traceback)."""
    from hostile import check_scene, one_error_line

    rigid = membrane(pressure=DP)
    rigid["model"] = "chemo-electric"
    del rigid["mechanics"]
    for name, d, key in (
        ("rigid", rigid, "bath.other_pressure"),
        ("current", membrane(current=1e7), "bath.other_current"),
    ):
        rc, err = check_scene(tmp_path / f"{name}.toml", d)
        assert rc == 2 and key in one_error_line(err), err
