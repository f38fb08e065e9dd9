"""gelfem bench (issue 13): the claims about the methods, asserted from the CSV files the bench
writes for the quick 1D scene (demos/bench_1d.toml), not typed in."""

import csv
import math

import numpy as np
import pytest

from conftest import ROOT

METHODS = ("dG0", "dG1", "dG2", "log variable", "concentration variable")


@pytest.fixture(scope="module")
def bench_out(tmp_path_factory):
    from gelfem.bench import bench
    from gelfem.bench.stability import Grid
    from gelfem.scene import load

    out = tmp_path_factory.mktemp("bench")
    grid = Grid(
        dt_over_tau=(0.1, 0.5, 10.0, 1e3, 1e6),
        h_over_debye=(0.25, 4.0),
        de_dt_over_critical=(0.5, 0.9, 1.1, 2.0),
        de_damping=(0.9,),
    )
    bench(
        load(ROOT / "demos" / "bench_1d.toml"),
        out,
        quick=True,
        stability=True,
        log=lambda *a: None,
        only=METHODS,
        grid=grid,
    )
    return out


def _read(path):
    with open(path, newline="") as fh:
        rows = list(csv.DictReader(fh))
    for r in rows:
        for k, v in r.items():
            try:
                r[k] = float(v)
            except ValueError:
                pass
    return rows


@pytest.fixture(scope="module")
def wp(bench_out):
    return _read(bench_out / "work_precision.csv")


@pytest.fixture(scope="module")
def stab(bench_out):
    return _read(bench_out / "stability.csv")


def _points(rows, method, kind):
    return [r for r in rows if r["method"] == method and r["error_kind"] == kind]


def _time_to(rows, method, kind, target):
    """Wall time at which the error reaches target (log-log between neighbours in time)."""
    pts = sorted((r["wall_time"], r["error"]) for r in _points(rows, method, kind))
    for k, (w, e) in enumerate(pts):
        if e <= target:
            if k == 0:
                return w
            w0, e0 = pts[k - 1]
            f = math.log(target / e0) / math.log(e / e0)
            return w0 * (w / w0) ** f
    return math.inf


def test_files_and_columns(bench_out, wp, stab):
    with open(bench_out / "work_precision.csv") as fh:
        head = fh.readline().strip().split(",")
    assert head[:6] == ["method", "setting", "wall_time", "error", "error_kind", "reference"]
    with open(bench_out / "stability.csv") as fh:
        head = fh.readline().strip().split(",")
    assert head[:5] == ["method", "dt_over_tau", "h_over_debye", "outcome", "error"]
    for png in ("work_precision.png", "stability.png"):
        assert (bench_out / png).stat().st_size > 20000
    assert {r["method"] for r in wp} == set(METHODS)
    for m in ("dG0", "dG1", "dG2"):
        pts = _points(wp, m, "cation_trajectory")
        assert len(pts) >= 4 and all(r["error"] > 0 and r["wall_time"] > 0 for r in pts)
        # the reference is tighter than every point
        tight = float(pts[0]["reference"].split()[2].rstrip(","))
        assert tight < min(float(r["setting"].split()[1]) for r in pts)
    hs = [float(r["setting"].split()[1]) for r in _points(wp, "log variable", "cation_final")]
    assert min(hs) == 0.25 and max(hs) == 4.0
    assert "h/Debye 0.1" in _points(wp, "log variable", "cation_final")[0]["reference"]


@pytest.mark.parametrize("kind", ["cation_trajectory", "cation_final"])
def test_dg1_reaches_1e3_faster_than_dg0(wp, kind):
    """Measured (unloaded machine): dG1 at 0.15 s (its loosest tolerance), dG0 ~0.25 s."""
    t1, t0 = _time_to(wp, "dG1", kind, 1e-3), _time_to(wp, "dG0", kind, 1e-3)
    assert t1 < math.inf
    if t0 == math.inf:  # dG0 never got there: it must have spent longer trying
        t0 = max(r["wall_time"] for r in _points(wp, "dG0", kind))
    assert t1 < t0, (t1, t0)


def test_dg2_error_falls_faster_than_dg1(wp):
    """Work-precision slopes against the work (slabs) as the tolerance tightens: fitted
    exponents of the trajectory error, measured -2.78 (dG1) and -3.70 (dG2); against the
    tolerance itself dG2's error falls more slowly (exponents 1.01 and 0.71: it is 20x smaller
    at the loosest)."""
    slopes = {}
    for m in ("dG1", "dG2"):
        pts = _points(wp, m, "cation_trajectory")
        slopes[m] = np.polyfit(np.log([r["steps"] for r in pts]), np.log([r["error"] for r in pts]), 1)[0]
    assert slopes["dG1"] < -2.0, slopes
    assert slopes["dG2"] < slopes["dG1"] - 0.3, slopes


