"""The solvent (Darcy) block of the chemo-electro-mechanical level (``mechanics.solvent =
"darcy"``) against independent results: the statistical swelling (hand-written stress balance)
with the Donnan ions of the diluted charge, monotone swelling of the paper's 1D gel at a
realistic permeability, the instant model's history at a very large one, Terzaghi
consolidation with c_v = k M (M from an energy written in the tests), the porous-media level's
history, conservation of ions in a closed domain, serial = 2 ranks."""

import json

import numpy as np
import pytest
from scipy.optimize import brentq

import closed_forms as ref
from closed_forms import terzaghi_degree
from conftest import run_cli, run_mpi, scene_toml
from gelfem import scene as scn
from test_porous_media import energy_1d, material, modulus_with_ions, reference_stretch

GEO = {"dim": 1, "bath": [0.015], "gel": [0.005], "symmetry": "half", "growth": 1.3, "bulk_size": 2.5e-4}


def scene_dict(**over):
    d = {
        "model": "chemo-electro-mechanical",
        "geometry": dict(GEO),
        "gel": {"permeability": 1e-14},
        "bath": {"salt_initial": 2.0, "salt": 1.0},
        "mechanics": {"solvent": "darcy"},
        "time": {"end": 1e6, "scheme": "dG1", "tolerance": 1e-3, "dt_max": 2e5},
        "output": {"xdmf": False, "png": False},
    }
    for k, v in over.items():
        d.setdefault(k, {}).update(v)
    return d


def run_scene(tmp_path, d, name, mpi=False):
    f = tmp_path / f"{name}.toml"
    f.write_text(scene_toml(d))
    if mpi:
        run_mpi(["-m", "gelfem.cli", "run", f, "--out", tmp_path / name])
    else:
        p = run_cli(["run", f, "--out", tmp_path / name])
        assert p.returncode == 0, p.stdout[-2000:] + p.stderr[-3000:]
    out = tmp_path / name
    rows = np.genfromtxt(out / "history.csv", delimiter=",", names=True)
    return json.loads((out / "summary.json").read_text()), rows


@pytest.fixture(scope="module")
def paper_1d(tmp_path_factory):
    """The paper's gel and bath in 1D (half), k = 1e-14, to 1e6 s."""
    return run_scene(tmp_path_factory.mktemp("darcy"), scene_dict(), "paper")


def test_steady_state_is_the_statistical_swelling(paper_1d):
    s, _ = paper_1d
    assert s["solvent"] == "darcy" and s["permeability"] == 1e-14
    Q_ref, _ = ref.swelling("NaCl", 2.0, 1.0, 2.0, 1)  # hand-written balance, not gelfem's
    assert s["statistical"]["swelling_ratio"] == pytest.approx(Q_ref, rel=1e-11)
    # the instant model's transient test reaches 2.6e-7 (its bound 3e-6); measured 2.8e-7
    assert s["swelling_ratio"] == pytest.approx(Q_ref, rel=3e-6)
    c_gel, _ = ref.salt_donnan("NaCl", 1.0, 2.0 / s["swelling_ratio"])
    assert [s["gel_center"][n] for n in ("Na", "Cl")] == pytest.approx(c_gel, rel=3e-5)
    assert s["fixed_charge_change"] < 1e-10


def test_paper_gel_swells_monotonically_at_the_solvents_pace(paper_1d):
    """No jump to 1.19 at t = 0+ (the instant model): the solvent takes ~1e4 s, the gel
    swells monotonically to Q."""
    s, rows = paper_1d
    t, q = rows["t_s"], rows["swelling_ratio"]
    Q = s["statistical"]["swelling_ratio"]
    swell = Q - 1
    assert swell > 0.04
    assert s["swelling_monotone"] is True
    assert np.diff(q).min() > -1e-5 * swell  # measured -6.7e-7
    assert q.max() - Q < 1e-5 * swell  # measured -6.3e-6 (from below)
    # the first second: the consolidation layer sqrt(c_v t), Terzaghi's early U = 2 sqrt(T/pi)
    # = 6.6e-3 of the swelling where the surface is drained into the far bath's composition (a
    # stirred bath); the bath at rest here can only slow it (comparison principle), so that is
    # an upper bound: measured 2.4e-3 (the bath's ions leave the surface slowly)
    H, k = 0.0025, 1e-14
    tau = H**2 / (k * modulus_with_ions(scn.parse(scene_dict())))
    early = terzaghi_degree(1.0 / tau)
    print(f"first second: {(q[t <= 1.0].max() - 1) / swell:.3g} of the swelling, Terzaghi {early:.3g}")
    assert q[t <= 1.0].max() - 1 < early * swell
    # half the swelling at linear theory's Terzaghi time 0.197 H^2 / (k M_eff), M_eff the
    # network's constrained modulus plus the Donnan one (5.81e3 s); measured 6.32e3 s (+8.8 %:
    # the bath at rest slows the start, and the swelling is not small, 4 %)
    half = np.interp(1 + swell / 2, q, t)
    print(f"half swelling at {half:.4g} s, linear theory {ref.terzaghi_time(0.5) * tau:.4g} s")
    assert half == pytest.approx(ref.terzaghi_time(0.5) * tau, rel=0.1)


