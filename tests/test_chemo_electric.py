"""Chemo-electric model against exact results: Donnan, Poisson-Boltzmann, conservation,
the electroneutral diffusion series, serial = parallel."""

import json

import numpy as np
import pytest

import closed_forms as ref
from conftest import ROOT, run_cli, run_mpi
from gelfem import scene as scn


def donnan(c_s, c_A=2.0):
    """(c_gel, y) of the 1:1 Donnan state (closed_forms' closed form, not gelfem's solver)."""
    d = ref.donnan_1to1(c_s, c_A)
    return [d["c_plus"], d["c_minus"]], d["y"]


def scene_1d(**over):
    base = {
        "model": "chemo-electric",
        "geometry": {
            "dim": 1,
            "bath": [0.015],
            "gel": [0.005],
            "symmetry": "half",
            "growth": 1.3,
            "bulk_size": 2.5e-4,
        },
        "time": {"end": 3000.0, "scheme": "dG1"},
        "output": {"xdmf": False, "png": False},
    }
    for k, v in over.items():
        if isinstance(v, dict):
            base.setdefault(k, {}).update(v)
        else:
            base[k] = v
    return scn.parse(base)


def equilibrium(scene, salt):
    from gelfem.fem import problem as ce
    from gelfem.fem.solvers.build import equilibrium_solver
    from gelfem.fem.mesh import load_mesh

    sm = load_mesh(scene)
    p = ce.build(scene, sm)
    ce.set_bath(p, salt)
    ce.donnan_guess(p, salt)
    sol = equilibrium_solver(p)
    res = sol.solve()
    sol.destroy()
    assert res.converged
    return p


def node_values(p, point):
    from gelfem.fem.output.probes import NodeProbe

    pr = NodeProbe(p.W1, point)
    assert pr.distance < 1e-15
    v = pr.values(p.w1, p.nf)
    c = np.exp(v[: p.ns]) if p.data.variable == "log" else v[: p.ns]
    return c * p.scales.concentration, v[p.ns]


@pytest.mark.parametrize("D", [(1e-7, 1e-7), (1.33e-9, 2.03e-9)])
def test_equilibrium_is_donnan(D):
    s = scene_1d(species=[{"name": "Na", "z": 1, "D": D[0]}, {"name": "Cl", "z": -1, "D": D[1]}])
    p = equilibrium(s, 2.0)
    c, y = node_values(p, [0.0])
    c_gel, y_D = donnan(2.0)
    assert c == pytest.approx(c_gel, rel=1e-6)
    assert y == pytest.approx(y_D, rel=1e-6)


@pytest.mark.parametrize("dim", [1, 2])
def test_interface_potential_matches_poisson_boltzmann(dim):
    geo = (
        {
            "dim": 2,
            "bath": [0.015, 0.015],
            "gel": [0.005, 0.005],
            "symmetry": "quarter",
            "growth": 1.3,
            "bulk_size": 5e-4,
        }
        if dim == 2
        else {}
    )
    s = scene_1d(geometry=geo) if dim == 2 else scene_1d()
    p = equilibrium(s, 1.0)
    face = np.zeros(dim)
    face[0] = 0.0025
    _, y0 = node_values(p, face)
    _, y0_exact = ref.interface_potential((1, -1), (1.0, 1.0), 2.0)
    print(f"interface potential, relative error {y0 / y0_exact - 1:.3g}")
    assert y0 == pytest.approx(y0_exact, rel=5e-4)  # measured 1.6e-4 (1D and 2D)
    # and the resolution is what the mesh reports
    assert p.smesh.h_min_over_debye == pytest.approx(0.25, rel=0.02)


@pytest.mark.parametrize("salt", ["CaCl2", "Na2SO4"])
def test_multivalent_salt_in_formula_units_is_donnan(salt):
    """[bath] salt counts formula units: 1 mM CaCl2 is 1 mM Ca2+ + 2 mM Cl- on the outer
    boundary, and the gel plateau is the positive root of the salt's electroneutrality
    polynomial (closed_forms, independent of gelfem's Donnan solver)."""

    s = scene_1d(species=ref.species(salt))
    p = equilibrium(s, 1.0)
    c_gel, c_bath = ref.salt_donnan(salt, 1.0, 2.0)
    c, _ = node_values(p, [0.0])
    assert c == pytest.approx(c_gel, rel=1e-13)  # measured 9e-16 (log variable)
    c_far, y_far = node_values(p, [0.0075])
    assert c_far == pytest.approx(c_bath, rel=1e-12) and y_far == 0.0


