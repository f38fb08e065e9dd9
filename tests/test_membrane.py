"""Issue 36: a membrane between two baths, and the Maxwell stress (at the end of the file).

A charged gel membrane between two baths of one salt: ``bath.other_face`` holds
a second bath's salt on one outer face at zero net current. The steady membrane potential
against Teorell-Meyer-Sievers (TMS), on the Debye-resolved chemo-electric level and on the
stagnant-bath rung (electroneutral, ``bath.transport = "diffusion"``).

The reference, written here from the theory and not from gelfem: at steady state and zero
current every ion flux J_a is uniform, z+ J+ + z- J- = 0, and the solution is electroneutral
on each side of the two interfaces (sum z c = c_A in the gel, 0 in the baths), which carry the
Donnan jumps (ln c_a + z_a phi continuous). The baths between the far faces and the gel are at
rest (the model's own), so the reference crosses them too: bath | gel | bath, the far faces at
c1 (x-) and c2 (x+). For a 1:1 salt every piece is closed form:
  bath: c linear (J = -D_amb c', D_amb = 2 D+ D- / (D+ + D-)), phi' = -t c'/c, t = (D+ - D-)/(D+ + D-);
  gel:  c+ = c- + X, J (c-/D+ + c+/D-) = -(c+ c-)' integrates to J G = -int (2u + X)/(a u + b) du
        (u = c-, a = 1/D+ + 1/D-, b = X/D-), and phi' = (c-' + J/D-)/c- to
        Delta phi = ln(uR/uL) - (1/D-) [ (X/b) ln(uR/uL) + ((2 - a X/b)/a) ln((a uR + b)/(a uL + b)) ];
  one scalar equation for J (brentq). For a 2:1 salt the same problem is integrated with scipy
(solve_ivp across the three pieces, the Donnan roots by brentq, shooting on J); that solver
is checked against the 1:1 closed form below.
"""

import cmath
import math

import numpy as np
import pytest
from scipy.integrate import quad, solve_ivp
from scipy.optimize import brentq

import gelfem
from conftest import run_cli, scene_toml, summaries_serial_and_two_ranks
from gelfem import scene as scn

RT_F = 8.314462618 * 293.0 / 96485.33212  # V
GEL, BATH, X = 1e-3, 1.2e-3, 5.0  # m, m, mol/m^3: a 1 mm membrane, 0.1 mm of bath at rest each side
LAYER = (BATH - GEL) / 2
NACL = [{"name": "Na", "z": 1, "D": 1.33e-9}, {"name": "Cl", "z": -1, "D": 2.03e-9}]
CACL2 = [{"name": "Ca", "z": 2, "D": 0.79e-9}, {"name": "Cl", "z": -1, "D": 2.03e-9}]
LEVELS = {"chemo-electric": {}, "electroneutral": {"transport": "diffusion"}}


def tms_1to1(c1, c2, Dp, Dm):
    """Membrane potential phi(x+) - phi(x-) (RT/F) of a 1:1 salt, closed form (docstring)."""
    a, b = 1 / Dp + 1 / Dm, X / Dm
    d_amb, t = 2 * Dp * Dm / (Dp + Dm), (Dp - Dm) / (Dp + Dm)

    def u(c):  # the gel's co-ion in Donnan equilibrium with c
        return (math.sqrt(X * X + 4 * c * c) - X) / 2

    def faces(J):
        return c1 - J * LAYER / d_amb, c2 + J * LAYER / d_amb

    def mismatch(J):
        uL, uR = map(u, faces(J))
        return -((2 / a) * (uR - uL) + (X - 2 * b / a) / a * math.log((a * uR + b) / (a * uL + b))) / GEL - J

    bound = 0.999 * min(c1, c2) * d_amb / LAYER
    J = brentq(mismatch, -bound, bound, xtol=1e-30, rtol=1e-15)
    cL, cR = faces(J)
    uL, uR = u(cL), u(cR)
    log_ratio = math.log((a * uR + b) / (a * uL + b))
    gel = math.log(uR / uL) - ((X / b) * math.log(uR / uL) + ((2 - a * X / b) / a) * log_ratio) / Dm
    donnan_left, donnan_right = math.log(cL / (uL + X)), math.log(cR / (uR + X))
    return -t * math.log(cL / c1) + donnan_left + gel - donnan_right - t * math.log(c2 / cR)


