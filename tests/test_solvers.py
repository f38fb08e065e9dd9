"""The block-preconditioned iterative solver (numerics.solver = "iterative": FGMRES +
PCFIELDSPLIT by field name, AMG on the potential's Schur complement) against MUMPS LU: the
same results, serial and on 2 ranks, and Krylov iterations per Newton step that do not grow
with the bulk mesh. The reference is the direct solve of the same slab systems (LU), which
shares nothing with the preconditioner but the residual."""

import json

import pytest

from conftest import run_mpi, scene_toml
from gelfem import scene as scn

GEO_1D = {"dim": 1, "bath": [0.015], "gel": [0.005], "symmetry": "half", "growth": 1.3, "bulk_size": 2.5e-4}
# a small 2D quarter: Debye layer resolved (h_min = Debye/4), coarse grading
GEO_2D = {
    "dim": 2,
    "bath": [0.015, 0.015],
    "gel": [0.005, 0.005],
    "symmetry": "quarter",
    "growth": 2.0,
    "bulk_size": 1e-3,
}


def scene_dict(model="chemo-electric", solver="lu", end=20.0, geo=GEO_1D, **over):
    return {
        "model": model,
        "geometry": {**geo, **over},
        "bath": {"salt_initial": 2.0, "salt": 1.0},
        "time": {"end": end, "scheme": "dG1", "tolerance": 1e-2, "dt_max": 400.0},
        "numerics": {"solver": solver},
        "output": {"xdmf": False, "png": False},
    }


def run(d, out=None):
    from gelfem.fem import driver as runner

    return runner.run(scn.parse(d), out)


def two_ranks(tmp_path, d) -> dict:
    """The summary of ``gelfem run`` of scene ``d`` under mpirun -n 2."""
    f = tmp_path / "it.toml"
    f.write_text(scene_toml(d))
    run_mpi(["-m", "gelfem.cli", "run", f, "--out", tmp_path / "par"])
    return json.loads((tmp_path / "par" / "summary.json").read_text())


def compared(s):
    vals = [s["gel_center"]["Na"], s["gel_center"]["Cl"], s["donnan_potential"], s["interface_potential"]]
    if s["swelling_ratio"] is not None:
        vals.append(s["swelling_ratio"])
    return vals


@pytest.mark.parametrize("model", ["chemo-electric", "chemo-electro-mechanical"])
def test_iterative_equals_lu_1d(model):
    lu = run(scene_dict(model, "lu"))
    it = run(scene_dict(model, "iterative"))
    # reached: 3e-14 (chemo-electric), 5e-11 (mechanical: potentials)
    assert compared(it) == pytest.approx(compared(lu), rel=1e-9)
    assert lu["linear_iterations_mean"] is None and lu["linear_iterations_max"] is None
    # measured (chemo-electric): mean 4.4, max 12
    assert 2.0 < it["linear_iterations_mean"] <= it["linear_iterations_max"] <= 40
    assert it["memory_peak"]["max"] >= it["memory_peak"]["rank0"] > 1e7


# the same slab systems for both solvers: equal slabs (adaptive slabs follow the iterates, so
# two solvers that stop Newton at slightly different iterates choose different slabs; that,
# not the linear solver, was the 4e-7 of the potentials measured with adaptive slabs) and
# converged Newton (the stops the runner recommends for the Debye-layer rows)
SAME_SLABS_2D = {
    "time": {"adaptive": False, "dt_initial": 0.002},
    "numerics": {"newton_atol": 1e-14, "newton_rtol": 1e-12, "newton_stol": 1e-12, "newton_max_it": 40},
}


def same_slabs(d):
    for k, v in SAME_SLABS_2D.items():
        d[k] = {**d[k], **v}
    return d