def _cem(d, level=None, bath_mixing=1.0, closed=False):
    """A chemo-electro-mechanical problem of the scene dict d, equilibrated at its initial bath."""
    from gelfem.fem import problem as ce
    from gelfem.fem.solvers.build import equilibrium_solver
    from gelfem.fem.mesh import load_mesh

    s = scn.parse(d)
    p = ce.build(s, load_mesh(s), bath_mixing=bath_mixing, closed=closed, level=level)
    ce.set_bath(p, s.bath.salt_initial)
    ce.donnan_guess(p, s.bath.salt_initial)
    sol = equilibrium_solver(p)
    assert sol.solve().converged
    sol.destroy()
    return p


def _volume_ratio(p):
    from mpi4py import MPI

    from gelfem.fem.blocks import network as mechanics
    from gelfem.fem.forms import npp as npp_forms
    from gelfem.fem.output import probes

    dx, _, _ = npp_forms.measures(p.smesh.mesh, p.smesh.cell_tags, p.data, True, 1)
    f = mechanics.gel_forms(p, dx)
    V0 = probes.integrate(f["volume0"], MPI.COMM_WORLD)
    return lambda: probes.integrate(f["volume"], MPI.COMM_WORLD) / V0


def _history(p, end, dt_max, tol, salt=1.0):
    from gelfem.fem import problem as ce
    from gelfem.fem.stepping.march import march

    ratio = _volume_ratio(p)
    ce.set_bath(p, salt)
    ce.exchange_bath(p, p.scene.bath.salt_initial, salt)
    return np.array([(st.t, ratio()) for st in march(p, end, 1e-3, dt_max, tol, 4000)])


def _gap(a, b, t_min):
    """Largest relative gap of history b from a (interpolated in log t), for t >= t_min."""
    m = b[:, 0] >= t_min
    ai = np.interp(np.log(b[m, 0]), np.log(a[:, 0]), a[:, 1])
    return float(np.max(np.abs(b[m, 1] - ai) / ai))


def test_large_permeability_reproduces_the_instant_history():
    """k = 1e-5 (poroelastic time ~1e-8 s): with the ions moving with the network, as in the
    instant model, V/V0(t) is the instant model's. The instant model has no electro-osmosis:
    its limit is Darcy's law without the electric body force, with the far bath's solvent
    potential at the gel's surface (m = 0 through the bath). (The level as run, the ions
    carried by the solvent against the electro-osmotic back-flow and the bath at rest, swells
    far slower: test_stagnant_bath.)"""
    from gelfem import levels
    from gelfem.fem.blocks.ions import IonTransport, Poisson
    from gelfem.fem.blocks.network import BathMeshMotion, NetworkMechanics
    from gelfem.fem.blocks.solvent import DarcySolvent

    darcy = DarcySolvent(carry_ions=False, electro_osmosis=False, bath_at_rest=False)
    blocks = (IonTransport(), Poisson(), NetworkMechanics(), BathMeshMotion(), darcy)
    network = levels.Level("cem-ions-with-network", "gel+bath", blocks)
    d = scene_dict(gel={"permeability": 1e-5})
    a = _history(_cem(dict(d, mechanics={"solvent": "instant"})), 300.0, 50.0, 2e-4)
    b = _history(_cem(d, level=network), 300.0, 50.0, 2e-4)
    assert a[:, 1].max() > 1.15  # the instant jump
    # the first slabs (1 ms) do not resolve tau: 3.2e-3 at the end of the first, 7.6e-5 of the
    # second, 1.8e-6 of the third. From 10 ms on: 2.2e-5, the interpolation between the two
    # runs' slab ends (the Darcy run's slab control also watches the displacement; on the same
    # slabs the histories agreed to 4.4e-9)
    assert _gap(a, b, 1e-3) < 1e-2
    assert _gap(a, b, 1e-2) < 2e-4


