"""Porous-media (TPM) level against independent results: the statistical theory's swelling
(free 1D/2D/3D, walls) with the Donnan ions of the diluted charge, Terzaghi consolidation with
c_v = k M (M from the energy, written here), monotone swelling of the paper's gel at a
realistic permeability, the quasi-static chemo-electro-mechanical history at a very large one,
serial = 2 ranks."""

import dataclasses
import json
import math

import numpy as np
import pytest
from scipy.optimize import brentq

import closed_forms as ref
from closed_forms import terzaghi_degree
from conftest import run_cli, run_mpi
from gelfem import scene as scn

GEO = {
    1: {"dim": 1, "bath": [0.015], "gel": [0.005], "symmetry": "half", "bulk_size": 1e-4},
    2: {"dim": 2, "bulk_size": 5e-4},
    3: {"dim": 3, "bath": [0.015] * 3, "gel": [0.005] * 3, "symmetry": "eighth", "bulk_size": 1e-3},
}


def scene(dim, **over):
    d = {
        "model": "porous-media",
        "geometry": dict(GEO[dim]),
        "time": {"scheme": "dG1"},
        "output": {"xdmf": False, "png": False},
    }
    for k, v in over.items():
        if isinstance(v, list):  # [[species]]
            d[k] = v
        else:
            d.setdefault(k, {}).update(v)
    return scn.parse(d)


def build(s, carry_ions=True):
    """The porous medium's problem in its reference state (``carry_ions = False``: the level
    composed with a solvent that does not carry the ions)."""
    from gelfem import levels
    from gelfem.fem import problem as ce
    from gelfem.fem.blocks.solvent import DarcySolvent
    from gelfem.fem.mesh import load_mesh

    level = levels.get("porous-media")
    if not carry_ions:
        level = dataclasses.replace(
            level, blocks=level.blocks[:-1] + (DarcySolvent(carry_ions=False, electro_osmosis=False),)
        )
    p = ce.build(s, load_mesh(s), level=level)
    ce.donnan_guess(p, s.bath.salt_initial)
    return p


def start(p, salt=None):
    """t = 0: the bath exchanged (to ``salt``; default the scene's), the load switched."""
    from gelfem.fem import problem as ce

    ce.exchange_bath(p, p.scene.bath.salt_initial, p.scene.bath.salt if salt is None else salt)


def march(p, *args):
    from gelfem.fem.stepping.march import march as march_

    return march_(p, *args)


def volume_ratio(p):
    from mpi4py import MPI

    from gelfem.fem.blocks.network import gel_forms
    from gelfem.fem.output import probes

    f = gel_forms(p, p.measures().dx)
    return lambda: (
        probes.integrate(f["volume"], MPI.COMM_WORLD) / probes.integrate(f["volume0"], MPI.COMM_WORLD)
    )


@pytest.mark.parametrize("dim,boundary", [(1, "free"), (2, "free"), (2, "walls"), (3, "free")])
def test_steady_state_is_the_statistical_swelling(dim, boundary):
    from gelfem.fem.output.probes import FieldProbe

    s = scene(dim, gel={"permeability": 1e-12}, mechanics={"boundary": boundary}, time={"tolerance": 1e-2})
    p = build(s)
    start(p, 1.0)
    ratio = volume_ratio(p)
    for st in march(p, 1e7, 1e-3, 1e6, 1e-2, 400):
        pass
    assert st.t == pytest.approx(1e7)
    free = dim - 1 if boundary == "walls" else dim  # walls hold x (and the plane strain z)
    Q, _ = ref.swelling("NaCl", 2.0, 1.0, 2.0, dim=free)  # hand-written balance, not gelfem's
    assert Q > 1.04
    assert ratio() == pytest.approx(Q, rel=1e-11)  # issue target 1e-4; measured <= 6e-13
    c = np.exp(p.log_concentrations(FieldProbe(p, np.zeros(dim)).values())) * p.scales.concentration
    assert c == pytest.approx(ref.salt_donnan("NaCl", 1.0, 2.0 / Q)[0], rel=1e-9)


def material(s) -> dict:
    """The scene's gel as closed_forms' material keywords (read from the scene's input)."""
    g = s.gel
    return {
        "G": g.shear_modulus,
        "chi": g.chi,
        "phi_p": g.polymer_fraction,
        "v1": g.solvent_molar_volume,
        "T": s.physics.temperature,
        "network": g.network,
    }