def tms_binary(species, c1, c2):
    """Membrane potential (RT/F) of a binary salt z+ : z- by shooting on the cation flux J."""
    (zp, Dp), (zm, Dm) = ((sp["z"], sp["D"]) for sp in species)
    nu_p = -zm if (zp, zm) != (1, -1) else 1  # ions per formula unit (CaCl2: 1 Ca, 2 Cl)

    def slopes(x, s, J, fixed):
        cp, _ = s
        cm = (zp * cp - fixed) / -zm
        A = np.array([[1.0, zp * cp], [zp / -zm, zm * cm]])
        return np.linalg.solve(A, [-J / Dp, zp * J / (zm * Dm)])

    def jump(cp, fixed_new, fixed_old):
        """The other side's cation and the potential step to it (Donnan: c e^{-z y})."""
        cm = (zp * cp - fixed_old) / -zm
        y = brentq(lambda y: zp * cp * math.exp(-zp * y) + zm * cm * math.exp(-zm * y) - fixed_new, -60, 60)
        return cp * math.exp(-zp * y), y

    def across(cp, phi, length, J, fixed):
        sol = solve_ivp(
            slopes, (0, length), [cp, phi], args=(J, fixed), rtol=1e-12, atol=1e-14, method="LSODA"
        )
        cp, phi = sol.y[:, -1]
        if not sol.success or cp <= 0 or zp * cp - fixed <= 0:
            raise ValueError("the flux empties a piece")
        return cp, phi

    def shoot(J):
        try:
            cp, phi = across(nu_p * c1, 0.0, LAYER, J, 0.0)
            cp, y = jump(cp, X, 0.0)
            cp, phi = across(cp, phi + y, GEL, J, X)
            cp, y = jump(cp, 0.0, X)
            return across(cp, phi + y, LAYER, J, 0.0)
        except ValueError:
            return -1.0, 0.0  # too large a flux

    bound = 0.999 * min(c1, c2) * min(Dp, Dm) / LAYER
    J = brentq(lambda J: shoot(J)[0] - nu_p * c2, -bound, bound, xtol=1e-30, rtol=1e-14)
    return shoot(J)[1]


def test_the_binary_reference_is_the_closed_form_for_a_1to1_salt():
    for c2 in (0.2, 3.0, 10.0):
        assert tms_binary(NACL, 1.0, c2) == pytest.approx(tms_1to1(1.0, c2, 1.33e-9, 2.03e-9), rel=1e-9)


def membrane(model, species, c2, **over):
    d = {
        "model": model,
        "geometry": {"dim": 1, "bath": [BATH], "gel": [GEL], "symmetry": "none", "bulk_size": 2e-5},
        "gel": {"fixed_charge": X},
        "bath": {"salt_initial": 1.0, "salt": 1.0, "other_face": "x+", "other_salt": c2, **LEVELS[model]},
        "species": species,
        # the steady state is the t < 0 solve (both baths held then); one slab keeps it
        "time": {"end": 1e-3, "adaptive": False, "dt_initial": 1e-3},
        "output": {"png": False, "xdmf": False},
    }
    for k, v in over.items():
        d.setdefault(k, {}).update(v)
    return d


CASES = [
    ("NaCl", NACL, 0.2, lambda: tms_1to1(1.0, 0.2, 1.33e-9, 2.03e-9)),
    ("NaCl", NACL, 3.0, lambda: tms_1to1(1.0, 3.0, 1.33e-9, 2.03e-9)),
    ("NaCl", NACL, 10.0, lambda: tms_1to1(1.0, 10.0, 1.33e-9, 2.03e-9)),
    ("CaCl2", CACL2, 5.0, lambda: tms_binary(CACL2, 1.0, 5.0)),
]


