"""Python API: overrides checked like the file, no files without ``out``, reuse of the mesh
and compiled forms across calls (same numbers), a salt sweep against Donnan, the staggered
coupling run through the registry."""

import pytest

import gelfem
from conftest import ROOT
from gelfem import api
from gelfem import scene as scn
from gelfem.errors import RunFailure
from gelfem.theory import donnan_state

SCENE = ROOT / "demos" / "fixed_domain_1d.toml"
COARSE = {"geometry.growth": 1.3, "geometry.bulk_size": 2.5e-4, "output.png": False}


def test_overrides_are_checked_like_the_file():
    s = api.scene_of(SCENE, {"bath.salt": 0.5, "output.png": False, "time.scheme": "dG0"})
    assert s.bath.salt == 0.5 and not s.output.png and s.time.scheme == "dG0"
    assert s.bath.salt_initial == 2.0  # the rest from the file
    for bad, key in (
        ({"bath.salt": -1.0}, "bath.salt"),
        ({"bath.salty": 1.0}, "bath.salty"),
        ({"time.end": "long"}, "time.end"),
        ({"nope.x": 1}, "nope.x"),
        ({"model": "gel-goo"}, "model"),
    ):
        with pytest.raises(scn.SceneError, match=key):
            api.scene_of(SCENE, bad)


def test_no_files_without_out(tmp_path, monkeypatch):
    monkeypatch.chdir(tmp_path)
    s = gelfem.run(SCENE, overrides={**COARSE, "time.end": 1.0})
    assert s["steps"] > 0 and list(tmp_path.iterdir()) == []


def test_sweep_reuses_mesh_and_forms_and_reaches_donnan(tmp_path, monkeypatch):
    from gelfem.fem import workspace as runner

    over = {**COARSE, "time.end": 3000.0, "time.tolerance": 1e-2}
    first = gelfem.run(SCENE, overrides={**over, "bath.salt": 1.0})
    ws = api._workspace()
    n_mesh, n_prob = len(ws.meshes), len(ws.problems)
    built = []
    load_mesh = runner.load_mesh
    monkeypatch.setattr(runner, "load_mesh", lambda *a: built.append(a) or load_mesh(*a))
    again = gelfem.run(SCENE, overrides={**over, "bath.salt": 1.0})
    assert built == []  # the mesh is not read or built again
    assert len(ws.meshes) == n_mesh and len(ws.problems) == n_prob  # nothing rebuilt
    for k in ("Na", "Cl"):
        assert again["gel_center"][k] == pytest.approx(first["gel_center"][k], rel=1e-12)
    assert again["steps"] == first["steps"]
    for salt in (0.5, 1.5):  # (above salt_initial the Debye length, so the mesh, changes)
        s = gelfem.run(SCENE, tmp_path / f"s{salt}", overrides={**over, "bath.salt": salt})
        ref = donnan_state((1, -1), (salt, salt), 2.0).c_gel
        assert [s["gel_center"]["Na"], s["gel_center"]["Cl"]] == pytest.approx(ref, rel=1e-5)
        assert (tmp_path / f"s{salt}" / "summary.json").is_file()
    assert len(ws.problems) == n_prob and built == []


def _charge_relaxation_time():
    from gelfem.geometry.box import smallest_debye

    s = api.scene_of(SCENE, COARSE)
    return smallest_debye(s) ** 2 / 1e-7


@pytest.mark.parametrize("factor,stable", [(0.5, True), (1e3, False)])
def test_staggered_coupling_runs_through_the_registry(factor, stable):
    """numerics.coupling = "staggered" is read: equal backward-Euler steps, stable below the
    charge-relaxation time and stopped (exit 3) far above it."""
    tau = _charge_relaxation_time()
    over = {
        **COARSE,
        "numerics.coupling": "staggered",
        "time.dt_initial": factor * tau,
        "time.end": 12 * factor * tau,
    }
    if stable:
        s = gelfem.run(SCENE, overrides=over)
        assert s["coupling"] == "staggered" and s["steps"] == 12
        assert s["gel_center"]["Na"] == pytest.approx(donnan_state((1, -1), (2, 2), 2.0).c_gel[0], rel=1e-3)
    else:
        with pytest.raises(RunFailure, match="staggered step"):
            gelfem.run(SCENE, overrides=over)


