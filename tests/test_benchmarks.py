"""Benchmarks (demos/benchmark_*.py): they print their figures and write CSV files. The DE
throughput script and the scaling script's 1D back-end rows are quick and run always (as
demos); the others are behind the ``benchmark`` marker (pytest --benchmark). No timing is
asserted here."""

import csv
import subprocess
import sys

import pytest

from conftest import ROOT, mpi_env


def _run(script, out, *extra, timeout=3000):
    p = subprocess.run(
        [sys.executable, str(ROOT / "demos" / script), "--quick", "--out", str(out), *extra],
        capture_output=True,
        text=True,
        timeout=timeout,
        env=mpi_env(),
        cwd=ROOT,
    )
    assert p.returncode == 0, p.stdout[-2000:] + p.stderr[-3000:]
    return p.stdout


def lattice_counts(dim: int, particles: int) -> int:
    """Beams of the regular Hrennikoff lattice of n^dim cells with (n + 1)^dim particles:
    2D every square's 4 sides once and both diagonals, 2n(n+1) + 2n^2; 3D every cube's 12
    edges once and both diagonals of every face, 3n(n+1)^2 + 6n^2(n+1)."""
    n = round(particles ** (1 / dim)) - 1
    assert (n + 1) ** dim == particles
    return 2 * n * (n + 1) + 2 * n**2 if dim == 2 else 3 * n * (n + 1) ** 2 + 6 * n**2 * (n + 1)


def test_de_throughput_demo_writes_csv(tmp_path):
    """The throughput rows are of the lattices they name: the beam count of a regular
    Hrennikoff lattice (the DE neighbour list), every kernel on the same lattices, and the
    rate is the beams over the measured time (no timing is asserted)."""
    out = _run("benchmark_de.py", tmp_path)
    rows = list(csv.DictReader(open(tmp_path / "de_throughput.csv")))
    assert {r["dim"] for r in rows} == {"2", "3"} and len(rows) >= 4
    for r in rows:
        assert int(r["beams"]) == lattice_counts(int(r["dim"]), int(r["particles"])), r
        rate = int(r["beams"]) / float(r["force_eval_s"])
        assert float(r["beam_evals_per_s"]) == pytest.approx(rate, rel=1e-12)
    kernels = {r["kernel"] for r in rows}
    lattices = {(r["dim"], r["beams"]) for r in rows}
    assert len(rows) == len(kernels) * len(lattices)
    assert "beam evaluations/s" in out


@pytest.mark.benchmark
def test_de_side_by_side_with_lammps_writes_csv(tmp_path):
    """Short run of the DE benchmark with the LAMMPS comparison (truss mode against harmonic
    bonds); without LAMMPS its columns are empty. The trajectories must agree: the same
    springs, the same step."""
    from gelfem.de import lammps

    out = _run("benchmark_de.py", tmp_path, "--lammps", "--repeat", "2")
    rows = list(csv.DictReader(open(tmp_path / "de_lammps.csv")))
    assert {r["dim"] for r in rows} == {"2", "3"}
    for r in rows:  # the truss of the regular lattice: one spring per beam
        assert int(r["bonds"]) == lattice_counts(int(r["dim"]), int(r["particles"])), r
    if lammps.binary() is None:
        assert all(r["lammps_steps_per_s"] == "" for r in rows) and "LAMMPS is not installed" in out
    else:
        assert all(float(r["ratio_gelfem_over_lammps"]) > 0 for r in rows)
        assert all(float(r["trajectory_difference"]) < 1e-11 for r in rows)


@pytest.mark.benchmark
def test_chemo_electric_benchmark_writes_csv(tmp_path):
    _run("benchmark_chemo_electric.py", tmp_path)
    rows = list(csv.DictReader(open(tmp_path / "chemo_electric_np1.csv")))
    # every scheme reaches time.end within the default cap of 2000 slabs (dG(0) in ~1200 since
    # the cap rose from 400: donnan_err 6e-6, measured 2026-12-25); a row at the cap would not
    # be at the Donnan state
    reached = [r for r in rows if int(r["slabs"]) < 2000]
    assert {r["scheme"] for r in reached} >= {"dG0", "dG1"}
    assert all(float(r["donnan_err"]) < 1e-4 for r in reached)


@pytest.mark.benchmark
def test_scaling_benchmark_rows_agree_across_ranks(tmp_path):
    """The scaling benchmark (--quick: 1D, 1 and 2 ranks, LU and iterative) writes its rows
    and cost model; every row of one scene ends at the same gel-centre Na+ (the solvers and
    the rank counts solve the same problem) and the Krylov counts do not grow with ranks."""
    import json

    _run("benchmark_scaling.py", tmp_path)
    rows = list(csv.DictReader(open(tmp_path / "scaling.csv")))
    assert {(r["solver"], r["ranks"]) for r in rows} == {(s, p) for s in ("lu", "iterative") for p in "12"}
    na = [float(r["gel_center_Na"]) for r in rows]
    assert max(na) == pytest.approx(min(na), rel=1e-9)
    it = {r["ranks"]: float(r["krylov_mean"]) for r in rows if r["solver"] == "iterative"}
    assert it["2"] <= 1.5 * it["1"]
    json.loads((tmp_path / "cost_model.json").read_text())  # written (one size in --quick: no fit)


