"""Statistical theory: Donnan, Poisson-Boltzmann interface, Flory-Rehner swelling."""

import math

import numpy as np
import pytest

import closed_forms as ref
from gelfem.scene import SceneError, Species, parse
from gelfem.theory import donnan_1to1, donnan_state, interface_potential, pb_profile
from gelfem.theory.donnan import bath_concentrations, donnan_y_array
from gelfem.theory.poisson_boltzmann import space_charge
from gelfem.theory.statistical import equilibrium
from gelfem.theory.swelling import (
    BathIons,
    Material,
    free_stress,
    neutral_swelling_ratio,
    prestretch,
    swelling_ratio,
)

NACL = BathIons((1, -1), (2.0, 2.0), (1.0, 1.0))


@pytest.mark.parametrize(
    "cs,cp,cm,psi_mV,dpi", [(2.0, 3.236068, 1.236068, -12.15, 1150), (1.0, 2.414214, 0.414214, -22.25, 2018)]
)
def test_paper_values(cs, cp, cm, psi_mV, dpi):
    st = donnan_state((1, -1), (cs, cs), 2.0, temperature=293.0)
    assert st.c_gel[0] == pytest.approx(cp, abs=5e-7)
    assert st.c_gel[1] == pytest.approx(cm, abs=5e-7)  # 0.414214, not the printed 1.4142
    assert st.potential * 1e3 == pytest.approx(psi_mV, abs=0.01)
    assert st.osmotic_pressure == pytest.approx(dpi, abs=1.0)


@pytest.mark.parametrize("ratio", [1e-6, 1e-3, 1.0, 2.0, 1e3, 1e6])
def test_closed_form_1to1_extremes(ratio):
    cs = 1.0
    st = donnan_state((1, -1), (cs, cs), ratio * cs)
    cp, cm = donnan_1to1(cs, ratio * cs)
    assert st.c_gel[0] == pytest.approx(cp, rel=1e-12)
    assert st.c_gel[1] == pytest.approx(cm, rel=1e-12)
    assert st.y == pytest.approx(-math.asinh(ratio / 2), rel=1e-12)


def test_random_valences_electroneutral_and_donnan_product():
    rng = np.random.default_rng(7)
    for _ in range(200):
        n = rng.integers(2, 5)
        z = list(rng.choice([-3, -2, -1, 1, 2, 3], size=n))
        if not (any(v > 0 for v in z) and any(v < 0 for v in z)):
            continue
        cb = rng.uniform(0.01, 10, size=n)
        pos = sum(zi * c for zi, c in zip(z, cb) if zi > 0)
        neg = -sum(zi * c for zi, c in zip(z, cb) if zi < 0)
        cb = [c * (1.0 if zi > 0 else pos / neg) for zi, c in zip(z, cb)]  # electroneutral
        cf = float(10 ** rng.uniform(-4, 4))
        zf = int(rng.choice([-1, 1, -2]))
        st = donnan_state(z, cb, cf, z_fixed=zf)
        charge = sum(zi * c for zi, c in zip(z, st.c_gel)) + zf * cf
        assert abs(charge) <= 1e-10 * (sum(abs(zi) * c for zi, c in zip(z, st.c_gel)) + cf)
        # equal electrochemical potential: (c_gel/c_bath)^(1/z) is the same for every species
        ratio = [(c / b) ** (1.0 / zi) for zi, c, b in zip(z, st.c_gel, cb)]
        assert np.allclose(ratio, ratio[0], rtol=1e-9)


def test_limits():
    st = donnan_state((1, -1), (1.0, 1.0), 0.0)
    assert st.c_gel == (1.0, 1.0) and st.potential == 0.0 and st.osmotic_pressure == 0.0
    st = donnan_state((1, -1), (1.0, 1.0), 1e6)
    assert st.c_gel[1] / st.c_gel[0] < 1e-11  # co-ions excluded
    assert st.c_gel[0] == pytest.approx(1e6, rel=1e-6)


def test_interface_potential_1to1_formula():
    for ca in (0.1, 2.0, 50.0):
        yD, y0 = interface_potential((1, -1), (1.0, 1.0), ca)
        assert y0 == pytest.approx(yD - math.tanh(yD / 2), rel=1e-12)


