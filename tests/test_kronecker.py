"""numerics.solver = "kronecker" (gelfem/fem/slab_kronecker.py): GMRES on the dG(1) slab
Jacobian preconditioned by its time-diagonalised Kronecker approximation, one spatial LU.
References: the slab matrix's time structure derived here from the Radau nodes (not from
gelfem's dg_time), and the direct solve of the same slabs (LU)."""

import numpy as np
import pytest

from hostile import cli, one_error_line
from test_solvers import compared, run, same_slabs, scene_dict, two_ranks, GEO_2D


def test_radau_time_matrix_has_the_complex_pair_of_radau_iia():
    """The 2x2 time data the PC diagonalises, derived independently: Lagrange basis on the
    right Radau nodes 1/3, 1 (l_0 = 3/2 (1 - tau), l_1 = (3 tau - 1)/2), weights 3/4, 1/4;
    the conservative time term's derivative A_t[i, k] = d_i1 d_k1 - w_k l_i'(tau_k).
    W^-1 A_t is the inverse of Radau IIA(3)'s Butcher matrix [[5/12, -1/12], [3/4, 1/4]],
    eigenvalues 2 +- i sqrt 2; the PC's real form V R V^-1 reproduces it."""
    from gelfem.fem.stepping.dg_time import slab
    from gelfem.fem.solvers.kronecker import time_transform

    w = np.array([0.75, 0.25])
    dl = np.array([-1.5, 1.5])  # l_i' (constant)
    At = np.array([[(i == 1) * (k == 1) - w[k] * dl[i] for k in range(2)] for i in range(2)])
    butcher = np.array([[5 / 12, -1 / 12], [3 / 4, 1 / 4]])
    assert At / w[:, None] == pytest.approx(np.linalg.inv(butcher), rel=1e-14)
    t = time_transform(slab(1))
    assert t["At"] == pytest.approx(At, rel=1e-14)
    assert (t["a"], t["b"]) == pytest.approx((2.0, np.sqrt(2.0)), rel=1e-14)
    R = np.array([[t["a"], t["b"]], [-t["b"], t["a"]]])
    assert t["V"] @ R @ t["Vinv"] == pytest.approx(At / w[:, None], rel=1e-13)


def _exact_kronecker_slab(n=6, nf=2, dt=0.7, seed=1):
    """A slab matrix with the PC's assumed structure, built from the Radau data derived in
    the test above: per node field 0 has a mass term (M > 0, like an ion), field 1 none
    (like the potential: its rows hold the spatial part without the weight w_i); K
    symmetric positive definite, so PRESB's bound [1/2, 1] holds exactly."""
    rng = np.random.default_rng(seed)
    m = n * nf
    Q = rng.standard_normal((m, m))
    K = Q @ Q.T / m + np.eye(m)
    M = np.diag([rng.uniform(0.5, 2.0) if j % nf == 0 else 0.0 for j in range(m)])
    w = np.array([0.75, 0.25])
    At = np.array([[1.125, 0.375], [-1.125, 0.625]])  # d_i1 d_k1 - w_k l_i'(tau_k)
    mass_rows = np.array([j % nf == 0 for j in range(m)])
    J = np.zeros((2 * m, 2 * m))
    node, field = np.divmod(np.arange(m), nf)
    for i in range(2):
        for k in range(2):
            blk = At[i, k] * M + (i == k) * dt * np.where(mass_rows[:, None], w[i], 1.0) * K
            J[np.ix_(_slab_dofs(node, i, field, nf), _slab_dofs(node, k, field, nf))] = blk
    return J, n, nf


def _slab_dofs(node, copy, field, nf):
    """The blocked slab space's numbering: copies interleaved per node."""
    return node * 2 * nf + copy * nf + field


def _exact_slab_operator():
    """The exact Kronecker slab as a serial PETSc matrix, with a KroneckerPC over its copies'
    index sets: (dense J, matrix, PC context)."""
    from petsc4py import PETSc

    from gelfem.fem.stepping.dg_time import slab
    from gelfem.fem.solvers.kronecker import KroneckerPC

    J, n, nf = _exact_kronecker_slab()
    N = J.shape[0]
    A = PETSc.Mat().createAIJ([N, N], comm=PETSc.COMM_SELF)
    A.setPreallocationNNZ(N)
    A.setValues(range(N), range(N), J)
    A.assemble()
    node, field = np.divmod(np.arange(n * nf), nf)
    sets = [
        PETSc.IS().createGeneral(_slab_dofs(node, c, field, nf).astype(PETSc.IntType), comm=PETSc.COMM_SELF)
        for c in range(2)
    ]
    return J, A, KroneckerPC(sets, nf, slab(1))