@pytest.mark.mpi
def test_stagnant_scaling_rows_agree_and_krylov_counts_do_not_grow_with_ranks(tmp_path):
    """--stagnant --quick: the 3D stagnant-bath rung (electroneutral, bath.transport =
    "diffusion", iterative) on a coarse eighth cube, 1 rank twice and 2 ranks: the same
    gel-mean Cl- (the co-ions leaving) and Newton count, and the Krylov count on 2 ranks at
    most 1.5x the serial one (reached 5.3-6 / 4.67 with the overlapping ILU smoothers,
    8.33 / 4.67 = 1.79 with block Jacobi ones)."""
    _run("benchmark_scaling.py", tmp_path, "--stagnant", timeout=600)
    rows = list(csv.DictReader(open(tmp_path / "stagnant.csv")))
    assert [r["ranks"] for r in rows] == ["1", "1", "2"]
    cl = [float(r["gel_mean_Cl"]) for r in rows]
    assert max(cl) == pytest.approx(min(cl), rel=1e-9)
    assert len({r["newton"] for r in rows}) == 1
    it = {r["ranks"]: float(r["krylov_mean"]) for r in rows}
    assert it["2"] <= 1.5 * it["1"], it


def test_scaling_benchmark_backends_solve_the_same_problem(tmp_path):
    """--backends (--quick: 1D, 1 and 2 ranks): every LU back-end row ends at the same
    gel-centre Na+ with the same Newton iterations, and the medians table names them all.
    Not behind the benchmark marker: the 1D rows take seconds."""
    _run("benchmark_scaling.py", tmp_path, "--backends", timeout=600)
    rows = list(csv.DictReader(open(tmp_path / "backends_runs.csv")))
    names = ("mumps", "mumps_root_on_one_rank", "superlu_dist")
    assert {r["series"] for r in rows} == {f"backend {n}" for n in names}
    assert {r["ranks"] for r in rows} == {"1", "2"}
    na = [float(r["gel_center_Na"]) for r in rows]
    assert max(na) == pytest.approx(min(na), rel=1e-14)  # reached 6.7e-16
    assert len({r["newton"] for r in rows}) == 1
    table = list(csv.DictReader(open(tmp_path / "backends.csv")))
    assert tuple(r["backend"] for r in table) == names


def test_solvers_benchmark_quick_rows_agree(tmp_path):
    """demos/benchmark_solvers.py --quick (1D, bulk refined twice, LU / iterative /
    kronecker): every solver ends at the same gel-centre Na+ on each mesh, and the kronecker
    rows report their Krylov counts (LU's are empty)."""
    _run("benchmark_solvers.py", tmp_path)
    rows = list(csv.DictReader(open(tmp_path / "solvers_1ranks.csv")))
    assert {(r["solver"], r["bulk_size"]) for r in rows} == {
        (s, b) for s in ("lu", "iterative", "kronecker") for b in ("0.0004", "0.0002", "0.0001")
    }
    for b in {r["bulk_size"] for r in rows}:
        na = [float(r["gel_center_Na"]) for r in rows if r["bulk_size"] == b]
        assert max(na) == pytest.approx(min(na), rel=1e-9)
    kr = [r for r in rows if r["solver"] == "kronecker"]
    assert all(1.0 < float(r["krylov_mean"]) <= int(r["krylov_max"]) <= 8 for r in kr)
    assert all(r["krylov_mean"] == "" for r in rows if r["solver"] == "lu")


def test_newton_tolerance_series_fewer_iterations_same_answer(tmp_path):
    """demos/benchmark_solvers.py --newton-tolerance --quick (1D half, chemo-electro-mechanical,
    kronecker, to steady state): looser Newton tolerances take fewer Newton iterations on the
    same slabs, and 1e-8 and 1e-6 end where the default 1e-10 does (measured: V/V0 2.0e-11 and
    2.3e-8, gel-centre Na+ 2.3e-11 and 2.7e-8; 1e-4 is 2e-6 off, above the steady state's
    3e-7 distance from the statistical theory)."""
    _run("benchmark_solvers.py", tmp_path, "--newton-tolerance")
    rows = list(csv.DictReader(open(tmp_path / "newton_tolerance_1ranks.csv")))
    assert [float(r["newton_rtol"]) for r in rows] == [1e-10, 1e-8, 1e-6, 1e-4]
    newton = [int(r["newton"]) for r in rows]
    assert all(a > b for a, b in zip(newton, newton[1:]))
    assert len({r["steps"] for r in rows[:3]}) == 1
    bound = {"1e-08": 2e-10, "1e-06": 3e-7}
    for r in rows[1:3]:
        b = bound[r["newton_rtol"]]
        assert float(r["swelling_ratio_change"]) < b and float(r["gel_center_Na_change"]) < b, r
    q, q_stat = float(rows[0]["swelling_ratio"]), float(rows[0]["statistical_swelling_ratio"])
    assert abs(q / q_stat - 1) < 3e-6  # measured 2.6e-7