def test_concentration_variable_wrong_on_coarse_meshes_log_not(wp):
    """Donnan potential at the end: measured 3e-4 (h/Debye 0.25) to 9.5e-3 (4) with the
    concentration variable, <= 1e-6 with the log variable on every mesh."""
    kind = "donnan_potential_final"
    log = {r["setting"]: r["error"] for r in _points(wp, "log variable", kind)}
    conc = {r["setting"]: r["error"] for r in _points(wp, "concentration variable", kind)}
    assert set(log) == set(conc)
    assert max(log.values()) < 1e-5
    h = {s: float(s.split()[1]) for s in conc}
    coarse = [s for s in conc if h[s] > 1]
    assert coarse
    for s in coarse:
        assert conc[s] > 2e-3 and conc[s] > 100 * log[s], (s, conc[s], log[s])
    rate = np.polyfit(np.log([h[s] for s in conc]), np.log([conc[s] for s in conc]), 1)[0]
    assert rate > 0.8, rate  # measured 1.25: grows with the cell size


def _field(stab, prefix):
    return [r for r in stab if r["method"].startswith(prefix)]


def test_staggered_diverges_above_charge_relaxation_time(stab):
    """From 10 tau on the staggered scheme never gives a right answer; with the log variable
    it diverges on every mesh (with the concentration variable the space charge sometimes
    stays bounded within the 10 steps: "wrong", measured on the full grid at h/Debye >= 0.5)."""
    rows = _field(stab, "staggered")
    assert rows
    for r in rows:
        if r["dt_over_tau"] >= 10:
            assert r["outcome"] != "converged", r
            if r["method"].endswith("log"):
                assert r["outcome"] == "diverged", r
        if r["dt_over_tau"] <= 0.5:
            assert r["outcome"] != "diverged", r


def test_monolithic_converges_on_the_whole_grid(stab):
    rows = _field(stab, "monolithic")
    assert len(rows) == 2 * 2 * 5
    assert all(r["outcome"] != "diverged" for r in rows)
    # past the double layer's relaxation the log variable is right on every mesh
    assert all(
        r["outcome"] == "converged" for r in rows if r["method"].endswith("log") and r["dt_over_tau"] >= 10
    )


def test_de_refused_above_critical_step(stab):
    guarded = _field(stab, "DE, gelfem")
    free = _field(stab, "DE, unguarded")
    assert guarded and free
    for r in guarded:
        assert (r["outcome"] == "refused") == (r["dt_over_tau"] > 1), r
        if r["dt_over_tau"] <= 1:
            # measured 1.5e-4: the one-pass staggered lag of the geometry behind the
            # chemistry over the map's 10 chemical steps (any-salt DE chemistry)
            assert r["outcome"] == "converged" and r["error"] < 1e-3, r
    # what the refusal prevents: velocity Verlet blows up at twice the critical step (at this
    # damping; twice the critical damping of the lowest mode survives it, full grid)
    assert all(r["outcome"] == "diverged" for r in free if r["dt_over_tau"] >= 2)


def test_levels_enter_when_the_scene_accepts_them():
    """The electroneutral and porous-media entries run exactly when gelfem.scene knows the
    model, and are skipped with a reason otherwise."""
    from gelfem import levels as levels_
    from gelfem import scene as scn
    from gelfem.bench import methods as mt

    s = scn.load(ROOT / "demos" / "bench_1d.toml")
    levels = [m for m in mt.methods(s, mt.plan(True)) if m.name in ("electroneutral", "porous-media")]
    assert len(levels) == 2
    for m in levels:
        reason = mt.skip_reason(m, s)
        assert (reason is None) == (m.model in levels_.names())
        if reason:
            assert m.model in reason and "not accepted" in reason


def test_cli_bench_bad_input(tmp_path):
    from conftest import run_cli

    p = run_cli(["bench", tmp_path / "missing.toml", "--out", tmp_path / "o", "--quick"])
    assert p.returncode == 2 and "scene file" in p.stderr and "Traceback" not in p.stderr
    p = run_cli(["bench", "--help"])
    assert p.returncode == 0 and "--stability" in p.stdout and "--quick" in p.stdout


def test_pictures_without_curves_draw_without_warnings(tmp_path, caplog):
    """A kind whose every run failed, a compare without a deforming level: the pictures are
    written without matplotlib's "No artists with labels" warning (found by fuzzing)."""
    import warnings

    from gelfem.bench.plots import work_precision_png
    from gelfem.bench.work_precision import Row
    from gelfem.compare_figures import swelling_png

    rows = [Row("dG1", "tol 1e-2", None, None, "gel_center_cation", "dG2", note="failed")]
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        work_precision_png(rows, tmp_path / "wp.png")
        assert swelling_png([], None, tmp_path / "sw.png") is None  # nothing to show: no file
    assert not [r for r in caplog.records if "No artists" in r.getMessage()]  # matplotlib logs it
    assert (tmp_path / "wp.png").stat().st_size > 0 and not (tmp_path / "sw.png").exists()
