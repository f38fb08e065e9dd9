"""Time control that fits the scene (issue 37 item 1): ``time.end = "steady"``, a default
longest slab that scales with the end, a slab guard no plain scene reaches, and `gelfem check`
saying how many slabs a run takes."""

import json

import pytest

import closed_forms as ref
from conftest import run_cli, scene_toml
from gelfem import scene as scn

CACL2 = [
    {"name": "Ca", "z": 2, "D": 7.9e-8},
    {"name": "Cl", "z": -1, "D": 1.015e-7},
]


def write(tmp_path, d, name="scene.toml"):
    path = tmp_path / name
    path.write_text(scene_toml(d))
    return path


def test_steady_is_parsed_as_the_cap_with_the_flag():
    s = scn.parse({"model": "electroneutral", "time": {"end": "steady"}})
    assert (s.time.end, s.time.steady) == (scn.STEADY_LIMIT, True)
    s2 = scn.parse({"model": "electroneutral", "time": {"end": "steady", "steady_limit": 5e4}})
    assert (s2.time.end, s2.time.steady) == (5e4, True)
    assert scn.override(s, {"time.end": 10.0}).time.steady is False  # a number is a time
    assert scn.override(scn.parse({"model": "electroneutral"}), {"time.end": "steady"}).time.steady
    # the longest slab: 100 s, or a tenth of a longer run; a given dt_max stays
    assert scn.parse({"model": "electroneutral"}).time.longest == 100.0
    assert scn.parse({"model": "electroneutral", "time": {"end": 1e6}}).time.longest == 1e5
    assert scn.parse({"model": "electroneutral", "time": {"end": 1e3, "dt_max": 7.0}}).time.longest == 7.0


def test_steady_run_stops_at_the_donnan_state(tmp_path):
    """The 1D gel-only level until steady: exit 0, status complete, the reason said, long
    before the cap, and the gel centre at the closed-form Donnan state of the new bath
    (reached 1.4e-5 with the default steady_tolerance 1e-3)."""
    path = write(tmp_path, {"model": "electroneutral", "geometry": {"dim": 1}, "time": {"end": "steady"}})
    r = run_cli(["run", path, "--out", tmp_path / "out"])
    assert r.returncode == 0, r.stderr
    assert "steady state at t =" in r.stdout
    s = json.loads((tmp_path / "out" / "summary.json").read_text())
    assert s["status"] == "complete" and s["steady_state"].startswith("steady state")
    assert 10.0 < s["final_time"] < 1e4  # (the cap is 1e7 s)
    d = ref.donnan_1to1(1.0, 2.0)
    assert s["gel_center"]["Na"] == pytest.approx(d["c_plus"], rel=1e-4)
    assert s["gel_center"]["Cl"] == pytest.approx(d["c_minus"], rel=1e-4)


def test_a_run_that_is_not_steady_by_its_cap_says_so(tmp_path):
    path = write(
        tmp_path,
        {"model": "electroneutral", "geometry": {"dim": 1}, "time": {"end": "steady", "steady_limit": 2.0}},
    )
    r = run_cli(["run", path, "--out", tmp_path / "out"])
    assert r.returncode == 0, r.stderr
    assert "no steady state by t = 2 s" in r.stderr
    assert json.loads((tmp_path / "out" / "summary.json").read_text())["final_time"] == pytest.approx(2.0)


@pytest.mark.parametrize(
    "scene",
    [
        {"model": "chemo-electric", "geometry": {"dim": 1}},
        {"model": "chemo-electro-mechanical", "geometry": {"dim": 1}, "species": CACL2},
    ],
    ids=["chemo-electric", "chemo-electro-mechanical-CaCl2"],
)
def test_a_scene_with_only_its_end_runs_to_the_end(tmp_path, scene):
    """A user's scene with only time.end = 1e5 s (refused at start before: 1016 slabs at
    dt_max = 100 s > max_slabs = 400): check says the slabs, the run reaches the end."""
    path = write(tmp_path, {**scene, "time": {"end": 1e5}, "output": {"png": False}})
    c = run_cli(["check", path])
    assert c.returncode == 0, c.stderr
    assert "up to 10000 s until t = 100000 s: at least" in c.stdout
    r = run_cli(["run", path, "--out", tmp_path / "out"])
    assert r.returncode == 0, r.stderr
    s = json.loads((tmp_path / "out" / "summary.json").read_text())
    assert s["status"] == "complete" and s["final_time"] == pytest.approx(1e5)
    assert s["steps"] < 400  # far from the guard (time.max_slabs = 2000)


def test_the_discrete_elements_refuse_steady(tmp_path):
    path = write(tmp_path, {"model": "discrete-element", "time": {"end": "steady"}})
    r = run_cli(["check", path])
    assert r.returncode == 2
    assert 'time.end: "steady" is for the finite element levels' in r.stderr


@pytest.mark.mpi
def test_steady_stop_is_the_same_on_two_ranks(tmp_path):
    """Every rank decides the steady state from the same history rows: one rank and two stop
    after the same slab with the same gel centre (1e-8)."""
    from conftest import run_mpi

    path = write(tmp_path, {"model": "electroneutral", "geometry": {"dim": 1}, "time": {"end": "steady"}})
    r = run_cli(["run", path, "--out", tmp_path / "ser"])
    assert r.returncode == 0, r.stderr
    run_mpi(["-m", "gelfem.cli", "run", path, "--out", tmp_path / "par"])
    a, b = (json.loads((tmp_path / k / "summary.json").read_text()) for k in ("ser", "par"))
    assert a["steps"] == b["steps"] and a["final_time"] == pytest.approx(b["final_time"], rel=1e-12)
    for k in ("Na", "Cl"):
        assert a["gel_center"][k] == pytest.approx(b["gel_center"][k], rel=1e-8)
