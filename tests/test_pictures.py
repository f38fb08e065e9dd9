"""Every matplotlib picture gelfem writes reads: no overlapping text boxes (titles, labels,
tick labels, offset texts, legends, colourbar labels), nothing cut off at the edge, no legend
over the data, no empty axes, no colourbar of equal ticks (tests/picture_checks.py checks
each figure as it is saved). The pictures are drawn from small runs in this process or from
made-up data of the shapes the runs give; what each must say is asserted beside it."""

import csv

import numpy as np
import pytest

from conftest import ROOT
from picture_checks import Recorder
from gelfem import scene as scn

SPECIES = ("Na", "Cl")


@pytest.fixture
def pictures(monkeypatch):
    return Recorder(monkeypatch)


def _clean(rec, *names):
    """``names`` were written, and every picture written reads."""
    assert set(names) <= set(rec.found), f"not written: {set(names) - set(rec.found)}"
    for name, found in rec.found.items():
        assert found == [], f"{name}: " + "; ".join(found)


def test_statistical_curves(tmp_path, pictures):
    from gelfem.theory.statistical import curves

    curves(scn.load(ROOT / "demos" / "statistical.toml"), tmp_path)
    _clean(pictures, "statistical_curves.png")


def _profile(x, gel_half, t, fixed=2.0, deformed=1.0):
    inside = x <= gel_half * deformed
    na = np.where(inside, 2.414, 1.0) + 0.01 * np.sin(x * 1e3)
    cl = np.where(inside, 0.414, 1.0)
    return {
        "t": t,
        "X": x / deformed,
        "x": x,
        "c_A": np.where(inside, fixed / deformed, 0.0),
        "Na": na,
        "Cl": cl,
    }


def _level_runs(tmp_path, deforming=True):
    from gelfem.compare import LevelRun

    half = 0.0025
    bath = np.linspace(0, 0.0075, 60)
    gel = np.linspace(0, half, 30)
    runs = [
        LevelRun(
            "statistical",
            summary={"gel_center": {"Na": 2.1, "Cl": 0.5}, "fixed_charge": 1.6, "swelling_ratio": 1.25},
        ),
        LevelRun(
            "chemo-electric",
            summary={"swelling_ratio": None},
            profiles={"initial": _profile(bath, half, 0.0), "steady": _profile(bath, half, 3000.0)},
        ),
    ]
    if deforming:
        out = tmp_path / "de"
        out.mkdir()
        with open(out / "history.csv", "w", newline="") as fh:
            w = csv.writer(fh)
            w.writerow(["t [s]", "swelling_ratio"])
            for t in (0.0, 0.3, 3, 30, 300, 3000):
                w.writerow([t, 1 + 0.25 * (1 - np.exp(-t / 100))])
        runs.append(
            LevelRun(
                "discrete-element",
                out=out,
                summary={"swelling_ratio": 1.25},
                profiles={
                    "initial": _profile(gel, half, 0.0),
                    "steady": _profile(gel * 1.1, half, 3000.0, deformed=1.1),
                },
            )
        )
    return runs


def test_compare_figures(tmp_path, pictures):
    from gelfem.compare_figures import figure7_png, swelling_png

    runs = _level_runs(tmp_path)
    stat = runs[0].summary
    figure7_png(runs, list(SPECIES), stat, tmp_path / "figure7.png", salts=(2.0, 1.0))
    assert swelling_png(runs, stat, tmp_path / "swelling.png") is not None
    _clean(pictures, "figure7.png", "swelling.png")
    fig = pictures.figures["figure7.png"]
    labels = [ax.get_xlabel() for ax in fig.axes]
    assert "deformed" not in labels[0] and "deformed" not in labels[1] and "deformed" in labels[2]
    assert "2 mM" in fig._suptitle.get_text() and "1 mM" in fig._suptitle.get_text()
    for line in fig.axes[2].lines:  # the statistical values only over the gel
        if line.get_label() == "statistical":
            assert max(line.get_xdata()) <= 2.75 + 1e-9
    sw = pictures.figures["swelling.png"].axes[0]
    assert "t = 0" in " ".join(t.get_text() for t in sw.texts)  # drawn at the left edge
    de = [line for line in sw.lines if line.get_label() == "discrete-element"][0]
    assert len(de.get_xdata()) == 6 and de.get_ydata()[0] == 1.0