def test_iterative_equals_lu_2d():
    lu = run(same_slabs(scene_dict("chemo-electric", "lu", end=0.01, geo=GEO_2D)))
    it = run(same_slabs(scene_dict("chemo-electric", "iterative", end=0.01, geo=GEO_2D)))
    assert it["mesh"]["h_min_over_debye"] == pytest.approx(0.25, rel=0.02)
    c = ["Na", "Cl"]
    # concentrations: reached 1e-15
    assert [it["gel_center"][k] for k in c] == pytest.approx([lu["gel_center"][k] for k in c], rel=1e-13)
    # potentials: reached 1.6e-10 (gel centre) and 3.0e-10 (interface); with the default
    # Newton stops 1.3e-8 / 2.4e-8, with adaptive slabs as well 2e-7 / 4e-7
    pots = ["donnan_potential", "interface_potential"]
    assert [it[k] for k in pots] == pytest.approx([lu[k] for k in pots], rel=3e-9)
    # measured: mean 12.6 Krylov iterations per Newton step
    assert it["linear_iterations_mean"] <= 40 and it["linear_iterations_max"] <= 60


@pytest.mark.mpi
@pytest.mark.parametrize("model", ["chemo-electric", "chemo-electro-mechanical"])
def test_iterative_on_two_ranks_equals_serial_lu(tmp_path, model):
    lu = run(scene_dict(model, "lu", end=5.0))
    par = two_ranks(tmp_path, scene_dict(model, "iterative", end=5.0))
    assert compared(par) == pytest.approx(compared(lu), rel=1e-8)
    assert par["linear_iterations_mean"] > 2.0
    assert par["memory_peak"]["max"] >= par["memory_peak"]["rank0"] > 1e7


@pytest.mark.mpi
@pytest.mark.parametrize(
    "model,rel_serial,rel_ranks",
    [("chemo-electric", 1e-12, 1e-12), ("chemo-electro-mechanical", 1e-8, 1e-8)],
)
def test_superlu_dist_equals_mumps_serial_and_on_two_ranks(tmp_path, model, rel_serial, rel_ranks):
    """Debian's PETSc has a second distributed LU, SuperLU_DIST ([numerics.petsc]
    pc_factor_mat_solver_type = "superlu_dist"): the same slabs, Newton iterations and
    results as serial MUMPS, serial and on 2 ranks. Reached: serial 1.3e-13 (chemo-electric)
    and 1.0e-12 (mechanical); 2 ranks 1.7e-13 and 1.3e-11 (the interface potential; MUMPS
    itself on 2 ranks: 1.2e-11). On Debian 13 SuperLU_DIST runs OpenMP threads in a serial
    run: two serial mechanical runs differ by up to 1.3e-11 (0 with one thread), and once
    took one Newton iteration more (135 against 134), so that level's Newton stops may land
    one iterate apart: 1e-8, the suite's figure for that (as for iterative against LU).
    Slower here (README, "Parallel runs")."""
    lu = run(scene_dict(model, "lu", end=5.0))
    d = scene_dict(model, "lu", end=5.0)
    d["numerics"]["petsc"] = {"pc_factor_mat_solver_type": "superlu_dist"}
    for s, rel in ((run(d), rel_serial), (two_ranks(tmp_path, d), rel_ranks)):
        assert s["steps"] == lu["steps"] and abs(s["newton_iterations"] - lu["newton_iterations"]) <= 1
        assert compared(s) == pytest.approx(compared(lu), rel=rel, abs=0)
        assert compared(s) != compared(lu)  # another factorisation ran: not MUMPS's bits


def test_krylov_iterations_bounded_under_bulk_refinement():
    """Bulk cells 4e-4, 2e-4, 1e-4 m (the Debye-layer cells unchanged, h_min = Debye/4, and
    included): the mean Krylov iterations per Newton step stay within 1.5x of each other
    (the issue's bound; measured 5.49, 5.48, 5.39; 2D quarter in demos/benchmark_solvers.py:
    12.3, 12.4, 12.5 for bulk 1, 0.5, 0.25 mm)."""
    means = []
    for h in (4e-4, 2e-4, 1e-4):
        s = run(scene_dict("chemo-electric", "iterative", end=20.0, bulk_size=h))
        assert s["mesh"]["h_min_over_debye"] == pytest.approx(0.25, rel=0.02)
        means.append(s["linear_iterations_mean"])
    assert max(means) <= 40
    assert max(means) / min(means) <= 1.5


