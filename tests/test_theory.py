"""Statistical theory: Donnan, Poisson-Boltzmann interface, Flory-Rehner swelling."""
import math

import numpy as np
import pytest

from gelfem.scene import parse
from gelfem.theory import donnan_1to1, donnan_state, interface_potential, pb_profile
from gelfem.theory.donnan import bath_concentrations
from gelfem.theory.poisson_boltzmann import space_charge
from gelfem.theory.statistical import equilibrium
from gelfem.theory.swelling import (Material, free_stress, neutral_swelling_ratio, prestretch,
                                    swelling_ratio)


@pytest.mark.parametrize("cs,cp,cm,psi_mV,dpi", [(2.0, 3.236068, 1.236068, -12.15, 1150),
                                                   (1.0, 2.414214, 0.414214, -22.25, 2018)])
def test_paper_values(cs, cp, cm, psi_mV, dpi):
    st = donnan_state((1, -1), (cs, cs), 2.0, temperature=293.0)
    assert st.c_gel[0] == pytest.approx(cp, abs=5e-7)
    assert st.c_gel[1] == pytest.approx(cm, abs=5e-7)   # 0.414214, not the printed 1.4142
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
        sp = [type("S", (), {"z": int(v)}) for v in z]
        cb = bath_concentrations(sp, float(rng.uniform(0.01, 10)))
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
    assert st.c_gel[1] / st.c_gel[0] < 1e-11   # co-ions excluded
    assert st.c_gel[0] == pytest.approx(1e6, rel=1e-6)


def test_interface_potential_1to1_formula():
    for ca in (0.1, 2.0, 50.0):
        yD, y0 = interface_potential((1, -1), (1.0, 1.0), ca)
        assert y0 == pytest.approx(yD - math.tanh(yD / 2), rel=1e-12)


@pytest.mark.parametrize("z,cb,ca", [((1, -1), (1.0, 1.0), 2.0), ((2, -1), (1.0, 2.0), 5.0),
                                     ((1, -2), (2.0, 1.0), 0.7)])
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
    assert q_g * q_b < 0   # a double layer: opposite charges on the two sides


def _mat(G=1e4, chi=0.5):
    return Material(G, chi, 0.02, 1.8e-5, 293.0)


def test_reference_state_is_equilibrium():
    m = _mat()
    l0 = prestretch(m, 2.0, 2.0)
    assert l0 > 1.0
    assert swelling_ratio(m, 2.0, 2.0, 2.0, 3) == pytest.approx(1.0, abs=1e-12)
    dpi = donnan_state((1, -1), (2.0, 2.0), 2.0).osmotic_pressure
    assert free_stress(1.0, 3, m, l0) == pytest.approx(dpi, rel=1e-10)


def test_swelling_moderate_and_monotone_in_salt():
    m = _mat()
    Q = swelling_ratio(m, 2.0, 2.0, 1.0, 3)
    assert 1.02 < Q < 1.4   # a few to a few tens of percent
    salts = np.logspace(-3, 3, 25)
    Qs = [swelling_ratio(m, 2.0, 2.0, s, 3) for s in salts]
    assert np.all(np.diff(Qs) < 0)     # swelling falls as salt rises (Ricka & Tanaka)
    neutral = neutral_swelling_ratio(m, 2.0, 2.0, 3)  # the same network without ions
    assert Qs[-1] == pytest.approx(neutral, rel=2e-3)
    assert Qs[0] > 1.5 * neutral


def test_swelling_energy_consistency_complex_step():
    """free_stress is dW/dlambda of the one energy: compare with central differences."""
    from gelfem.theory.swelling import gel_energy
    m = _mat()
    l0 = 1.1
    lam, h = 1.07, 1e-6
    W = lambda l: gel_energy(3 * l**2, l**3, m, l0)  # noqa: E731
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
    assert e2["state"].c_gel[0] < 2.414214   # diluted fixed charge holds fewer counter-ions
    assert e2["swelling_ratio"] < e["swelling_ratio"]  # dilution is a restoring effect