def test_compare_swelling_skipped_without_a_deforming_level(tmp_path, pictures):
    from gelfem.compare_figures import swelling_png

    runs = _level_runs(tmp_path, deforming=False)
    assert swelling_png(runs, runs[0].summary, tmp_path / "swelling.png") is None
    assert not (tmp_path / "swelling.png").exists()


def test_bench_pictures(tmp_path, pictures):
    from gelfem.bench.plots import stability_png, work_precision_png
    from gelfem.bench.work_precision import Row

    rows = []
    for method in ("monolithic, log", "staggered, log", "monolithic, concentration"):
        for f in (1e-2, 1e-1, 0.5, 1.0, 2.0, 10.0, 1e2, 1e3, 1e4, 1e5, 1e6):
            for h in (0.1, 0.25, 0.5, 1.0, 2.0, 4.0, 10.0):
                out = "converged" if f < 10 or "mono" in method else "diverged"
                rows.append(
                    {
                        "method": method,
                        "dt_over_tau": f,
                        "h_over_debye": h,
                        "outcome": out,
                        "error": 1e-3,
                        "axes": "dt/tau, h_min/Debye",
                    }
                )
    stability_png(rows, tmp_path / "stability.png")
    wp = [Row("dG1", f"tol {t:g}", 1.0 / t**0.3, t, "gel_center_cation", "dG2") for t in (1e-1, 1e-2, 1e-3)]
    work_precision_png(wp, tmp_path / "work_precision.png")
    _clean(pictures, "stability.png", "work_precision.png")
    fig = pictures.figures["stability.png"]
    assert "tau" in fig._suptitle.get_text() and "lambda_D^2" in fig._suptitle.get_text()
    assert all(ax.get_xscale() == "log" for ax in fig.axes if ax.get_visible() and ax.axison)


def test_fem_profiles_figure7(tmp_path, pictures):
    from gelfem.fem.output.profiles import figure7_png

    snaps = []
    for t, stretch in ((0.0, 1.0), (30.0, 1.05), (3000.0, 1.1)):
        X = np.linspace(0, 0.0075, 50)
        x = np.where(X <= 0.0025, X * stretch, X + 0.0025 * (stretch - 1))
        arr = np.column_stack(
            [
                X,
                x,
                np.where(X <= 0.0025, 2 / stretch, 0.0),
                np.where(X <= 0.0025, 2.4, 1.0),
                np.where(X <= 0.0025, 0.4, 1.0),
            ]
        )
        snaps.append((t, arr))
    figure7_png(
        snaps,
        [0, 1, 2],
        list(SPECIES),
        0.0025,
        {"Na": 3.2, "Cl": 1.2, "fixed": 2.0},
        tmp_path / "figure7.png",
    )
    _clean(pictures, "figure7.png")


@pytest.mark.parametrize("dim", [1, 2])
def test_fields_png_uniform_and_varying(tmp_path, pictures, dim):
    """Uniform fields drawn flat with the value in the title (no '1e-12+2.414' offset), a
    varying one with its colourbar/axis; titles clear of the figure title."""
    from gelfem.fem.output.pictures import fields_png

    n = 40
    if dim == 1:
        x = np.column_stack([np.linspace(0, 0.0075, n), np.zeros(n), np.zeros(n)])
    else:
        g = np.linspace(0, 0.0075, 8)
        X, Y = np.meshgrid(g, g)
        x = np.column_stack([X.ravel(), Y.ravel(), np.zeros(X.size)])
    v = np.column_stack(
        [2.414213562 + 1e-12 * np.arange(len(x)) % 3, 0.41421356 + 0 * x[:, 0], -22.25 * (x[:, 0] < 0.0025)]
    )
    names = ["c Na [mM]", "c Cl [mM]", "psi [mV]"]
    fields_png(
        x,
        v,
        names,
        dim,
        "chemo-electro-mechanical: final state (reference configuration, dG1)",
        tmp_path / "fields.png",
        0.0025,
        1e-8,
    )
    _clean(pictures, "fields.png")
    fig = pictures.figures["fields.png"]
    titles = [ax.get_title() for ax in fig.axes if ax.get_title()]
    assert titles[0] == "c Na [mM] = 2.41421 everywhere" and titles[1].startswith("c Cl [mM] = 0.414214")
    assert titles[2] == "psi [mV]"