def test_consolidation_follows_terzaghi():
    """Ions uncoupled (couple_ions = false), the osmotic pressure steps by 0.1 % at t = 0: the
    1D gel (drained at its interface with the bath, impermeable and fixed on the symmetry
    plane) settles as U(T) = 1 - sum 8/((2m+1)^2 pi^2) exp(-(2m+1)^2 pi^2 T/4), T = c_v t/H^2,
    c_v = k M with M = W''(1) of the energy written in test_porous_media."""
    from gelfem.fem.stepping.march import march
    from gelfem.fem.output.probes import NodeProbe

    H, k = 0.0025, 1e-14
    pi0 = ref.donnan_1to1(2.0, 2.0)["pressure"]
    pe = pi0 * 1.001
    d = scene_dict(
        geometry={"bulk_size": H / 100},
        bath={"salt": 2.0},
        mechanics={"couple_ions": False, "eigen_pressure": pi0},
    )
    p = _cem(d)  # the reference holds pi0
    l0 = reference_stretch(p.scene)  # closed_forms, as the energy and M
    h = 1e-30

    def dW(lam):  # complex step: exact to rounding
        return energy_1d(lam + 1j * h, p.scene, l0).imag / h

    assert dW(1.0) == pytest.approx(pi0, rel=1e-9)
    M = ref.constrained_modulus(l0, **material(p.scene))
    tau = H**2 / (k * M)
    settlement = (brentq(lambda x: dW(x) - pe, 0.99, 1.01, xtol=1e-16) - 1) * H
    p.mech.eigen_pressure.value = pe / p.mech.p_ref  # the load at t = 0
    top = NodeProbe(p.W1, [H])
    col = p.layout.offset("d")
    rows = [
        (st.t, top.values(p.w1, p.nf)[col] * p.data.length)
        for st in march(p, 3 * tau, 1e-5 * tau, tau, 1e-3, 2000)
    ]
    t, u = np.array(rows).T
    errs = [np.interp(T * tau, t, u) / settlement / terzaghi_degree(T) - 1 for T in (0.1, 0.5, 1.0, 2.0)]
    print("Terzaghi, relative errors at T = 0.1, 0.5, 1, 2:", errs)
    assert np.abs(errs).max() < 1.2e-3, errs  # measured 8.4e-4 (0.5.2; the bath at rest: k x 1e4)


def test_porous_media_level_gives_the_same_swelling_history():
    """The paper's 1D gel at k = 1e-14: the Debye-resolved level (bath stirred, D x 1e4, as
    the gel-only level's surface values assume) against the electroneutral porous-media level.
    They differ by the double layer (Debye / gel ~ 3e-6), the mesh and Darcy's law: the full
    model's has the electric body force on the pore fluid (electro-osmosis), the porous-media
    level's not (yet): 1.0e-2 of the swelling (1.05e-3 without it)."""
    from gelfem.fem import problem as ce
    from gelfem.fem.blocks.network import gel_forms
    from gelfem.fem.mesh import load_mesh
    from gelfem.fem.output import probes
    from gelfem.fem.stepping.march import march
    from mpi4py import MPI

    a = _history(_cem(scene_dict(), bath_mixing=1e4), 1e6, 2e5, 1e-3)
    s = scn.parse(dict(scene_dict(), model="porous-media", mechanics={}))
    g = ce.build(s, load_mesh(s))
    ce.donnan_guess(g, s.bath.salt_initial)
    ce.exchange_bath(g, 2.0, 1.0)
    f = gel_forms(g, g.measures().dx)
    V0 = probes.integrate(f["volume0"], MPI.COMM_WORLD)
    b = np.array(
        [
            (st.t, probes.integrate(f["volume"], MPI.COMM_WORLD) / V0)
            for st in march(g, 1e6, 1e-3, 2e5, 1e-3, 4000)
        ]
    )
    swell = a[-1, 1] - 1
    m = b[:, 0] >= 1.0
    ai = np.interp(np.log(b[m, 0]), np.log(a[:, 0]), a[:, 1])
    gap = np.max(np.abs(b[m, 1] - ai)) / swell
    assert gap < 2e-2, gap  # of the swelling Q - 1; measured 1.0e-2
    assert a[-1, 1] == pytest.approx(b[-1, 1], rel=3e-6)  # measured 2.8e-7