@pytest.mark.parametrize(
    "z,cb,ca", [((1, -1), (1.0, 1.0), 2.0), ((2, -1), (1.0, 2.0), 5.0), ((1, -2), (2.0, 1.0), 0.7)]
)
def test_pb_profile_residual_and_charge_balance(z, cb, ca):
    p = pb_profile(z, cb, ca)
    sol = p["solution"]
    # the ODE residual reported by solve_bvp, and the closed-form interface value
    assert np.max(sol.rms_residuals) < 1e-7
    yD, y0 = interface_potential(z, cb, ca)
    assert p["y0"] == pytest.approx(y0, rel=1e-6, abs=1e-9)
    # total space charge vanishes: integral of rho dx over gel + bath = 0 (Gauss), integrated
    # with adaptive quadrature on the collocation interpolant
    from scipy.integrate import quad

    gd, bd = 25.0, 25.0

    def rho_at(s_, gel):
        u = sol.sol(s_)
        yv = u[0] if gel else u[2]
        return float(space_charge(z, cb, ca, [yv], [gel])[0])

    q_g = gd * quad(lambda s_: rho_at(s_, True), 0, 1, limit=400, epsabs=1e-12)[0]
    q_b = bd * quad(lambda s_: rho_at(s_, False), 0, 1, limit=400, epsabs=1e-12)[0]
    scale = abs(q_g)
    assert abs(q_g + q_b) < 1e-6 * scale
    assert q_g * q_b < 0  # a double layer: opposite charges on the two sides


def _mat(G=1e4, chi=0.5, network="neo-hookean"):
    return Material(G, chi, 0.02, 1.8e-5, 293.0, network)


@pytest.mark.parametrize(
    "z,n",
    [
        ((1, -1), (1, 1)),
        ((2, -1), (1, 2)),
        ((1, -2), (2, 1)),
        ((2, -2), (1, 1)),
        ((3, -1), (1, 3)),
        ((3, -2), (2, 3)),
    ],
)
def test_salt_is_counted_in_formula_units(z, n):
    """NaCl, CaCl2, Na2SO4, MgSO4, AlCl3, Al2(SO4)3: 1 mM of the salt is n_a mM of each ion."""
    sp = [Species("A", z[0], 1e-9), Species("B", z[1], 1e-9)]
    assert bath_concentrations(sp, 1.5) == pytest.approx([1.5 * n[0], 1.5 * n[1]], rel=1e-15)


def test_explicit_stoichiometry_and_its_checks():
    mix = [
        {"name": "Na", "z": 1, "D": 1e-9, "stoichiometry": 1.0},
        {"name": "Ca", "z": 2, "D": 1e-9, "stoichiometry": 1.0},
        {"name": "Cl", "z": -1, "D": 1e-9, "stoichiometry": 3.0},
    ]
    s = parse({"model": "chemo-electric", "species": mix})
    assert bath_concentrations(s.species, 2.0) == (2.0, 2.0, 6.0)
    bad = [dict(d) for d in mix]
    bad[2]["stoichiometry"] = 2.0
    with pytest.raises(SceneError, match="not electroneutral.*Na, Ca, Cl"):
        parse({"model": "chemo-electric", "species": bad})
    with pytest.raises(SceneError, match="species.stoichiometry: .*missing for Cl"):
        parse({"model": "chemo-electric", "species": mix[:2] + [{"name": "Cl", "z": -1, "D": 1e-9}]})
    with pytest.raises(SceneError, match="not one binary salt"):
        parse(
            {
                "model": "chemo-electric",
                "species": [{k: v for k, v in d.items() if k != "stoichiometry"} for d in mix],
            }
        )


def test_vectorised_donnan_is_the_closed_form():
    """donnan_y_array (the DE boundary values) against the closed forms over seven decades of
    fixed charge: -asinh(c_A / 2 c_s) for 1:1, the positive root of the electroneutrality
    polynomial for 2:1 and 1:2 (closed_forms; from c_A = 0.7 on: at 1e-3 the log of a root
    near 1 loses digits), and the bracketed root written in closed_forms for all of them."""
    fixed = np.array([0.0, 1e-3, 0.7, 2.0, 50.0, 1e4])
    salts = (("NaCl", (1, -1), (1.0, 1.0)), ("CaCl2", (2, -1), (1.0, 2.0)), ("Na2SO4", (1, -2), (2.0, 1.0)))
    for salt, z, cb in salts:
        y = donnan_y_array(z, cb, fixed)
        if salt == "NaCl":
            assert y == pytest.approx(-np.arcsinh(fixed / 2.0), rel=5e-14, abs=1e-15)  # reached 6.7e-15
        else:
            poly = [-math.log(ref.salt_donnan(salt, 1.0, f)[0][0] / cb[0]) / z[0] for f in fixed[2:]]
            assert y[2:] == pytest.approx(poly, rel=1e-13)  # reached 1.3e-14 (np.roots)
        root = [ref.donnan_y(z, cb, f) for f in fixed]
        assert y == pytest.approx(root, rel=1e-14, abs=1e-15)  # reached 8.9e-16
        assert abs(y[0]) < 1e-15 and np.all(np.diff(y) < 0)  # more fixed anions, lower potential