def test_view_line_plot(tmp_path, pictures):
    """gelfem view of a 1D run: a line plot with x in mm and the field on the y axis."""
    from types import SimpleNamespace

    from gelfem.view import _line_plot

    x = np.linspace(0, 0.0075, 50)
    grid = SimpleNamespace(
        points=np.column_stack([x, 0 * x, 0 * x]), point_data={"psi [V]": -0.022 * (x < 0.0025)}
    )
    _line_plot(grid, "psi [V]", "fd1: psi [V], t = 1 s", tmp_path / "v.png")
    flat = SimpleNamespace(points=grid.points, point_data={"c_Cl [mol/m^3]": 0 * x + 0.41421356237})
    _line_plot(
        flat, "c_Cl [mol/m^3]", "fd1: c_Cl [mol/m^3] = 0.414214 everywhere, t = 1 s", tmp_path / "flat.png"
    )
    _clean(pictures, "v.png", "flat.png")
    ax = pictures.figures["v.png"].axes[0]
    assert ax.get_xlabel() == "x [mm]" and ax.get_ylabel() == "psi [V]"


def _run(tmp_path, d):
    import gelfem

    gelfem.run(scn.parse(d), tmp_path)


FE_1D = {
    "geometry": {
        "dim": 1,
        "bath": [0.015],
        "gel": [0.005],
        "symmetry": "half",
        "growth": 1.3,
        "bulk_size": 2.5e-4,
    },
    "time": {"end": 1.0},
    "output": {"xdmf": False},
}


@pytest.mark.parametrize("model", ["chemo-electric", "chemo-electro-mechanical", "electroneutral"])
def test_run_pictures_1d(tmp_path, pictures, model):
    _run(tmp_path, dict(FE_1D, model=model))
    _clean(pictures, "fields.png", "history.png")
    title = pictures.figures["fields.png"]._suptitle.get_text()
    assert ("reference configuration" in title) == (model == "chemo-electro-mechanical")


def test_gel_only_2d_pictures(tmp_path, pictures):
    """The electroneutral demo's gel at its end: uniform fields (Donnan values everywhere)."""
    d = scn.load(ROOT / "demos" / "electroneutral.toml")
    import gelfem

    gelfem.run(d.with_(output={"every": 0}), tmp_path)
    _clean(pictures, "fields.png", "history.png")
    titles = [ax.get_title() for ax in pictures.figures["fields.png"].axes if ax.get_title()]
    assert titles[1].startswith("c Cl [mM] = 0.414214 everywhere")


def test_de_pictures(tmp_path, pictures):
    """particles.png, outline.png and swelling.png of a small DE run; the swelling starts at
    t = 0 (marked), not at the first step's time."""
    _run(
        tmp_path,
        {
            "model": "discrete-element",
            "geometry": {"dim": 2, "mesh": str(ROOT / "meshes" / "fiber_quarter.msh"), "symmetry": "quarter"},
            "time": {"end": 1000.0},
            "discrete": {"chem_steps": 12},
        },
    )
    _clean(pictures, "particles.png", "outline.png", "swelling.png")
    ax = pictures.figures["swelling.png"].axes[0]
    assert "t = 0" in " ".join(t.get_text() for t in ax.texts)
