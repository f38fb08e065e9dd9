"""Slab control of the space-time stepping: the predictor (the last slab's polynomial
continued, Newton's first guess) and the ladder of slab lengths dt_initial * time.dt_ratio^k.
The references are written here: Radau nodes and Lagrange polynomials by hand, the ladder by
its definition, and the paper's 1D Darcy-swelling gel against a tightly converged run."""

import math

import numpy as np
import pytest
from scipy.interpolate import PchipInterpolator

from conftest import run_cli, scene_toml
from gelfem import scene as scn
from gelfem.fem.stepping.dg_time import extrapolation, next_length, slab
from test_solvent import run_scene, scene_dict

RADAU = {0: [1.0], 1: [1.0 / 3.0, 1.0], 2: [(4 - math.sqrt(6)) / 10, (4 + math.sqrt(6)) / 10, 1.0]}


@pytest.mark.parametrize("q", [0, 1, 2])
@pytest.mark.parametrize("ratio", [0.25, 1.0, 2.0, 4.0])
def test_predictor_continues_a_polynomial_of_the_slab_degree_exactly(q, ratio):
    """A degree-q polynomial in time, sampled at the last slab's Radau nodes, continued to the
    next slab's nodes (length ratio times the last): its own values there."""
    rng = np.random.default_rng(q)
    coef = rng.normal(size=q + 1)
    t0, dt = 3.0, 0.7  # the last slab (t0, t0 + dt]; the next (t0 + dt, t0 + dt + ratio dt]
    old = np.array([np.polyval(coef, t0 + tau * dt) for tau in RADAU[q]])
    want = np.array([np.polyval(coef, t0 + dt + tau * ratio * dt) for tau in RADAU[q]])
    assert extrapolation(slab(q), ratio) @ old == pytest.approx(want, rel=1e-11, abs=1e-11)


@pytest.mark.parametrize("factor", [2, 3, 4, 8])
def test_next_length_is_on_the_ladder_and_grows_at_most_by_the_factor(factor):
    rng = np.random.default_rng(factor)
    dt0, dt_max, tol = 1e-3, 50.0, 1e-2
    for _ in range(2000):
        step = dt0 * factor ** rng.integers(0, 12) * rng.choice([1.0, 0.5])
        jump = tol * 10 ** rng.uniform(-6, 2)
        order = int(rng.integers(1, 4))
        dt = next_length(step, jump, tol, order, dt0, dt_max, factor)
        ideal = step * (tol / jump) ** (1 / order)
        assert dt <= min(max(ideal, dt0), factor * step, dt_max) * (1 + 1e-12)
        if dt < dt_max:
            k = math.log(dt / dt0) / math.log(factor)
            assert abs(k - round(k)) < 1e-9  # dt0 factor^k
            # and the largest such length: one rung up is too long
            assert dt * factor > min(ideal, factor * step, dt_max) * (1 - 1e-12) or dt == dt0


def test_factor_two_is_the_former_doubling_rule():
    """time.dt_ratio = 2 (the default) keeps the former rule: min(ideal, 2 step, dt_max)
    rounded down to dt0 2^k."""
    rng = np.random.default_rng(0)
    for _ in range(2000):
        step, jump = 1e-3 * 2.0 ** rng.integers(0, 30), 10 ** rng.uniform(-12, 0)
        ideal = min(step * (1e-2 / jump) ** 0.5, 2 * step, 1e5)
        k = math.floor(math.log2(max(ideal, 1e-3) / 1e-3) + 1e-9)
        assert next_length(step, jump, 1e-2, 2, 1e-3, 1e5, 2) == min(1e-3 * 2.0**k, 1e5)


@pytest.mark.parametrize("factor", [2, 4, 8])
@pytest.mark.parametrize("end", [0.05, 3000.0, 1e6])
def test_minimum_slabs_is_the_fastest_ramp(factor, end):
    """The fewest slabs (time.max_slabs is checked against it): growth by the factor every
    slab, clipped at dt_max and at the end, counted here slab by slab."""
    tm = {"end": end, "dt_initial": 1e-3, "dt_max": 2e5, "dt_ratio": factor}
    t = scn.parse({"model": "chemo-electric", "time": tm}).time
    n, now, dt = 0, 0.0, 1e-3
    while now < end * (1 - 1e-12):
        now += min(dt, end - now)
        dt = min(dt * factor, 2e5)
        n += 1
    assert scn.minimum_slabs(t) == n


@pytest.mark.parametrize("value", [1, 17, 2.5, True])
def test_bad_dt_ratio_is_exit_2_naming_the_key(tmp_path, value):
    f = tmp_path / "s.toml"
    f.write_text(scene_toml({"model": "chemo-electric", "time": {"dt_ratio": value}}))
    p = run_cli(["check", f])
    assert p.returncode == 2
    assert p.stderr.count("\n") == 1 and "time.dt_ratio" in p.stderr


def _history_error(rows, ref, col):
    """Largest gap of a history from the reference's (monotone cubic in log t), as a
    fraction of the reference's total change."""
    t, r = ref["t_s"], ref[col]
    f = PchipInterpolator(np.log(t[1:]), r[1:])
    late = rows["t_s"] > t[1]
    return np.abs(rows[col][late] - f(np.log(rows["t_s"][late]))).max() / abs(r[-1] - r[1])