def test_long_sweep_keeps_the_workspace_and_petsc_options_bounded():
    """A sweep over more meshes than the workspace keeps (runner.KEEP_PROBLEMS): the oldest
    problems' solvers are destroyed with their PETSc options, whose database (512 entries
    on Debian 12) grows by about 18 per kept problem otherwise; a scene run again after its
    problem was dropped gives the same numbers."""
    from petsc4py import PETSc

    from gelfem.fem import workspace as runner

    over = {**COARSE, "time.end": 0.01}
    bulks = [2.5e-4 * (1 + k / 20) for k in range(runner.KEEP_PROBLEMS + 4)]
    first = gelfem.run(SCENE, overrides={**over, "geometry.bulk_size": bulks[0]})
    ws = api._workspace()
    counts = []
    for b in bulks[1:]:
        gelfem.run(SCENE, overrides={**over, "geometry.bulk_size": b})
        counts.append(len(PETSc.Options().getAll()))
        assert len(ws.problems) <= runner.KEEP_PROBLEMS
        assert len(ws.meshes) <= runner.KEEP_PROBLEMS
    assert counts[-1] <= counts[runner.KEEP_PROBLEMS - 2]  # flat once the workspace is full
    again = gelfem.run(SCENE, overrides={**over, "geometry.bulk_size": bulks[0]})
    for k in ("Na", "Cl"):
        assert again["gel_center"][k] == pytest.approx(first["gel_center"][k], rel=1e-12)


# ---------------------------------------------------------------- the API fuzzing pass
def test_api_refuses_what_the_command_line_refuses(tmp_path):
    """gelfem.run makes `gelfem run`'s start-up checks: PETSc's verdict on [numerics.petsc],
    the mesh file, the argument types, a Scene built by hand: SceneError naming the key, not
    PETSc's error, meshio's SystemExit or a TypeError from inside (found by fuzzing)."""
    import dataclasses

    from petsc4py import PETSc

    quick = {**COARSE, "time.end": 0.01}
    FIBER = ROOT / "demos" / "fiber.toml"
    junk = tmp_path / "junk.msh"
    junk.write_text("garbage\n")
    base = scn.load(SCENE)
    cases = [
        ((SCENE, None, {**quick, "numerics.petsc": {"ksp_type": "bogus"}}), "numerics.petsc.ksp_type"),
        ((SCENE, None, {**quick, "numerics.petsc": {"snes_monitor": True}}), "numerics.petsc.snes_monitor"),
        ((SCENE, None, {**quick, "numerics.petsc": {1: "x"}}), "numerics.petsc.1"),
        ((SCENE, None, {**quick, "geometry.mesh": str(tmp_path / "none.msh")}), "geometry.mesh"),
        ((FIBER, None, {"geometry.mesh": str(junk), "time.end": 1.0}), "geometry.mesh"),
        (({"model": "statistical"},), "scene: must be"),
        ((SCENE, 123, quick), "out: must be"),
        ((SCENE, SCENE, quick), "out: .* is not a directory"),
        ((SCENE, None, [("bath.salt", 0.5)]), "overrides: must be"),
        ((dataclasses.replace(base, time=dataclasses.replace(base.time, end=-1.0)),), "time.end"),
        ((scn.Scene("statistical", bath=scn.Bath(salt="1")),), "bath.salt: must be a number"),
    ]
    before = set(PETSc.Options().getAll())
    for args, match in cases:
        with pytest.raises(scn.SceneError, match=match):
            gelfem.run(*args)
    # refused options leave nothing in PETSc's database (70 such calls used to fill it),
    # also when PETSc itself refuses them at the solver's set-up (the checks skipped)
    with pytest.raises(PETSc.Error):
        api.compute(SCENE, None, {**quick, "numerics.petsc": {"ksp_type": "bogus"}}, checked=True)
    assert set(PETSc.Options().getAll()) <= before  # (fewer: the workspace may evict one)
    s = gelfem.run(SCENE, overrides=quick)  # and the process goes on
    assert s["gel_center"]["Na"] > 0


def test_ask_and_auto_can_be_overridden():
    s = api.scene_of(SCENE, {"model": "auto", "ask": ["equilibrium"]})
    assert s.model == "auto" and s.ask == ("equilibrium",)
    with pytest.raises(scn.SceneError, match="ask"):
        api.scene_of(SCENE, {"model": "auto", "ask": "equilibrium"})


def test_runs_that_fail_leave_nothing_in_petscs_options_and_the_process_goes_on(monkeypatch):
    """A run whose Newton diverges (injected: GELFEM_FAULTS) raises RunFailure; repeated, its
    solvers' options do not pile up in PETSc's database (512 entries at most on Debian 12: the
    suite's process once filled it, and a later set-up aborted), and its problem is not
    reused: the next run is the fault-free one."""
    import gc

    from petsc4py import PETSc

    from gelfem import faults

    quick = {**COARSE, "time.end": 0.01, "output.xdmf": False}
    reference = gelfem.run(SCENE, overrides=quick)
    gc.collect()
    before = len(PETSc.Options().getAll())
    monkeypatch.setenv("GELFEM_FAULTS", "newton:2")
    for _ in range(4):
        faults.reset()
        with pytest.raises(RunFailure):
            gelfem.run(SCENE, overrides=quick)
    gc.collect()
    assert len(PETSc.Options().getAll()) <= before
    monkeypatch.delenv("GELFEM_FAULTS")
    faults.reset()
    again = gelfem.run(SCENE, overrides=quick)
    assert again["gel_center"] == pytest.approx(reference["gel_center"], rel=1e-12)