def reference_stretch(s) -> float:
    """lambda_0 of the scene's gel in its initial bath (NaCl, c_A0 = 2 mM): closed_forms."""
    return ref.prestretch(ref.donnan_1to1(s.bath.salt_initial, 2.0)["pressure"], **material(s))


def energy_1d(lam, s, l0):
    """closed_forms' energy of a uniaxial stretch lam (the other directions held)."""
    return ref.gel_energy(lam**2 + 2, lam, **material(s), l0=l0)


def modulus_with_ions(s, c_s: float = 1.0) -> float:
    """Constrained modulus of the paper's gel during its swelling (the ions in Donnan
    equilibrium with the final bath c_s): the network's M plus the Donnan modulus."""
    return ref.constrained_modulus(reference_stretch(s), **material(s)) + ref.donnan_modulus(c_s, 2.0)


TERZAGHI_H, TERZAGHI_K = 0.0025, 1e-14  # m, m^4/(N s)


def terzaghi_layer(cells: int, **over):
    """Terzaghi's 1D layer of ``cells`` cells, the osmotic pressure stepped by 0.1 % at t = 0:
    the scene, the initial and the stepped pressure, W'(lam) (complex step: exact to
    rounding) and M = W''(1) (closed form), all from closed_forms."""
    pi0 = ref.donnan_1to1(2.0, 2.0)["pressure"]
    pe = pi0 * 1.001
    s = scene(
        1,
        geometry={"bulk_size": TERZAGHI_H / cells},
        gel={"permeability": TERZAGHI_K},
        bath={"salt": 2.0},
        mechanics={"couple_ions": False, "eigen_pressure": pe},
        **over,
    )
    l0 = reference_stretch(s)

    def dW(lam):
        return energy_1d(lam + 1e-30j, s, l0).imag / 1e-30

    return s, pi0, pe, dW, ref.constrained_modulus(l0, **material(s))


def terzaghi_errors(s, tau: float, settlement: float, Ts, dt0: float, tol: float) -> list:
    """The layer's top displacement over 3 tau (slabs from dt0 tau, tolerance tol), as a
    fraction of the settlement, against Terzaghi's U(T) at the time factors Ts: relative errors."""
    from gelfem.fem.output.probes import FieldProbe

    p = build(s)
    start(p)
    top = FieldProbe(p, [TERZAGHI_H])
    slabs = march(p, 3 * tau, dt0 * tau, tau, tol, 2000)
    t, d = np.array([(st.t, top.values()["d"][0] * p.data.length) for st in slabs]).T
    return [np.interp(T * tau, t, d) / settlement / terzaghi_degree(T) - 1 for T in Ts]


def test_consolidation_follows_terzaghi():
    """1D layer (thickness H on the symmetry plane: impermeable, fixed), drained top; the
    osmotic pressure steps by 0.1 % at t = 0 (couple_ions = false). Settlement fraction
    against U(T) = 1 - sum 8/((2m+1)^2 pi^2) exp(-(2m+1)^2 pi^2 T/4), T = c_v t/H^2,
    c_v = k M with M = W''(1) of the energy above."""
    H, k = TERZAGHI_H, TERZAGHI_K
    s, pi0, pe, dW, M = terzaghi_layer(100)
    assert dW(1.0) == pytest.approx(pi0, rel=1e-9)  # the reference holds the initial pressure
    tau = H**2 / (k * M)
    settlement = (brentq(lambda x: dW(x) - pe, 0.99, 1.01, xtol=1e-16) - 1) * H
    errs = terzaghi_errors(s, tau, settlement, (0.1, 0.5, 1.0, 2.0), 1e-5, 1e-3)
    print("Terzaghi, relative errors at T = 0.1, 0.5, 1, 2:", errs)
    assert np.abs(errs).max() < 1.2e-3, errs  # measured 3.8e-4 (0.5.2; x3 for 0.9.0, unmeasured)