def test_preconditioned_spectrum_of_an_exact_kronecker_slab():
    """On a matrix of exactly the assumed structure (symmetric K, rows with and without a
    mass term) the preconditioned spectrum is PRESB's: real, in [1/2, 1]. A sign error in
    the transform or B, or the missing w_i weighting of the rows without mass, moves
    eigenvalues out of it (measured by the review: to 1/3)."""
    from petsc4py import PETSc

    J, A, ctx = _exact_slab_operator()
    N = J.shape[0]
    pc = PETSc.PC().create(PETSc.COMM_SELF)
    pc.setType(PETSc.PC.Type.PYTHON)
    pc.setPythonContext(ctx)
    pc.setOperators(A, A)
    pc.setUp()
    Pinv = np.zeros((N, N))
    x, y = A.createVecs()
    for j in range(N):
        x.set(0.0)
        x.setValue(j, 1.0)
        x.assemble()
        pc.apply(x, y)
        Pinv[:, j] = y.getArray()
    ev = np.linalg.eigvals(J @ Pinv)
    assert np.abs(ev.imag).max() < 1e-10
    assert 0.5 - 1e-10 <= ev.real.min() and ev.real.max() <= 1.0 + 1e-10
    assert ev.real.min() < 0.9  # not the identity: the approximation is PRESB's, not exact
    pc.destroy()
    A.destroy()


@pytest.mark.parametrize("override", [None, 1e-9])
def test_spatial_lu_reads_the_solver_options(override):
    """The chemo-electric level's spatial LU is MUMPS in block low-rank factors to 1e-6 (the
    3D speed-up, README), read under the outer solver's prefix, so [numerics.petsc]
    overrides it; GMRES converges in PRESB's few iterations still."""
    from petsc4py import PETSc

    from gelfem.fem.solvers.newton import DEFAULTS_KRONECKER
    from gelfem.fem.solvers.kronecker import BLR_OPTIONS

    J, A, ctx = _exact_slab_operator()
    N = J.shape[0]
    prefix = f"test_kron_{override is None}_"
    user = {} if override is None else {"mat_mumps_cntl_7": override}
    opts = {**DEFAULTS_KRONECKER, **BLR_OPTIONS, **user}
    db = PETSc.Options()
    for k, v in opts.items():
        db[prefix + k] = v
    ksp = PETSc.KSP().create(PETSc.COMM_SELF)
    try:
        ksp.setOptionsPrefix(prefix)
        ksp.setOperators(A, A)
        ksp.setFromOptions()
        ksp.getPC().setPythonContext(ctx)
        ksp.setUp()
        F = ctx.inner.getFactorMatrix()
        assert F.getMumpsIcntl(35) == 2
        assert F.getMumpsCntl(7) == pytest.approx(1e-6 if override is None else override, rel=1e-12)
        b, x = A.createVecs()
        b.setArray(np.linspace(1.0, 2.0, N))
        ksp.solve(b, x)
        assert ksp.getConvergedReason() > 0 and ksp.getIterationNumber() <= 6
        r = J @ x.getArray() - b.getArray()
        assert np.linalg.norm(r) <= 1e-3 * np.linalg.norm(b.getArray())
    finally:
        for k in opts:
            db.delValue(prefix + k)
        ksp.destroy()
        A.destroy()


@pytest.mark.parametrize(
    "model,petsc,cntl7",
    [
        ("chemo-electric", {}, 1e-6),
        ("chemo-electric", {"mat_mumps_cntl_7": 1e-9}, 1e-9),
        ("chemo-electro-mechanical", {}, None),  # slower with them (README)
    ],
)
def test_block_low_rank_factors_for_the_chemo_electric_level(model, petsc, cntl7):
    """The slab solver's options: the chemo-electric level's kronecker PC factorises S in
    block low-rank factors unless [numerics.petsc] says otherwise; the mechanical level's
    and every LU solver's factors stay exact."""
    from petsc4py import PETSc

    from gelfem import scene as scn
    from gelfem.fem import problem as ce
    from gelfem.fem.solvers.build import slab_solver_kept
    from gelfem.fem.mesh import load_mesh

    db = PETSc.Options()
    for solver in ("kronecker", "lu"):
        d = scene_dict(model, solver)
        d["numerics"]["petsc"] = petsc
        s = scn.parse(d)
        newton, _, _ = slab_solver_kept(ce.build(s, load_mesh(s)))
        low_rank = solver == "kronecker" and cntl7 is not None
        assert db.hasName(newton.prefix + "mat_mumps_icntl_35") == low_rank
        if low_rank:
            assert db.getReal(newton.prefix + "mat_mumps_cntl_7") == pytest.approx(cntl7, rel=1e-12)
        newton.destroy()