@pytest.mark.mpi
def test_iterative_2d_on_two_ranks_equals_serial_lu(tmp_path):
    """The small 2D quarter on the same slabs: 2-rank iterative against serial LU."""
    lu = run(same_slabs(scene_dict("chemo-electric", "lu", end=0.01, geo=GEO_2D)))
    par = two_ranks(tmp_path, same_slabs(scene_dict("chemo-electric", "iterative", end=0.01, geo=GEO_2D)))
    c = ["Na", "Cl"]
    assert [par["gel_center"][k] for k in c] == pytest.approx([lu["gel_center"][k] for k in c], rel=1e-13)
    pots = ["donnan_potential", "interface_potential"]
    assert [par[k] for k in pots] == pytest.approx([lu[k] for k in pots], rel=3e-9)
    assert par["linear_iterations_mean"] <= 40 and par["linear_iterations_max"] <= 60


def test_iterative_equals_lu_2d_mechanical():
    """The same small 2D quarter with the gel's displacement (eliminated with the
    concentrations): measured agreement 5.3e-11 (interface potential), 4e-15 (swelling
    ratio); Krylov mean 10.3, max 31."""
    lu = run(scene_dict("chemo-electro-mechanical", "lu", end=0.01, geo=GEO_2D))
    it = run(scene_dict("chemo-electro-mechanical", "iterative", end=0.01, geo=GEO_2D))
    assert compared(it) == pytest.approx(compared(lu), rel=5e-10)
    assert it["linear_iterations_mean"] <= 40 and it["linear_iterations_max"] <= 60


def test_mumps_options_of_the_scene_reach_the_factorisation():
    """[numerics.petsc] mat_mumps_* options are read by PETSc at the first factorisation, after
    the solver is built: they must still be set then (they were dropped before: the scene's
    MUMPS settings, e.g. the ordering, were silently ignored)."""
    import ufl
    from dolfinx import fem, mesh
    from mpi4py import MPI

    from gelfem import compat
    from gelfem.fem.solvers.newton import NewtonSolver

    m = mesh.create_unit_interval(MPI.COMM_WORLD, 16)
    V = compat.function_space(m, compat.element("Lagrange", compat.cell_name(m), 1))
    u, v = fem.Function(V), ufl.TestFunction(V)
    residual = (ufl.inner(ufl.grad(u), ufl.grad(v)) + (u + u**3 - 1.0) * v) * ufl.dx
    s = NewtonSolver(residual, u, [], options={"mat_mumps_icntl_14": 55, "mat_mumps_icntl_7": 0})
    assert s.solve().converged
    factor = s.snes.getKSP().getPC().getFactorMatrix()
    assert (factor.getMumpsIcntl(14), factor.getMumpsIcntl(7)) == (55, 0)
    assert u.x.array.min() == pytest.approx(0.6823278038280193, rel=1e-8)  # u + u^3 = 1
    s.destroy()


@pytest.mark.parametrize("line_search", ["basic", "bt", "l2"])
def test_a_line_search_damps_newton_from_its_own_iterate(line_search):
    """atan(u - a) = 0 from u - a = 3: full Newton steps overshoot and diverge (|u - a| > 1.39
    does), a backtracking (bt) or l2 line search converges to the root a. Its trial points are
    evaluated without moving SNES's iterate (they once overwrote it: every trial then started
    from the last trial, and bt failed at once)."""
    import numpy as np
    import ufl
    from dolfinx import fem, mesh
    from mpi4py import MPI

    from gelfem import compat
    from gelfem.fem.solvers.newton import NewtonSolver

    m = mesh.create_unit_interval(MPI.COMM_WORLD, 4)
    V = compat.function_space(m, compat.element("Lagrange", compat.cell_name(m), 1))
    u, v, a = fem.Function(V), ufl.TestFunction(V), 0.5
    u.x.array[:] = a + 3.0
    s = NewtonSolver(ufl.atan(u - a) * v * ufl.dx, u, [], options={"snes_linesearch_type": line_search})
    res = s.solve()
    s.destroy()
    if line_search == "basic":
        assert not res.converged  # measured: |u - a| 3e292 after 9 iterations (LU then fails)
        return
    assert res.converged, res
    assert np.abs(u.x.array - a).max() < 1e-15  # measured: 0 (bt, 6 iterations), 1.1e-16 (l2, 4)