def test_lumped_charge_keeps_the_maximum_principle_on_a_coarse_mesh():
    """Poisson-Boltzmann's maximum principle: at equilibrium the potential lies between the
    Donnan potential y_D (deep gel) and the bath's 0, falls monotonically through the double
    layer, and no ion drops below its Donnan value. The lumped (vertex-quadrature) charge keeps
    this on a mesh 4x coarser than the Debye length (reached 6e-17); the consistent charge
    term overshoots there (measured 0.056 beyond y_D and 0.060 above 0, as PLATFORM.md warned:
    9-18 % at the interface nodes), so dropping the lumping fails this test."""
    y_D = donnan(1.0)[1]
    out = {}
    for lumped in (True, False):
        s = scene_1d(geometry={"interface_size": 4 * ref.debye_length(1.0)}, numerics={"lumped": lumped})
        p = equilibrium(s, 1.0)
        order = np.argsort(p.W1.tabulate_dof_coordinates()[:, 0])
        arr = p.w1.x.array.reshape(-1, p.nf)[order]
        phi, cl = arr[:, p.ns], np.exp(arr[:, 1]) * p.scales.concentration
        out[lumped] = max(y_D - phi.min(), phi.max(), -np.diff(phi).min(), donnan(1.0)[0][1] - cl.min())
    print("maximum-principle violation, lumped / consistent:", out)
    assert out[True] < 1e-12  # reached 5.6e-17
    assert out[False] > 1e-2  # the consistent charge: 0.070


def test_steady_state_after_dilution_unequal_diffusivities():
    """Transient with D_Na != D_Cl ends in the Donnan state of the new bath."""
    from gelfem.fem import problem as ce
    from gelfem.fem.stepping.march import march

    s = scene_1d(species=[{"name": "Na", "z": 1, "D": 1.33e-9}, {"name": "Cl", "z": -1, "D": 2.03e-9}])
    p = equilibrium(s, 2.0)
    ce.set_bath(p, 1.0)
    ce.exchange_bath(p, 2.0, 1.0)
    for st in march(p, 2e6, 1e-2, 2e5, 5e-3, 300):
        pass
    c, y = node_values(p, [0.0])
    c_gel, y_D = donnan(1.0)
    assert c == pytest.approx(c_gel, rel=1e-6)
    assert y == pytest.approx(y_D, rel=1e-6)
    assert st.t == pytest.approx(2e6)


def test_closed_domain_conserves_ions_and_charge():
    from gelfem.fem import problem as ce
    from gelfem.fem.stepping.march import march
    from gelfem.fem.output import probes
    from gelfem.fem.mesh import load_mesh

    s = scene_1d()
    sm = load_mesh(s)
    p = ce.build(s, sm, closed=True)
    ce.donnan_guess(p, 2.0)
    ce.exchange_bath(p, 2.0, 1.0)  # far from equilibrium: ions must move
    forms = probes.gel_forms(p)
    before = probes.totals(p, forms)
    gel_before = probes.gel_average(p, forms)
    for st in march(p, 50.0, 1e-3, 10.0, 2e-3, 200):
        pass
    after = probes.totals(p, forms)
    gel_after = probes.gel_average(p, forms)
    for a, b in zip(after, before):
        assert abs(a - b) <= 1e-9 * b
    fixed = probes.integrate(forms["fixed_total"], sm.mesh.comm)
    charge = lambda tot: tot[0] - tot[1] - fixed  # noqa: E731
    assert abs(charge(after) - charge(before)) <= 1e-9 * before[0]
    assert abs(gel_after[1] - gel_before[1]) > 0.05  # the test is not trivial: ions moved