def test_closed_domain_conserves_ions():
    """No bath values on `outer`: every species' amount J c over gel + bath is conserved while
    the solvent flows into the gel and the ions move."""
    import ufl
    from mpi4py import MPI

    from gelfem import compat
    from gelfem.fem import problem as ce
    from gelfem.fem.stepping.march import march
    from gelfem.fem.forms import npp as npp_forms
    from gelfem.fem.output import probes
    from gelfem.geometry.box import GROUPS

    p = _cem(scene_dict(gel={"permeability": 1e-12}), closed=True)
    ce.set_bath(p, 1.0)  # the osmotic pressure's reference (no bath values on `outer`)
    ce.exchange_bath(p, 2.0, 1.0)
    d = ufl.as_vector([p.w1[p.layout.offset("d")]])
    J = ufl.det(ufl.Identity(1) + p.data.length * ufl.grad(d))
    dx, dxl, _ = npp_forms.measures(p.smesh.mesh, p.smesh.cell_tags, p.data, True, 1)
    cols = [p.layout.offset(f"ion_{n}") for n in ("Na", "Cl")]
    total = [compat.form(J * ufl.exp(p.w1[c]) * dxl) for c in cols]
    gel = [compat.form(J * ufl.exp(p.w1[c]) * dxl(GROUPS["gel"])) for c in cols]
    ratio = _volume_ratio(p)

    def amounts(forms):
        return [probes.integrate(f, MPI.COMM_WORLD) for f in forms]

    before, gel_before = amounts(total), amounts(gel)
    for st in march(p, 2000.0, 1e-3, 200.0, 2e-3, 400):
        pass
    after, gel_after = amounts(total), amounts(gel)
    change = max(abs(x - y) / y for x, y in zip(after, before))
    print("ion amounts, relative change:", change)
    assert change < 6e-9  # measured 5.7e-10: the Newton stops over the slabs
    assert abs(gel_after[1] - gel_before[1]) > 0.05 * gel_before[1]  # ions moved
    assert abs(ratio() - 1) > 1e-2  # the solvent moved


def test_instant_is_the_default_and_bad_solvent_is_named(tmp_path):
    f = tmp_path / "bad.toml"
    f.write_text('model = "chemo-electro-mechanical"\n[mechanics]\nsolvent = "fast"\n')
    p = run_cli(["run", f, "--out", tmp_path / "o"])
    assert p.returncode == 2 and "Traceback" not in p.stderr
    line = [x for x in p.stderr.splitlines() if "mechanics.solvent" in x]
    assert len(line) == 1 and "allowed: instant, darcy" in line[0]
    s = scn.parse(dict(scene_dict(), mechanics={}))
    assert s.mechanics.solvent == "instant"
    with pytest.raises(scn.SceneError, match="mechanics.solvent.*allowed: instant, darcy"):
        scn.parse(scene_dict(mechanics={"solvent": "slow"}))
    with pytest.raises(scn.SceneError, match="mechanics.solvent"):
        scn.parse(dict(scene_dict(), model="chemo-electric"))


def test_too_permeable_a_gel_stops_with_the_reason_and_the_instant_limit(tmp_path):
    """k = 1e-7 (k G / D = 1e4, the paper's D = 1e-7 m^2/s; beyond the 1e-8 the issue asks
    for): Newton cannot follow the solvent at t = 0+ (slabs shrink to the floor by 4 us);
    the run stops with exit 3 and one line saying why and naming the instant solvent. Up to
    k = 1e-8 the 1D scene runs (test_stagnant_bath: the electro-osmotic back-flow, and the
    default unstirred layer of 1 um; without them the limits were 5e-10 and 5e-9)."""
    d = scene_dict(gel={"permeability": 1e-7}, time={"end": 1.0})
    f = tmp_path / "fast.toml"
    f.write_text(scene_toml(d))
    p = run_cli(["run", f, "--out", tmp_path / "o"])
    assert p.returncode == 3 and "Traceback" not in p.stderr
    line = [x for x in p.stderr.splitlines() if "Newton failed" in x]
    assert len(line) == 1, p.stderr[-2000:]
    assert "k G = 0.001 m^2/s, 1e+04 times the fastest ion's D" in line[0]
    assert 'mechanics.solvent = "instant"' in line[0]


@pytest.mark.mpi
def test_serial_equals_two_ranks(tmp_path):
    d = scene_dict(time={"end": 2000.0, "dt_max": 500.0, "tolerance": 1e-2})
    ser, _ = run_scene(tmp_path, d, "ser")
    par, _ = run_scene(tmp_path, d, "par", mpi=True)
    assert par["steps"] == ser["steps"]
    for key in ("swelling_ratio", "swelling_ratio_max", "max_displacement"):
        assert par[key] == pytest.approx(ser[key], rel=1e-8), key
    for n in ("Na", "Cl"):
        assert par["gel_center"][n] == pytest.approx(ser["gel_center"][n], rel=1e-8)
    assert par["solvent"] == "darcy"


def test_compare_runs_the_other_levels_without_the_solvent():
    """`gelfem compare` of a Darcy scene: the levels without a deforming gel run it instant
    (no exit 2), the chemo-electro-mechanical level keeps Darcy and waits for the solvent."""
    from conftest import ROOT
    from gelfem import compare

    s = scn.load(ROOT / "demos" / "swelling_darcy.toml")
    for name in ("statistical", "electroneutral", "chemo-electric"):
        assert compare._scene_for(s, name, quick=True).mechanics.solvent == "instant"
    cem = compare._scene_for(s, "chemo-electro-mechanical", quick=True)
    assert cem.mechanics.solvent == "darcy" and cem.time.end >= 1e6