# a shortened 3D case: the eighth cube, Debye-resolved (h_min = Debye/4), with the Debye
# length widened (permittivity x 1e4: 0.64 um) so that a 0.2 mm gel has few cells
GEO_3D = {
    "dim": 3,
    "bath": [6e-4] * 3,
    "gel": [2e-4] * 3,
    "symmetry": "eighth",
    "growth": 3.0,
    "bulk_size": 5e-5,
}


def scene_3d(model, solver):
    # two 1 ms dG(0) slabs (half the unknowns of dG(1), whose slab copies the 1D and 2D
    # two-rank cases check): the 2-rank runs took 8 and 9 minutes with four dG(1) slabs
    # beside the container's suite on a 2-core machine; the mechanical serial run 52 s
    # against 152 s with two dG(1) slabs
    d = scene_dict(model, solver, end=0.002, geo=GEO_3D)
    d["physics"] = {"permittivity_scaling": 1e4}
    d["time"].update(dt_initial=1e-3, scheme="dG0")
    return d


@pytest.mark.mpi
@pytest.mark.parametrize(
    "model,solver,rel",
    # two dG(0) slabs, reached: 5.9e-14 (iterative), 1.3e-13 (LU)
    [("chemo-electric", "iterative", 5e-13), ("chemo-electro-mechanical", "lu", 1e-12)],
)
def test_3d_debye_resolved_two_ranks_equal_serial_lu(tmp_path, model, solver, rel):
    """The 3D eighth cube, a few slabs of the transient: serial LU against 2 ranks (the
    chemo-electric level with the iterative solver, the mechanical one with LU)."""
    serial = run(scene_3d(model, "lu"))
    assert serial["mesh"]["h_min_over_debye"] == pytest.approx(0.25, rel=0.02)
    assert serial["steps"] >= 2 and serial["final_time"] == pytest.approx(0.002)
    par = two_ranks(tmp_path, scene_3d(model, solver))
    assert par["steps"] == serial["steps"]
    assert compared(par) == pytest.approx(compared(serial), rel=rel)
    # the ions are leaving the gel (0.002 s of a ~10 s transient)
    assert serial["gel_mean"]["Na"] < 3.236


# the electroneutral level (gel only): the potential's rows are lumped, so its block is
# diagonal and eliminated exactly; the ions' Schur complement takes one BoomerAMG cycle
GEL_2D = {"dim": 2, "gel": [0.005, 0.005], "symmetry": "quarter", "bulk_size": 2.5e-4}


def en_scene(solver, bulk_size=2.5e-4, end=5.0):
    return {
        "model": "electroneutral",
        "geometry": {**GEL_2D, "bulk_size": bulk_size},
        "bath": {"salt_initial": 2.0, "salt": 1.0},
        "time": {"end": end, "scheme": "dG1", "adaptive": False, "dt_initial": 1.0},
        "numerics": {"solver": solver},
        "output": {"xdmf": False, "png": False},
    }


def run_level(d):
    from gelfem import api

    return api.run(scn.parse(d))


def en_values(s):
    return [s["gel_center"]["Na"], s["gel_center"]["Cl"], s["gel_mean"]["Na"], s["donnan_potential"]]


def test_electroneutral_iterative_equals_lu_and_iterations_bounded():
    """Bulk cells 0.5, 0.25, 0.125 mm (108 to 1323 dofs): iterative = LU (reached 2e-16 to
    4e-15) and Krylov iterations per Newton step 10.2 / 9.9 / 9.9 (GMRES + ASM/ILU, before:
    5.0 / 8.2 / 13.1, growing 1.6x per refinement); 6.25e-5 m: 10.0 (not run here)."""
    means = []
    for h in (5e-4, 2.5e-4, 1.25e-4):
        lu = run_level(en_scene("lu", h))
        it = run_level(en_scene("iterative", h))
        assert en_values(it) == pytest.approx(en_values(lu), rel=5e-14)
        assert it["newton_iterations"] == lu["newton_iterations"]
        means.append(it["linear_iterations_mean"])
    assert max(means) <= 40
    assert max(means) / min(means) <= 1.2, means