def test_electroneutral_transient_matches_series():
    """Equal D, well-mixed bath: gel-mean Cl- follows plain diffusion into a slab with the
    Donnan value on its face (the fixed charge makes grad(psi) vanish in the gel)."""
    from gelfem.fem import problem as ce
    from gelfem.fem.solvers.build import equilibrium_solver
    from gelfem.fem.stepping.march import march
    from gelfem.fem.output import probes
    from gelfem.fem.mesh import load_mesh

    s = scene_1d()
    sm = load_mesh(s)
    p = ce.build(s, sm, bath_mixing=1e3)
    forms = probes.gel_forms(p)
    ce.set_bath(p, 2.0)
    ce.donnan_guess(p, 2.0)
    sol = equilibrium_solver(p)
    assert sol.solve().converged
    sol.destroy()
    c0 = donnan(2.0)[0][1]
    c1 = donnan(1.0)[0][1]
    ce.set_bath(p, 1.0)
    ce.exchange_bath(p, 2.0, 1.0)
    worst = 0.0
    for st in march(p, 400.0, 1e-3, 10.0, 1e-3, 400):
        if st.t < 5.0:
            continue
        mean = probes.gel_average(p, forms)[1]
        exact = c1 + (c0 - c1) * ref.slab_remaining(1e-7, 0.0025, st.t)
        worst = max(worst, abs(mean - exact) / (c0 - c1))
    print(f"gel-mean Cl against the slab series: worst {worst:.3g} of the change")
    # measured 7.5e-4 (the 2.5e-5 is the electroneutral level's, test_electroneutral:
    # here the bath is mixed by D x 1e3 and the gel mesh is coarse; 9.2e-4 with D x 1e4)
    assert worst < 2.5e-3


def test_serial_and_two_ranks_agree(tmp_path):
    text = (ROOT / "demos" / "fixed_domain_1d.toml").read_text()
    text = text.replace("end = 3000.0", "end = 50.0")
    f = tmp_path / "s.toml"
    f.write_text(text)
    p1 = run_cli(["run", f, "--out", tmp_path / "serial"])
    assert p1.returncode == 0, p1.stderr[-2000:]
    run_mpi(["-m", "gelfem.cli", "run", f, "--out", tmp_path / "par"])
    a = json.loads((tmp_path / "serial" / "summary.json").read_text())
    b = json.loads((tmp_path / "par" / "summary.json").read_text())
    for k in ("Na", "Cl"):
        assert a["gel_center"][k] == pytest.approx(b["gel_center"][k], rel=1e-8)
    assert a["donnan_potential"] == pytest.approx(b["donnan_potential"], rel=1e-8)
    assert a["interface_potential"] == pytest.approx(b["interface_potential"], rel=1e-8)
    assert a["steps"] == b["steps"] and a["mesh"]["cells"] == b["mesh"]["cells"]
    assert a["mesh"]["dofs"] == b["mesh"]["dofs"]


def test_three_dimensional_equilibrium_donnan_and_interface():
    """3D (eighth symmetry, hexahedra, coarse growth): Donnan at the centre, PB at the face."""
    s = scene_1d(
        geometry={
            "dim": 3,
            "bath": [0.015] * 3,
            "gel": [0.005] * 3,
            "symmetry": "eighth",
            "growth": 3.0,
            "bulk_size": 2.5e-3,
        }
    )
    p = equilibrium(s, 2.0)
    c, _ = node_values(p, [0.0, 0.0, 0.0])
    assert c == pytest.approx(donnan(2.0)[0], rel=1e-6)
    _, y0 = node_values(p, [0.0025, 0.0, 0.0])
    y0_exact = ref.interface_potential((1, -1), (2.0, 2.0), 2.0)[1]
    print(f"3D interface potential, relative error {y0 / y0_exact - 1:.3g}")
    assert y0 == pytest.approx(y0_exact, rel=4e-4)  # measured 1.3e-4
    assert p.smesh.h_min_over_debye == pytest.approx(0.25, rel=0.05)


def test_iterative_solver_option_reaches_donnan():
    s = scene_1d(numerics={"solver": "iterative"})
    p = equilibrium(s, 2.0)
    c, _ = node_values(p, [0.0])
    assert c == pytest.approx(donnan(2.0)[0], rel=1e-6)