@pytest.mark.parametrize("model", LEVELS)
@pytest.mark.parametrize("salt,species,c2,reference", CASES, ids=[f"{c[0]}-{c[2]:g}" for c in CASES])
def test_membrane_potential_is_teorell_meyer_sievers(model, salt, species, c2, reference, tmp_path):
    """Steady, zero-current membrane potential against TMS to 1e-4 relative (reached: NaCl
    up to 2e-5, CaCl2 3e-5; the Debye-resolved level also carries its double layers)."""
    s = scn.parse(membrane(model, species, c2))
    summary = gelfem.run(s, tmp_path)
    expected = reference() * RT_F
    got = summary["membrane_potential"]
    print(model, salt, c2, got, expected, got / expected - 1)
    assert got == pytest.approx(expected, rel=1e-4)
    assert abs(expected) > 5e-4  # not trivial: a potential of some mV
    hist = np.genfromtxt(tmp_path / "history.csv", delimiter=",", names=True)
    assert hist["membrane_potential_V"][-1] == pytest.approx(got, rel=1e-9)  # 10 digits in the csv


@pytest.mark.parametrize("model", LEVELS)
def test_after_a_salt_step_the_potential_settles_at_tms(model, tmp_path):
    """The first bath steps from 2 to 1 mM at t = 0 (the second holds 3 mM): the t = 0 row is
    TMS of (2, 3) and the slabs (the face conditions in time) settle at TMS of (1, 3), both to
    1e-4 (reached as the steady cases)."""
    steps = {"end": 1e4, "adaptive": True, "dt_initial": 1e-2, "tolerance": 1e-2, "max_slabs": 400}
    d = membrane(model, NACL, 3.0, bath={"salt_initial": 2.0, "salt": 1.0}, time=steps)
    gelfem.run(scn.parse(d), tmp_path)
    hist = np.genfromtxt(tmp_path / "history.csv", delimiter=",", names=True)
    before, after = (tms_1to1(c1, 3.0, 1.33e-9, 2.03e-9) * RT_F for c1 in (2.0, 1.0))
    print(model, hist["membrane_potential_V"][[0, -1]], before, after)
    assert hist["membrane_potential_V"][0] == pytest.approx(before, rel=1e-4)
    assert hist["membrane_potential_V"][-1] == pytest.approx(after, rel=1e-4)
    assert abs(after - before) > 0.5 * abs(after)  # the step changes it


def test_membrane_potential_two_ranks_equal_serial(tmp_path):
    """One TMS case under ``mpirun -n 2`` gives the serial summary (to 1e-7)."""
    ser, par = summaries_serial_and_two_ranks(tmp_path, membrane("chemo-electric", NACL, 3.0))
    print("two ranks / serial - 1:", par["membrane_potential"] / ser["membrane_potential"] - 1)
    assert par["membrane_potential"] == pytest.approx(ser["membrane_potential"], rel=1e-7)
    for a in ("Na", "Cl"):
        assert par["gel_mean"][a] == pytest.approx(ser["gel_mean"][a], rel=1e-7)


def test_one_bath_is_unchanged_by_the_new_keys():
    """Without the keys the levels' fields are today's (no multiplier field)."""
    from gelfem import levels

    s = scn.parse({**membrane("chemo-electric", NACL, 3.0), "bath": {}})
    lv = levels.compose(s)
    assert [f.name for b in lv.blocks for f in b.fields(s)] == ["ion_Na", "ion_Cl", "phi"]


BAD = [
    ({"bath": {"other_face": "x*"}}, "bath.other_face"),  # unknown face
    ({"bath": {"other_face": "y+"}}, "bath.other_face"),  # no such face in 1D
    ({"bath": {"other_salt": None}}, "bath.other_salt"),  # a face without its salt
    ({"geometry": {"symmetry": "half"}}, "bath.other_face"),
    ({"model": "electroneutral", "bath": {"transport": "stirred"}}, "bath.other_face"),  # gel only
    ({"model": "statistical"}, "bath.other_face"),
    ({"model": "chemo-electro-mechanical"}, "bath.other_face"),
    ({"numerics": {"coupling": "staggered"}, "time": {"adaptive": False}}, "bath.other_face"),
    ({"electrodes": [{"boundary": "x-", "kind": "blocking", "amplitude": 0.01}]}, "bath.other_face"),
]


@pytest.mark.parametrize("change,key", BAD, ids=[f"{k}-{i}" for i, (_, k) in enumerate(BAD)])
def test_scene_errors_name_the_key(change, key):
    d = membrane("chemo-electric", NACL, 3.0)
    d["model"] = change.get("model", d["model"])
    for section, values in change.items():
        if section == "electrodes":
            d[section] = values
        elif section != "model":
            d.setdefault(section, {}).update(values)
            d[section] = {k: v for k, v in d[section].items() if v is not None}
    if d["model"] == "electroneutral":
        d["bath"].setdefault("transport", "diffusion")
    with pytest.raises(scn.SceneError, match=key.replace(".", r"\.")):
        scn.parse(d)