def test_coupled_consolidation_follows_terzaghi_with_the_donnan_modulus():
    """Issue 33: the same layer with the ions coupled, fast (D = 1e-3 m^2/s: their diffusion
    time H^2/D = 6 ms against ~1e4 s), and the bath salt stepped by -0.1 % (2 -> 1.998 mM).
    The ions stay in Donnan equilibrium, so the osmotic (Donnan) modulus RT c_A^2 /
    sqrt(c_A^2 + 4 c_s^2) adds to the network's M: Terzaghi with c_v = k M_eff (PHYSICS.md;
    +12 % at 2 mM). The settlement: the stress balance of the energy with the final bath's
    Donnan pressure of the diluted charge 2 mM / lambda (closed forms, not gelfem's)."""
    H, k, c1 = TERZAGHI_H, TERZAGHI_K, 1.998
    s = scene(
        1,
        geometry={"bulk_size": H / 100},
        gel={"permeability": k},
        bath={"salt": c1},
        species=ref.species("NaCl", D=1e-3),
    )
    l0 = reference_stretch(s)

    def dW(lam):
        return energy_1d(lam + 1e-30j, s, l0).imag / 1e-30

    def balance(lam):
        return dW(lam) - ref.donnan_1to1(c1, 2.0 / lam)["pressure"]

    M_eff = ref.constrained_modulus(l0, **material(s)) + ref.donnan_modulus(2.0, 2.0)
    tau = H**2 / (k * M_eff)
    settlement = (brentq(balance, 0.99, 1.01, xtol=1e-16) - 1) * H
    Ts = (0.01, 0.03, 0.1, 0.3, 1.0, 3.0)
    errs = terzaghi_errors(s, tau, settlement, Ts, 1e-6, 1e-4)
    print("coupled Terzaghi, relative errors at T =", Ts, ":", errs)
    assert np.abs(errs).max() < 1e-3, errs  # issue target; measured 1.3e-4 (0.5.2); c_v = k M alone: 5 %


def linear_progress_bounds(s, k: float, t: float, a: float = 0.0025) -> tuple[float, float]:
    """Linear theory's window for the swelling's progress (Q(t) - 1)/(Q - 1) of the free square
    gel of half-width a at time t, with c_v = k M_eff (the network's M plus the Donnan
    modulus): at most pure diffusion into the square, 1 - S^2 with S the slab's remaining
    fraction (a bound: a free body's shear coupling only slows it, Tanaka-Fillmore's
    alpha < pi); at least, as an estimate, Terzaghi's laterally held layer of the same
    half-width (one drained face per direction; not a bound at late times, where the coupled
    square's slowest rate may fall below the layer's)."""
    T = k * modulus_with_ions(s) * t / a**2
    return ref.terzaghi_degree(T), 1 - ref.slab_remaining(1.0, 1.0, T) ** 2


def half_time_bounds(s, k: float, a: float = 0.0025) -> tuple[float, float]:
    """The times at which the bounds above reach half the swelling (fast, slow)."""
    tau = a**2 / (k * modulus_with_ions(s))
    return ref.terzaghi_time(1 - math.sqrt(0.5)) * tau, ref.terzaghi_time(0.5) * tau


def test_paper_gel_swells_monotonically_at_a_realistic_permeability(tmp_path):
    """k = 1e-14: the ions settle in ~60 s, the solvent takes ~1e4 s; no jump to 1.34 (the
    quasi-static level), a monotone rise to the statistical ratio."""
    text = """model = "porous-media"
[geometry]
dim = 2
bulk_size = 5.0e-4
[gel]
permeability = 1e-14
[time]
end = 1e6
dt_max = 2e5
tolerance = 1e-2
[output]
png = false
xdmf = false
"""
    f = tmp_path / "pm.toml"
    f.write_text(text)
    p = run_cli(["run", f, "--out", tmp_path / "o"])
    assert p.returncode == 0, p.stderr[-2000:]
    summ = json.loads((tmp_path / "o" / "summary.json").read_text())
    rows = np.genfromtxt(tmp_path / "o" / "history.csv", delimiter=",", names=True)
    q, t = rows["swelling_ratio"], rows["t_s"]
    Q, _ = ref.swelling("NaCl", 2.0, 1.0, 2.0, dim=2)  # closed_forms, not the run's "statistical"
    assert summ["swelling_ratio"] == pytest.approx(Q, rel=1e-8)
    swell = Q - 1
    # measured on the one framework -1.2e-6 (1.5e-5 of the swelling; the last long slabs at
    # time.tolerance = 1e-2; was 4e-6 of it before)
    assert np.diff(q).min() > -5e-5 * swell
    assert summ["swelling_monotone"] is True
    assert q.max() - Q < 5e-5 * swell  # measured 1.4e-5 of the swelling (the same late slabs)
    assert q[1] < 1 + 0.02 * swell  # no instant swelling (the first 1 ms)
    fast, slow = half_time_bounds(scene(2), 1e-14)
    half = np.interp(1 + swell / 2, q, t)
    print(f"half swelling at {half:.4g} s, linear theory's bounds {fast:.4g} .. {slow:.4g} s")
    assert fast < half < slow  # measured 4.61e3 s in (1.99e3, 5.81e3)