@pytest.mark.mpi
def test_electroneutral_iterative_on_two_ranks_equals_serial_lu(tmp_path):
    lu = run_level(en_scene("lu", 1.25e-4))
    par = two_ranks(tmp_path, en_scene("iterative", 1.25e-4))
    assert en_values(par) == pytest.approx(en_values(lu), rel=1e-12)
    assert 5 <= par["linear_iterations_mean"] <= 15


def bath_scene(solver, bulk_size, end=0.1):
    """The electroneutral level with its bath at rest on the mesh (``bath.transport =
    "diffusion"``: the bath's side of the potential "phi_bath" a second multiplier), 2D
    quarter, the first 0.1 s after the bath exchange (fixed 10-ms dG(1) slabs)."""
    d = en_scene(solver, bulk_size, end)
    d["geometry"]["bath"] = [0.015, 0.015]
    d["bath"]["transport"] = "diffusion"
    d["time"]["dt_initial"] = 0.01
    return d


def test_diffusion_bath_iterative_equals_lu_and_iterations_bounded():
    """Both multipliers (phi, phi_bath: lumped rows) eliminated by their diagonal, the ions'
    Schur complement by one plain-aggregation GAMG cycle (BoomerAMG did not converge on it):
    bulk 1 mm and 0.5 mm, iterative = LU and Krylov iterations per Newton step bounded
    (reached: iterative = LU, Newton iterations equal; 9.7 and 8.8 per Newton step; the 3D
    eighth cube at 2 and 1 mm: 9.0 and 9.8, demos/performance.md)."""
    means = []
    for h in (1e-3, 5e-4):
        lu = run_level(bath_scene("lu", h))
        it = run_level(bath_scene("iterative", h))
        assert en_values(it) == pytest.approx(en_values(lu), rel=1e-8)
        assert it["newton_iterations"] == lu["newton_iterations"]
        means.append(it["linear_iterations_mean"])
    print("Krylov iterations per Newton step:", means)
    assert max(means) <= 30, means
    assert means[1] / means[0] <= 1.2, means


def pm_scene(solver, bulk_size, dt=1e-3, slabs=3, stabilisation=0.25, geo=GEL_2D):
    """The paper's gel at the porous-media level (k = 1e-14 m^4/(N s)), equal slabs of dt."""
    return {
        "model": "porous-media",
        "geometry": {**geo, "bulk_size": bulk_size},
        "gel": {"fixed_charge": 2.0, "shear_modulus": 1e4, "chi": 0.5, "permeability": 1e-14},
        "bath": {"salt_initial": 2.0, "salt": 1.0},
        "time": {"end": slabs * dt, "scheme": "dG1", "adaptive": False, "dt_initial": dt},
        "numerics": {"solver": solver, "pressure_stabilisation": stabilisation},
        "output": {"xdmf": False, "png": False},
    }


def pm_values(s):
    """What a few short slabs change: the mean ions (the centre and the potential are still
    the initial Donnan values) and the volume change."""
    return [s["gel_mean"]["Na"], s["gel_mean"]["Cl"], s["swelling_ratio"] - 1]


@pytest.mark.parametrize("dt", [1e-3, 1.0])
def test_porous_media_iterative_equals_lu_and_iterations_bounded(dt):
    """The fixed-stress block preconditioner on the stabilised P1-P1 porous medium, bulk 0.5,
    0.25, 0.125 mm (216 to 2646 dofs), on slabs far shorter than h^2/(k M) (1 ms) and on 1-s
    slabs: iterative = LU (mean ions, V/V0 - 1: reached 1e-16 to 5.7e-11) and Krylov
    iterations per Newton step 21.1 / 25.1 / 30.3 (1 ms) and 19.3 / 20.1 / 22.1 (1 s); at
    0.0625 / 0.03125 mm 35.4 / 42.6 and 23.5 / 25.9 (not run here). Unstabilised, with exact
    sub-solves, 49 / 94 / 187 (1 ms)."""
    means = []
    for h in (5e-4, 2.5e-4, 1.25e-4):
        lu = run_level(pm_scene("lu", h, dt))
        it = run_level(pm_scene("iterative", h, dt))
        # reached <= 4.7e-13 (Debian 12) and 5.7e-11 (Debian 13, CI of stop 29): the Krylov
        # tolerance is 1e-10 per Newton step, so agreement is bounded by that, not by LU's
        assert pm_values(it) == pytest.approx(pm_values(lu), rel=5e-10, abs=0)
        assert it["newton_iterations"] == lu["newton_iterations"]
        means.append(it["linear_iterations_mean"])
    assert max(means) <= 40, means
    assert means[-1] / means[0] <= 1.5, means