def test_bad_input_exits_2_naming_the_key(tmp_path):
    """The command line: a second bath on the stirred gel-only level, maxwell_stress on a level
    without a deforming gel + bath (exit 2, the key named, no traceback, no run)."""
    stirred = membrane("chemo-electric", NACL, 3.0)
    stirred["model"], stirred["bath"]["transport"] = "electroneutral", "stirred"
    maxwell = membrane("chemo-electric", NACL, 3.0, mechanics={"maxwell_stress": True})
    for name, d, key in (
        ("stirred", stirred, "bath.other_face"),
        ("maxwell", maxwell, "mechanics.maxwell_stress"),
    ):
        f = tmp_path / f"{name}.toml"
        f.write_text(scene_toml(d))
        p = run_cli(["run", f, "--out", tmp_path / name], timeout=120)
        assert p.returncode == 2 and key in p.stderr and "Traceback" not in p.stderr, p.stderr
        assert not (tmp_path / name / "summary.json").exists()


# ---------------------------------------------------------------- the Maxwell stress
EPS0 = 8.8541878128e-12
SCALING = 1e6  # physics.permittivity_scaling: the Debye length 9.6 um (x 1e3), 2e-2 of the half gel
SHEAR, CHI, PHI_P, V_W = 1e7, 0.5, 0.02, 1.8e-5  # a stiff gel: the electric stress strains it linearly


def double_layer(cb=1.0, ca=2.0):
    """The gel's side of the planar double layer of a 1:1 salt (Poisson-Boltzmann):
    (surface traction eps E_s^2 / 2 in Pa, integral of eps E^2 / 2 over the gel in Pa m)."""
    rt, eps = RT_F * 96485.33212, 80 * SCALING * EPS0
    cm = (math.sqrt(ca * ca + 4 * cb * cb) - ca) / 2
    cp = cm + ca
    y_d = math.log(cb / cp)
    y_s = y_d + (cp + cm - 2 * cb) / ca  # the two first integrals meet at the surface

    def first_integral(y):  # eps E^2 / 2 in the gel at potential y (RT/F, against the bath)
        return rt * (cp * (math.exp(-(y - y_d)) - 1) + cm * (math.exp(y - y_d) - 1) + ca * (y - y_d))

    traction = rt * cb * (math.exp(-y_s) + math.exp(y_s) - 2)  # the bath's first integral there
    assert traction == pytest.approx(first_integral(y_s), rel=1e-12)
    # int eps E^2/2 dx = int f (RT/F) dy / |E| = (RT/F) sqrt(eps/2) int sqrt(f) dy
    root = quad(lambda y: math.sqrt(max(first_integral(y), 0.0)), y_d, y_s, epsabs=0, epsrel=1e-13)[0]
    return traction, RT_F * math.sqrt(eps / 2) * root, (cp + cm - 2 * cb) * rt


def uniaxial_modulus(osmotic):
    """d sigma / d F at F = 1 of the gel's 1D (uniaxial, laterally held) network + mixing stress
    in its reference state (prestretch lambda_0: free swelling under ``osmotic``): Flory-Rehner,
    neo-Hookean network W = G/2 (I1 - 3 - 2 ln J) + RT/v_w ((J - phi) ln(1 - phi/J) + chi phi (1 -
    phi/J)) in the prepared state's measures, per its volume."""
    rt = RT_F * 96485.33212

    def energy(i1, j, l0):
        i1t, jt = l0**2 * i1, l0**3 * j
        network = 0.5 * SHEAR * (i1t - 3 - 2 * cmath.log(jt))
        mixing = rt / V_W * ((jt - PHI_P) * cmath.log(1 - PHI_P / jt) + CHI * PHI_P * (1 - PHI_P / jt))
        return (network + mixing) / l0**3

    h = 1e-30  # complex-step derivatives

    def free(lam):  # Cauchy stress of a free isotropic stretch of the prepared gel
        return lam * energy(3 * (lam + 1j * h) ** 2, (lam + 1j * h) ** 3, 1.0).imag / h / (3 * lam**3)

    l0 = math.exp(brentq(lambda s: free(math.exp(s)) - osmotic, 0.0, 3.0, xtol=1e-15))

    def stress(f):
        return energy((f + 1j * h) ** 2 + 2, f + 1j * h, l0).imag / h

    assert stress(1.0) == pytest.approx(osmotic, rel=1e-9)  # the reference state holds pi_D
    return (stress(1 + 1e-4) - stress(1 - 1e-4)) / 2e-4