def test_large_permeability_reproduces_the_quasi_static_history():
    """k = 1e-5 (poroelastic time ~4e-5 s): with the ions moving with the network, as in the
    chemo-electro-mechanical level, V/V0(t) is that level's (1D, its bath well mixed). With the
    ions carried by the inflowing solvent (the porous-media level as run) the gel takes up
    more ions and swells further: measured 3 % more at the peak."""
    from gelfem.fem import problem as ce
    from gelfem.fem.solvers.build import equilibrium_solver
    from gelfem.fem.stepping.march import march
    from gelfem.fem.blocks import network as mechanics
    from gelfem.fem.forms import npp as npp_forms
    from gelfem.fem.output import probes
    from gelfem.fem.mesh import load_mesh
    from gelfem.geometry.box import smallest_debye
    from mpi4py import MPI

    d = {
        "model": "chemo-electro-mechanical",
        "geometry": {
            "dim": 1,
            "bath": [0.015],
            "gel": [0.005],
            "symmetry": "half",
            "growth": 1.3,
            "bulk_size": 5e-5,
        },
        "gel": {"permeability": 1e-5},
        "time": {"scheme": "dG1"},
    }
    s = scn.parse(d)
    s = s.with_(geometry={"interface_size": smallest_debye(s) / 4})
    c = ce.build(s, load_mesh(s), bath_mixing=1e4)
    ce.set_bath(c, 2.0)
    ce.donnan_guess(c, 2.0)
    sol = equilibrium_solver(c)
    assert sol.solve().converged
    sol.destroy()
    dx, _, _ = npp_forms.measures(c.smesh.mesh, c.smesh.cell_tags, c.data, True, 1)
    f = mechanics.gel_forms(c, dx)
    V0 = probes.integrate(f["volume0"], MPI.COMM_WORLD)
    ce.set_bath(c, 1.0)
    ce.exchange_bath(c, 2.0, 1.0)
    a = np.array(
        [
            (st.t, probes.integrate(f["volume"], MPI.COMM_WORLD) / V0)
            for st in march(c, 300.0, 1e-3, 50.0, 2e-4, 2000)
        ]
    )
    s2 = scn.validate(dataclasses.replace(s, model="porous-media"))
    histories = {}
    for carry in (False, True):
        p = build(s2, carry_ions=carry)
        start(p, 1.0)
        ratio = volume_ratio(p)
        histories[carry] = np.array([(st.t, ratio()) for st in march(p, 300.0, 1e-3, 50.0, 2e-4, 2000)])
    assert a[:, 1].max() > 1.15  # the quasi-static jump
    for carry, limit in ((False, 1e-3), (True, None)):
        b = histories[carry]
        m = b[:, 0] >= 0.01
        ai = np.interp(np.log(b[m, 0]), np.log(a[:, 0]), a[:, 1])
        diff = np.max(np.abs(b[m, 1] - ai) / ai)
        if limit:
            assert diff < limit  # measured 1.3e-4
        else:
            assert diff > 1e-2  # measured 3.3e-2: ions carried in
            assert b[:, 1].max() > a[:, 1].max()