@pytest.mark.parametrize("salt", ["NaCl", "CaCl2", "Na2SO4"])
def test_donnan_state_against_the_polynomial_root(salt):
    for s_, cA in ((2.0, 2.0), (1.0, 2.0), (0.1, 5.0)):
        c_gel, c_bath = ref.salt_donnan(salt, s_, cA)
        sc = parse({"model": "chemo-electric", "species": ref.species(salt)})
        st = donnan_state([sp.z for sp in sc.species], bath_concentrations(sc.species, s_), cA)
        assert st.c_bath == pytest.approx(c_bath, rel=1e-15)
        assert st.c_gel == pytest.approx(c_gel, rel=1e-12)  # measured ~1e-15


@pytest.mark.parametrize("network", ["neo-hookean", "flory-rehner"])
@pytest.mark.parametrize("salt", ["NaCl", "CaCl2", "Na2SO4"])
@pytest.mark.parametrize("dim", [1, 2, 3])
def test_statistical_swelling_against_the_hand_stress_balance(salt, dim, network):
    """Q of the statistical level against the stress balance written in the test (measured
    <= 1.2e-12 for every salt, network and dimension)."""
    sc = parse(
        {
            "model": "statistical",
            "species": ref.species(salt),
            "gel": {"network": network},
            "geometry": {"dim": dim},
        }
    )
    Q_ref, l0_ref = ref.swelling(salt, 2.0, 1.0, 2.0, dim, network=network)
    e = equilibrium(sc)
    assert e["swelling_ratio"] == pytest.approx(Q_ref, rel=1e-11)
    assert prestretch(Material.from_scene(sc), 2.0, BathIons.from_scene(sc)) == pytest.approx(
        l0_ref, rel=1e-11
    )
    c_gel, _ = ref.salt_donnan(salt, 1.0, 2.0 / Q_ref)  # the diluted charge's Donnan
    assert e["state"].c_gel == pytest.approx(c_gel, rel=1e-10)
    assert Q_ref > 1.009  # the test is not trivial


def test_no_salt_change_no_swelling_any_salt():
    for salt in ("NaCl", "CaCl2", "Na2SO4"):
        sc = parse(
            {"model": "statistical", "species": ref.species(salt), "bath": {"salt_initial": 2.0, "salt": 2.0}}
        )
        assert equilibrium(sc)["swelling_ratio"] == pytest.approx(1.0, abs=1e-12)  # measured 1e-13


def test_no_equilibrium_is_a_scene_error_naming_the_keys():
    with pytest.raises(SceneError, match=r"^gel.shear_modulus, gel.fixed_charge, bath.salt: "):
        parse(
            {"model": "statistical", "gel": {"fixed_charge": 5.0}, "bath": {"salt_initial": 0.5, "salt": 0.5}}
        )
    parse(
        {
            "model": "chemo-electric",
            "gel": {"fixed_charge": 5.0},  # no swelling: no check
            "bath": {"salt_initial": 0.5, "salt": 0.5},
        }
    )


def test_swelling_moderate_and_monotone_in_salt():
    m = _mat()
    Q = swelling_ratio(m, 2.0, NACL, 3)
    assert Q == pytest.approx(ref.swelling("NaCl", 2.0, 1.0, 2.0, 3)[0], rel=2e-13)  # reached 1.9e-14
    salts = np.logspace(-3, 3, 25)
    Qs = [swelling_ratio(m, 2.0, BathIons((1, -1), (2.0, 2.0), (s, s)), 3) for s in salts]
    assert np.all(np.diff(Qs) < 0)  # swelling falls as salt rises (Ricka & Tanaka)
    neutral = neutral_swelling_ratio(m, 2.0, NACL, 3)  # the same network without ions
    assert Qs[-1] == pytest.approx(neutral, rel=2e-3)
    assert Qs[0] > 1.5 * neutral


def test_swelling_energy_consistency_complex_step():
    """free_stress is dW/dlambda of the one energy: compare with central differences."""
    from gelfem.theory.swelling import gel_energy

    for network in ("neo-hookean", "flory-rehner"):
        m = _mat(network=network)
        l0 = 1.1
        lam, h = 1.07, 1e-6
        W = lambda s: gel_energy(3 * s**2, s**3, m, l0)  # noqa: E731
        fd = (W(lam + h) - W(lam - h)) / (2 * h)
        assert free_stress(lam, 3, m, l0) == pytest.approx(lam * fd / (3 * lam**3), rel=1e-7)


