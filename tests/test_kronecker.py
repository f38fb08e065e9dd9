"""numerics.solver = "kronecker" (gelfem/fem/slab_kronecker.py): GMRES on the dG(1) slab
Jacobian preconditioned by its time-diagonalised Kronecker approximation, one spatial LU.
References: the slab matrix's time structure derived here from the Radau nodes (not from
gelfem's dg_time), and the direct solve of the same slabs (LU)."""

import numpy as np
import pytest

from hostile import cli
from test_solvers import compared, run, same_slabs, scene_dict, two_ranks, GEO_2D


def test_radau_time_matrix_has_the_complex_pair_of_radau_iia():
    """The 2x2 time data the PC diagonalises, derived independently: Lagrange basis on the
    right Radau nodes 1/3, 1 (l_0 = 3/2 (1 - tau), l_1 = (3 tau - 1)/2), weights 3/4, 1/4;
    the conservative time term's derivative A_t[i, k] = d_i1 d_k1 - w_k l_i'(tau_k).
    W^-1 A_t is the inverse of Radau IIA(3)'s Butcher matrix [[5/12, -1/12], [3/4, 1/4]],
    eigenvalues 2 +- i sqrt 2; the PC's real form V R V^-1 reproduces it."""
    from gelfem.fem.dg_time import slab
    from gelfem.fem.slab_kronecker import time_transform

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


@pytest.mark.parametrize("model", ["chemo-electric", "chemo-electro-mechanical"])
def test_kronecker_equals_lu_1d(model):
    """The same slabs and results as LU; Krylov iterations few (the PC's bound [1/2, 1]
    does not depend on dt, and the Newton steps' linear tolerance is 1e-3)."""
    lu = run(scene_dict(model, "lu"))
    kr = run(scene_dict(model, "kronecker"))
    assert kr["steps"] == lu["steps"]
    assert compared(kr) == pytest.approx(compared(lu), rel=REL_1D[model])
    assert 1.0 < kr["linear_iterations_mean"] <= kr["linear_iterations_max"] <= 12


# reached 2.5e-11 and 4.8e-10 (Krylov mean 4.7 and 3.9, max 6; Newton 166 against LU's 161
# and 164 against 151: modified Newton's steps are inexact here)
REL_1D = {"chemo-electric": 2e-10, "chemo-electro-mechanical": 5e-9}


def test_kronecker_equals_lu_2d_same_slabs():
    """The small 2D quarter (Debye-layer cells included) on equal slabs, converged Newton."""
    lu = run(same_slabs(scene_dict("chemo-electric", "lu", end=0.01, geo=GEO_2D)))
    kr = run(same_slabs(scene_dict("chemo-electric", "kronecker", end=0.01, geo=GEO_2D)))
    # reached 2.2e-12 (Krylov mean 3.4, max 6)
    assert compared(kr) == pytest.approx(compared(lu), rel=2e-11)
    assert kr["linear_iterations_max"] <= 12


def test_kronecker_iterations_bounded_under_bulk_refinement():
    """Bulk cells 4e-4, 2e-4, 1e-4 m (Debye-layer cells unchanged): the mean Krylov
    iterations per Newton step stay within 1.5x of each other (measured 4.66 on all three:
    108, 121 and 153 cells)."""
    means = []
    for h in (4e-4, 2e-4, 1e-4):
        s = run(scene_dict("chemo-electric", "kronecker", end=20.0, bulk_size=h))
        means.append(s["linear_iterations_mean"])
    assert max(means) <= 12 and max(means) / min(means) <= 1.5


@pytest.mark.mpi
def test_kronecker_on_two_ranks_equals_serial_lu(tmp_path):
    lu = run(scene_dict("chemo-electric", "lu", end=5.0))
    par = two_ranks(tmp_path, scene_dict("chemo-electric", "kronecker", end=5.0))
    # reached 3.3e-9 (the interface potential: Newton stops a different iterate)
    assert compared(par) == pytest.approx(compared(lu), rel=1e-8)
    assert par["linear_iterations_mean"] > 1.0


@pytest.mark.parametrize(
    "over,key",
    [
        ({"time": {"scheme": "dG2"}}, "numerics.solver"),
        ({"model": "porous-media"}, "numerics.solver"),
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
    assert rc == 2 and key in err and "kronecker" in err, err