@pytest.mark.mpi
def test_serial_equals_two_ranks_and_field_outputs(tmp_path):
    text = """model = "porous-media"
[geometry]
dim = 2
bulk_size = 5.0e-4
[gel]
permeability = 1e-13
[time]
end = 2000.0
dt_max = 500.0
tolerance = 1e-2
[output]
png = false
"""
    f = tmp_path / "pm.toml"
    f.write_text(text)
    p = run_cli(["run", f, "--out", tmp_path / "ser"])
    assert p.returncode == 0, p.stderr[-2000:]
    run_mpi(["-m", "gelfem.cli", "run", f, "--out", tmp_path / "par"])
    a = json.loads((tmp_path / "ser" / "summary.json").read_text())
    b = json.loads((tmp_path / "par" / "summary.json").read_text())
    assert a["swelling_ratio"] == pytest.approx(b["swelling_ratio"], rel=1e-8)
    for k in ("Na", "Cl"):
        assert a["gel_center"][k] == pytest.approx(b["gel_center"][k], rel=1e-8)
    assert a["steps"] == b["steps"]
    # under way, within linear theory's bounds (closed_forms' Q, not the run's "statistical")
    Q, _ = ref.swelling("NaCl", 2.0, 1.0, 2.0, dim=2)
    low, high = linear_progress_bounds(scene(2), 1e-13, 2000.0)
    progress = (a["swelling_ratio"] - 1) / (Q - 1)
    print(f"progress {progress:.4g}, linear theory's bounds {low:.4g} .. {high:.4g}")
    assert low < progress < high  # measured 0.889 in (0.848, 0.977)
    xdmf = (tmp_path / "ser" / "fields.xdmf").read_text()
    assert "displacement [m]" in xdmf and "pressure [Pa]" in xdmf
    assert math.isclose(a["permeability"], 1e-13)


def eighth_ball(path, a, h):
    """Gmsh eighth of a ball of radius a (tetrahedra of size h) with the gel-only groups."""
    from gelfem.geometry.build import gmsh_session
    from gelfem.geometry.gel_only import GROUPS

    with gmsh_session() as gmsh:
        gmsh.model.add("ball")
        occ = gmsh.model.occ
        out, _ = occ.intersect([(3, occ.addSphere(0, 0, 0, a))], [(3, occ.addBox(0, 0, 0, a, a, a))])
        occ.synchronize()
        sym, surf = [], []
        for _, tag in gmsh.model.getBoundary(out, oriented=False):
            centre = occ.getCenterOfMass(2, tag)
            (sym if min(abs(c) for c in centre) < 1e-9 * a else surf).append(tag)
        gmsh.model.addPhysicalGroup(3, [out[0][1]], GROUPS["gel"])
        gmsh.model.addPhysicalGroup(2, surf, GROUPS["surface"])
        gmsh.model.addPhysicalGroup(2, sym, GROUPS["symmetry"])
        gmsh.option.setNumber("Mesh.MeshSizeMax", h)
        gmsh.model.mesh.generate(3)
        gmsh.write(str(path))
        gmsh.model.remove()


def test_sphere_relaxes_at_the_tanaka_fillmore_rate(tmp_path):
    """Eighth ball (radius a, tetrahedra a/6), osmotic pressure stepped by 0.1 %: the remaining
    volume change decays at the slowest rate (D/a^2) alpha_1^2, D = k M, with
    G/M = alpha^2/(4 - 4 alpha cot alpha) (Tanaka-Fillmore with a shear modulus). M and G are
    the incremental moduli of the prestressed reference, from the energy written above:
    M = W''(uniaxial), G = d^2 W/d gamma^2 (simple shear; the pore-pressure term drops out)."""

    a, k = 0.0025, 1e-14
    eighth_ball(tmp_path / "ball.msh", a, a / 6)
    pi0 = ref.donnan_1to1(2.0, 2.0)["pressure"]
    pe = 1.001 * pi0
    s = scn.parse(
        {
            "model": "porous-media",
            "geometry": {
                "dim": 3,
                "bath": [3 * a] * 3,
                "gel": [2 * a] * 3,
                "symmetry": "eighth",
                "mesh": str(tmp_path / "ball.msh"),
            },
            "gel": {"permeability": k},
            "bath": {"salt": 2.0},
            "mechanics": {"couple_ions": False, "eigen_pressure": pe},
            "time": {"scheme": "dG1"},
        }
    )
    l0 = reference_stretch(s)
    M, G = ref.moduli(l0, **material(s))
    alpha = ref.tanaka_fillmore_alpha(G / M)
    rate = alpha**2 * k * M / a**2
    m = material(s)
    kn = ref.NETWORK_K[m.pop("network")]
    mat = [m[k] for k in ("G", "chi", "phi_p", "v1", "T")]
    lam = brentq(lambda x: ref.stress(l0 * x, l0**3 * x**3, *mat, kn) - pe, 0.99, 1.01, xtol=1e-16)
    p = build(s)
    start(p)
    ratio = volume_ratio(p)
    rows = [(st.t, ratio()) for st in march(p, 5 / rate, 1e-4 / rate, 0.5 / rate, 1e-3, 1000)]
    t, q = np.array(rows).T
    remaining = 1 - (q - 1) / (lam**3 - 1)
    assert abs(remaining[-1]) < 0.01  # it reaches the statistical ratio
    m = (remaining < 0.2) & (remaining > 0.005)
    fitted = -np.polyfit(t[m], np.log(remaining[m]), 1)[0]
    print(f"Tanaka-Fillmore: fitted rate / theory - 1 = {fitted / rate - 1:.3g}")
    assert fitted == pytest.approx(rate, rel=0.04)  # measured 1.9 % (h = a/6)
    assert G / M > 0.3  # far from the G = 0 rate


