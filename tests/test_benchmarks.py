"""Benchmarks (demos/benchmark_*.py): they print their figures and write CSV files. The DE
throughput script is quick and runs always (as a demo); the chemo-electric one is behind the
``benchmark`` marker (pytest --benchmark). No timing is asserted here."""
import csv
import subprocess
import sys

import pytest

from conftest import ROOT, mpi_env


def _run(script, out, *extra, timeout=3000):
    p = subprocess.run([sys.executable, str(ROOT / "demos" / script), "--quick", "--out", str(out), *extra],
                       capture_output=True, text=True, timeout=timeout, env=mpi_env(), cwd=ROOT)
    assert p.returncode == 0, p.stdout[-2000:] + p.stderr[-3000:]
    return p.stdout


def test_de_throughput_demo_writes_csv(tmp_path):
    out = _run("benchmark_de.py", tmp_path)
    rows = list(csv.DictReader(open(tmp_path / "de_throughput.csv")))
    assert len(rows) >= 4 and all(float(r["beam_evals_per_s"]) > 0 for r in rows)
    assert "beam evaluations/s" in out


@pytest.mark.benchmark
def test_chemo_electric_benchmark_writes_csv(tmp_path):
    _run("benchmark_chemo_electric.py", tmp_path)
    rows = list(csv.DictReader(open(tmp_path / "chemo_electric_np1.csv")))
    assert rows and all(float(r["donnan_err"]) < 1e-4 for r in rows)