@pytest.fixture(scope="module")
def darcy_runs(tmp_path_factory):
    """The paper's 1D Darcy-swelling gel (k = 1e-14, to 1e6 s), dG(1) tolerance 1e-2: factor 2
    with and without the predictor, factor 4; and a reference: dG(2) at tolerance 1e-4."""
    d = tmp_path_factory.mktemp("slabs")
    runs = {
        "f2": {},
        "f2_no_predictor": {"numerics": {"predictor": False}},
        "f4": {"time": {"dt_ratio": 4}},
        "ref": {"time": {"scheme": "dG2", "tolerance": 1e-4, "max_slabs": 1000}},
    }
    out = {}
    for name, over in runs.items():
        over = {"output": {"checkpoint_every": 0}, **over}
        over["time"] = {"tolerance": 1e-2, **over.get("time", {})}
        out[name] = run_scene(d, scene_dict(**over), name)
    return out


def test_predictor_changes_newtons_path_not_its_answer(darcy_runs):
    (s_on, on), (s_off, off) = darcy_runs["f2"], darcy_runs["f2_no_predictor"]
    # measured: 320 against 389 Newton iterations (18 % fewer), same slabs
    assert s_on["newton_iterations"] < 0.9 * s_off["newton_iterations"]
    assert s_on["steps"] == s_off["steps"]
    assert on["t_s"] == pytest.approx(off["t_s"], rel=1e-12)
    # the same slab solutions up to Newton's tolerance: measured 1.6e-9 of the change
    for col in ("swelling_ratio", "gel_centre_Cl_molm3"):
        assert _history_error(on, off, col) < 2e-8


def test_factor_four_takes_fewer_factorisations_at_the_same_accuracy(darcy_runs):
    (s2, h2), (s4, h4), (_, ref) = darcy_runs["f2"], darcy_runs["f4"], darcy_runs["ref"]
    rungs = np.log(h4["dt_s"][1:-1] / 1e-3) / np.log(2)  # the last slab is clipped at the end
    assert np.allclose(rungs, np.round(rungs), atol=1e-9)  # 4^k, or its half after a large jump
    # measured: 19 against 33 factorisations, 86 against 65 slabs
    assert s4["linear_solves"] < 0.7 * s2["linear_solves"]
    for col in ("swelling_ratio", "gel_centre_Cl_molm3"):
        e2, e4 = _history_error(h2, ref, col), _history_error(h4, ref, col)
        # measured against the reference: V/V0 1.7e-4 (factor 2) and 2.3e-4 (factor 4) of its
        # change, centre Cl 2.5e-4 and 2.5e-4: the same tolerance, the same accuracy
        assert e4 < 2 * e2 and e4 < 2.5e-3, (col, e2, e4)
    assert s4["swelling_ratio"] == pytest.approx(s4["statistical"]["swelling_ratio"], rel=3e-6)


@pytest.mark.parametrize("model", ["chemo-electric", "electroneutral"])
def test_history_jacobians_are_each_slabs_factorisations(tmp_path, monkeypatch, model):
    """history.csv's ``jacobians``: per slab, the LU factorisations PETSc counted
    (MatLUFactorNum events between one history row and the next, read here from PETSc's log
    around both runners' row writers); every new slab length has one; they add up to the
    summary's ``linear_solves``."""
    import csv

    from petsc4py import PETSc

    from gelfem import levels
    from gelfem.fem.output import files as output

    PETSc.Log.begin()
    event = PETSc.Log.Event("MatLUFactorNum")
    counts = []
    for cls in (output.HistoryFile,):
        original = cls.add

        def add(self, row, _original=original):
            counts.append(event.getPerfInfo()["count"])
            _original(self, row)

        monkeypatch.setattr(cls, "add", add)
    geo = {"dim": 1, "bath": [0.015], "gel": [0.005], "symmetry": "half", "growth": 1.3, "bulk_size": 5e-4}
    scene = scn.parse(
        {
            "model": model,
            "geometry": geo,
            "time": {"end": 20.0, "scheme": "dG1", "tolerance": 1e-2},
            "output": {"xdmf": False, "png": False},
        }
    )
    # the level's runner itself: no Workspace keeping solvers (and their PETSc options)
    s = levels.get(model).load_runner()(scene, tmp_path / "o")
    with open(tmp_path / "o" / "history.csv") as fh:
        rows = list(csv.DictReader(fh))
    jac = [int(r["jacobians"]) for r in rows]
    dt = [float(r["dt [s]"]) for r in rows]
    assert len(rows) == s["steps"] + 1 == len(counts)  # t = 0, then one row per slab
    assert jac[0] == 0 and jac[1:] == list(np.diff(counts))
    assert sum(jac) == s["linear_solves"] and s["linear_solves"] < s["newton_iterations"]
    assert all(jac[k] >= 1 for k in range(1, len(rows)) if k == 1 or dt[k] != dt[k - 1])
    assert 0 in jac[1:]  # and equal slabs keep the factors (modified Newton)