@pytest.mark.parametrize("c", [0.0, 0.25])
def test_pressure_stabilisation_removes_the_early_oscillation(c):
    """Terzaghi's layer (above) right after the load step, one slab of 1e-6 of its time scale
    H^2/(k M): the exact pore pressure is still the undrained load everywhere but in a
    boundary layer far thinner than a cell, so m = p~ - pi_e lies in [-load, 0] and falls
    monotonically from the drained top. P1-P1 without stabilisation oscillates node to node
    (measured: m from -0.39 to -1.79 load); with c = 1/4 (Aguilar et al.'s value) it is monotone
    and within the bounds (measured: to 4e-9 of the load)."""
    H, k = TERZAGHI_H, TERZAGHI_K
    s, pi0, pe, _, M = terzaghi_layer(50, numerics={"pressure_stabilisation": c})
    dt = 1e-6 * H**2 / (k * M)
    p = build(s)
    start(p)
    for _ in march(p, dt, dt, dt, 1e-3, 3):
        pass
    x = p.one.coordinates("m")[:, 0]
    m = p.one.values(p.w1, "m")[np.argsort(x)] * p.mech.p_ref / (pe - pi0)
    assert m[-1] == 0.0  # drained top
    inside = m.min() >= -1 - 1e-8 and bool(np.all(np.diff(m) >= -1e-8))
    assert inside == (c > 0), m


def test_pressure_stabilisation_keeps_the_statistical_steady_state():
    """The stabilisation acts on d_t Grad m only: the steady state is the theory's still
    (measured to 1.4e-13)."""
    s = scene(
        1, gel={"permeability": 1e-12}, time={"tolerance": 1e-2}, numerics={"pressure_stabilisation": 0.25}
    )
    p = build(s)
    start(p, 1.0)
    ratio = volume_ratio(p)
    for st in march(p, 1e7, 1e-3, 1e6, 1e-2, 400):
        pass
    Q, _ = ref.swelling("NaCl", 2.0, 1.0, 2.0, dim=1)  # hand-written balance, not gelfem's
    assert ratio() == pytest.approx(Q, rel=1e-12)


@pytest.mark.parametrize("dim,h_max", [(1, 1e-4), (2, math.sqrt(2) * 5e-4)])
def test_constrained_modulus_and_stabilisation_time_are_the_closed_forms(dim, h_max):
    """M (the fixed stress's and the stabilisation's modulus) against its closed form, and
    the stabilisation's time c h_max^2 / (k M) with h_max the cell diameter of the uniform
    mesh (1D: the cell, 2D: a square's diagonal). Reached 4.9e-9 (the code's central
    difference of step 1e-4)."""
    from gelfem.fem.blocks import solvent as pm

    c, k = 0.25, 1e-14
    s = scene(dim, gel={"permeability": k}, numerics={"pressure_stabilisation": c})
    M = ref.constrained_modulus(reference_stretch(s), **material(s))
    assert 1e4 < M < 1e5  # the paper's gel: 17.7 kPa
    p = build(s)
    assert pm.constrained_modulus(p) * p.mech.p_ref == pytest.approx(M, rel=1e-8)
    assert pm.stabilisation_time(p) == pytest.approx(c * h_max**2 / (k * M), rel=1e-8)
    s0 = scene(dim, gel={"permeability": k})
    assert pm.stabilisation_time(build(s0)) == 0.0