def free_gel(maxwell):
    return {
        "model": "chemo-electro-mechanical",
        "geometry": {
            "dim": 1,
            "bath": [BATH],
            "gel": [GEL],
            "symmetry": "half",
            "bulk_size": 2e-5,
            "interface_size": 4.8e-7,  # Debye / 20
            "growth": 1.05,
        },
        "gel": {"fixed_charge": 2.0, "shear_modulus": SHEAR, "chi": CHI, "polymer_fraction": PHI_P},
        "bath": {"salt_initial": 1.0, "salt": 1.0},
        "physics": {"permittivity_scaling": SCALING},
        "mechanics": {"maxwell_stress": maxwell},
        "numerics": {"newton_rtol": 1e-14, "newton_atol": 1e-15},
        "species": NACL,
        "time": {"end": 1e-3, "adaptive": False, "dt_initial": 1e-3},
        "output": {"png": False, "xdmf": False},
    }


def test_maxwell_stress_of_the_double_layer_on_a_free_1d_gel():
    """A free 1D gel (half, its surface at x = gel/2) in equilibrium with its bath: the
    electric stress of its double layer, and what it does to the swelling.

    Derivation. 1D, equilibrium, the ions Boltzmann-distributed (c_a = c_a,b e^{-z_a y}, y =
    F psi / RT against the bath). The momentum balance of the whole mixture is d/dx (sigma_net
    - p + T) = 0, T = eps E^2 / 2 the xx Maxwell stress (d T / dx = rho E by Poisson), and the
    solvent's equilibrium makes p - p_bath = pi = RT sum (c_a - c_a,b). Far in the bath all
    three vanish, so sigma_net = pi - T in the gel: without the electric stress (the model
    before) sigma_net = pi. Poisson's first integral: in the bath T = RT sum c_a,b (e^{-z y} -
    1), in the gel T = RT [sum c_a,D (e^{-z (y - y_D)} - 1) + c_A (y - y_D)] (c_a,D, y_D its
    Donnan state); both hold at the surface: y_s = y_D + Delta pi / (RT c_A), and the surface
    traction is T_s = RT sum c_a,b (e^{-z y_s} - 1). Over the gel's side of the layer,
    int T dx = int T dy / |dy/dx| = (RT/F) sqrt(eps/2) int_{y_D}^{y_s} sqrt(T(y)) dy. The
    stiff gel strains linearly: the electric stress changes the stretch by -T / M, M = d
    sigma_net / dF of the uniaxial (laterally held, as the 1D model is) network + mixing
    stress at the reference state, so the swelling ratio of the half gel (length l0) changes
    by Delta Q = -int T dX / (M l0). Left out: the ions' response to that strain (c_A0 / J; ~
    RT c_A / M = 2e-4 of it) and the strain's effect on the field (~ T / M = 3e-5).
    Reached: traction 1.2e-4, the integral 2.5e-4, Delta Q 3.0e-4; asserted 1e-3."""
    traction, integral, osmotic = double_layer()
    M = uniaxial_modulus(osmotic)
    without = gelfem.run(scn.parse(free_gel(False)), None)
    with_ = gelfem.run(scn.parse(free_gel(True)), None)
    dq = with_["swelling_ratio"] - without["swelling_ratio"]
    expected = -integral / (M * GEL / 2)
    print("traction", with_["electric_traction"], traction, "integral", with_["electric_stress_integral"])
    print("integral", integral, "dQ", dq, expected, dq / expected - 1)
    assert with_["electric_traction"] == pytest.approx(traction, rel=1e-3)
    assert with_["electric_stress_integral"] == pytest.approx(integral, rel=1e-3)
    assert dq == pytest.approx(expected, rel=1e-3)
    assert "electric_traction" not in without  # opt in
    assert traction / osmotic > 0.2  # not small against the osmotic pressure it offsets