@pytest.mark.mpi
def test_porous_media_iterative_on_two_ranks_equals_serial_lu(tmp_path):
    lu = run_level(pm_scene("lu", 2.5e-4))
    par = two_ranks(tmp_path, pm_scene("iterative", 2.5e-4))
    assert pm_values(par) == pytest.approx(pm_values(lu), rel=5e-12, abs=0)
    assert 15 <= par["linear_iterations_mean"] <= 35


GEL_3D = {"dim": 3, "gel": [0.005] * 3, "symmetry": "eighth"}


def test_porous_media_iterative_equals_lu_in_3d():
    """The eighth gel cube at bulk 0.5 mm, three 1-ms slabs: the fixed-stress split with a
    3-component displacement = LU (reached 6.9e-13; mean 37.1 Krylov iterations). Its counts
    are not bounded in 3D (37.1 / 51.4 / 97.9 at 0.5 / 0.25 / 0.125 mm, README), so only this
    mesh's is held. On a mesh this coarse the stabilisation's time c h_max^2 / (k M) (h_max a
    cube's diagonal, M = 17.72 kPa: test_porous_media's closed form) is 1e3 s, so the gel has
    swollen by 72 % of its equilibrium after 3 ms (unstabilised: 2.5 %)."""
    lu = run_level(pm_scene("lu", 5e-4, geo=GEL_3D))
    it = run_level(pm_scene("iterative", 5e-4, geo=GEL_3D))
    assert it["stabilisation_time"] == pytest.approx(0.25 * 3 * 5e-4**2 / (1e-14 * 17.72e3), rel=1e-3)
    swelling = it["statistical"]["swelling_ratio"] - 1
    exact = run_level(pm_scene("lu", 5e-4, geo=GEL_3D, stabilisation=0.0))
    assert it["swelling_ratio"] - 1 > 0.5 * swelling > 10 * (exact["swelling_ratio"] - 1)
    assert pm_values(it) == pytest.approx(pm_values(lu), rel=5e-12, abs=0)
    assert it["newton_iterations"] == lu["newton_iterations"]
    assert 20 <= it["linear_iterations_mean"] <= 45


def test_porous_media_p2_iterative_equals_lu_in_3d_on_full_newton():
    """P2 displacement / P1 solvent (the stable pair, no stabilisation) on the eighth gel cube
    at bulk 1 mm, three 1-ms slabs: iterative = LU (reached 1.5e-12, Debian 13 1.3e-12), equal
    Newton iterations. The AMG split takes full Newton on a new Jacobian: the first slab's
    kept Jacobian (the start state's) diverges after 5 steps (SNES DTOL, LU alike) of 73-84
    Krylov iterations. Reached: 28.7 Krylov iterations per Newton step (Debian 13 28.9; 50.2
    with that attempt); the first step takes 73, every later one 20-26 (performance.md)."""
    runs = []
    for solver in ("lu", "iterative"):
        d = pm_scene(solver, 1e-3, geo=GEL_3D, stabilisation=0.0)
        d["numerics"]["displacement_degree"] = 2
        runs.append(run_level(d))
    lu, it = runs
    assert pm_values(it) == pytest.approx(pm_values(lu), rel=1.5e-11, abs=0)
    assert it["newton_iterations"] == lu["newton_iterations"]
    assert 20 <= it["linear_iterations_mean"] <= 31