@pytest.mark.parametrize("model", ["chemo-electric", "chemo-electro-mechanical"])
def test_kronecker_equals_lu_1d(model):
    """The same slabs and results as LU; Krylov iterations few (the PC's bound [1/2, 1]
    does not depend on dt, and the Newton steps' linear tolerance is 1e-3)."""
    lu = run(scene_dict(model, "lu"))
    kr = run(scene_dict(model, "kronecker"))
    assert kr["steps"] == lu["steps"]
    assert compared(kr) == pytest.approx(compared(lu), rel=REL_1D[model])
    assert 1.0 < kr["linear_iterations_mean"] <= kr["linear_iterations_max"] <= 8


# reached 2.3e-11 and 5.9e-10 (Krylov mean 4.1 and 2.9, max 6; Newton 165 against LU's 161
# and 161 against 151: modified Newton's steps are inexact here)
REL_1D = {"chemo-electric": 2e-10, "chemo-electro-mechanical": 4e-9}


def test_kronecker_equals_lu_2d_same_slabs():
    """The small 2D quarter (Debye-layer cells included) on equal slabs, converged Newton."""
    lu = run(same_slabs(scene_dict("chemo-electric", "lu", end=0.01, geo=GEO_2D)))
    kr = run(same_slabs(scene_dict("chemo-electric", "kronecker", end=0.01, geo=GEO_2D)))
    # reached 1.8e-11 (Krylov mean 2.1, max 4)
    assert compared(kr) == pytest.approx(compared(lu), rel=1e-10)
    assert kr["linear_iterations_max"] <= 8


def test_kronecker_iterations_bounded_under_bulk_refinement():
    """Bulk cells 4e-4, 2e-4, 1e-4 m (Debye-layer cells unchanged): the mean Krylov
    iterations per Newton step stay within 1.5x of each other (measured 4.14, 4.12, 4.12 on
    108, 121 and 153 cells)."""
    means = []
    for h in (4e-4, 2e-4, 1e-4):
        s = run(scene_dict("chemo-electric", "kronecker", end=20.0, bulk_size=h))
        means.append(s["linear_iterations_mean"])
    assert max(means) <= 8 and max(means) / min(means) <= 1.5


@pytest.mark.mpi
def test_kronecker_on_two_ranks_equals_serial_lu(tmp_path):
    lu = run(scene_dict("chemo-electric", "lu", end=5.0))
    par = two_ranks(tmp_path, scene_dict("chemo-electric", "kronecker", end=5.0))
    # reached 3.4e-9 (the interface potential: Newton stops a different iterate)
    assert compared(par) == pytest.approx(compared(lu), rel=1e-8)
    assert par["linear_iterations_mean"] > 1.0


@pytest.mark.parametrize(
    "over,key",
    [
        ({"time": {"scheme": "dG2"}}, "numerics.solver"),
        ({"time": {"scheme": "dG0"}}, "numerics.solver"),
        ({"model": "porous-media"}, "numerics.solver"),
        ({"model": "electroneutral"}, "numerics.solver"),
        ({"numerics": {"coupling": "staggered"}}, "numerics.solver"),
        ({"numerics": {"petsc": {"pc_type": "jacobi"}}}, "numerics.petsc.pc_type"),
    ],
)
def test_kronecker_refused_outside_dg1_debye_levels(tmp_path, over, key):
    from conftest import scene_toml

    d = scene_dict("chemo-electric", "kronecker")
    for k, v in over.items():
        d[k] = {**d[k], **v} if isinstance(v, dict) else v
    f = tmp_path / "s.toml"
    f.write_text(scene_toml(d))
    rc, _, err = cli("check", f)
    assert rc == 2 and key in one_error_line(err) and "kronecker" in err, err