def test_statistical_run_paper_values_held_and_diluted():
    held = parse({"model": "statistical", "physics": {"swell_fixed_charge": False}})
    e = equilibrium(held)
    assert e["state"].c_gel[0] == pytest.approx(2.414214, abs=1e-6)
    assert e["state"].c_gel[1] == pytest.approx(0.414214, abs=1e-6)
    dil = parse({"model": "statistical"})
    e2 = equilibrium(dil)
    assert e2["fixed_charge"] == pytest.approx(2.0 / e2["swelling_ratio"], rel=1e-12)
    assert e2["state"].c_gel[0] < 2.414214  # diluted fixed charge holds fewer counter-ions
    assert e2["swelling_ratio"] < e["swelling_ratio"]  # dilution is a restoring effect


@pytest.mark.parametrize("model", ["statistical", "chemo-electro-mechanical", "discrete-element"])
def test_no_equilibrium_exits_2_in_one_line_before_running(tmp_path, model):
    from conftest import run_cli

    f = tmp_path / "s.toml"
    f.write_text(
        f'model = "{model}"\n[gel]\nfixed_charge = 5.0\nshear_modulus = 1e4\n'
        "[bath]\nsalt_initial = 0.5\nsalt = 0.5\n"
    )
    p = run_cli(["run", f, "--out", tmp_path / "out"])
    assert p.returncode == 2
    lines = p.stderr.strip().splitlines()
    assert len(lines) == 1 and "gel.shear_modulus, gel.fixed_charge, bath.salt" in lines[0]
    assert not (tmp_path / "out").exists()  # nothing ran


def test_run_prints_the_bath_ions_it_derived(tmp_path):
    from conftest import run_cli

    f = tmp_path / "s.toml"
    sp = "".join(f'[[species]]\nname = "{d["name"]}"\nz = {d["z"]}\nD = 1e-9\n' for d in ref.species("CaCl2"))
    f.write_text('model = "statistical"\n[bath]\nsalt_initial = 2.0\nsalt = 1.0\n' + sp)
    p = run_cli(["run", f, "--out", tmp_path / "out"])
    assert p.returncode == 0, p.stderr
    assert "bath ions before t = 0: Ca 2 mM, Cl 4 mM; after: Ca 1 mM, Cl 2 mM" in p.stdout


def _first_stable_root(f, lo: float, hi: float, n: int = 150_001) -> float:
    """The first sign change of f from below on a dense grid of [lo, hi], refined by brentq."""
    from scipy.optimize import brentq

    s = np.linspace(lo, hi, n)
    v = np.array([f(a) for a in s])
    k = int(np.flatnonzero((v[:-1] < 0) & (v[1:] >= 0))[0])
    return brentq(f, s[k], s[k + 1], xtol=1e-15, rtol=1e-15)


def test_stretch_solver_finds_the_stable_root_of_a_soft_gel():
    """Issue 34 item 6: at G = 3 kPa the stress of the prepared gel peaks 2 Pa above the initial
    bath's Donnan pressure between two roots 0.07 apart in ln lambda (the stable one first). A
    bracket doubled from lambda = 1 stepped over both and reported no equilibrium (exit 2).
    The reference: the stress balance by hand (closed_forms.stress) scanned at 1e-5 in ln lambda."""
    G, p0 = 3e3, ref.donnan([1, -1], [2.0, 2.0], 2.0)["pressure"]

    def hand(a, l0=1.0, dim=3, p=p0):
        return ref.stress(l0 * math.exp(a), l0**3 * math.exp(dim * a), G, 0.5, 0.02, 1.8e-5, 293.0, 2.0) - p

    l0_ref = math.exp(_first_stable_root(hand, 0.0, 1.5))
    assert l0_ref == pytest.approx(1.68706, abs=1e-5)  # the root the issue found by a scan
    mat = Material(G, 0.5, 0.02, 1.8e-5, 293.0)
    assert prestretch(mat, 2.0, NACL) == pytest.approx(l0_ref, rel=1e-10)  # measured 2e-14

    def final(a):  # the 1 mM bath, the charge diluted
        return hand(a, l0_ref, 3, ref.donnan([1, -1], [1.0, 1.0], 2.0 / math.exp(3 * a))["pressure"])

    Q_ref = math.exp(3 * _first_stable_root(final, 0.0, 1.5, n=15_001))
    assert swelling_ratio(mat, 2.0, NACL) == pytest.approx(Q_ref, rel=1e-10)
    sc = parse({"model": "statistical", "gel": {"shear_modulus": G}, "geometry": {"dim": 3}})
    assert equilibrium(sc)["swelling_ratio"] == pytest.approx(Q_ref, rel=1e-10)
