"""Issue 14: every hostile input found by the fuzzing pass ends with exit 2 and one line naming
the key (found by `gelfem check`, before any mesh is built), never a traceback or a hang."""

import json
import math

import pytest

from conftest import ROOT, run_mpi
from hostile import BASE_1D, BASE_2D, FIBER, STATISTICAL, cli, one_error_line, replace

POROUS = (ROOT / "demos" / "porous_media.toml").read_text()
FIBER_ABS = FIBER.replace('"../meshes/fiber_quarter.msh"', f'"{ROOT / "meshes" / "fiber_quarter.msh"}"')


def _fe(old, new):
    return replace(BASE_1D, old, new)


def _with(text, section, line):
    return text + f"\n[{section}]\n{line}\n"


CASES = [
    # overflow and underflow of physical values
    ("bath 1e308", _fe("bath = [0.015]", "bath = [1e308]"), "geometry.bath"),
    ("bulk_size 1e308", _fe("bulk_size = 1.0e-4", "bulk_size = 1e308"), "geometry.bulk_size"),
    ("fixed_charge 1e308", _fe("fixed_charge = 2.0", "fixed_charge = 1e308"), "gel.fixed_charge"),
    ("salt 1e308", _fe("salt = 1.0", "salt = 1e308"), "bath.salt"),
    ("salt 1e-320", _fe("salt = 1.0", "salt = 1e-320"), "bath.salt"),
    ("z = -2^63", _fe("z = -1", "z = -9223372036854775808"), "species[1].z"),
    (
        "stoichiometry 1e308",
        _fe('z = -1', 'z = -1\nstoichiometry = 1e308').replace(
            'z = 1\n', 'z = 1\nstoichiometry = 1e308\n', 1
        ),
        "stoichiometry",
    ),
    ("D huge int", _fe("D = 1.0e-7", "D = 9223372036854775807"), "species[0].D"),
    (
        "permittivity_scaling 1e308",
        _with(BASE_1D, "physics", "permittivity_scaling = 1e308"),
        "physics.permittivity_scaling",
    ),
    (
        "temperature 1e308",
        replace(STATISTICAL, "temperature = 293.0", "temperature = 1e308"),
        "physics.temperature",
    ),
    ("chi 1e308", replace(STATISTICAL, "chi = 0.5", "chi = 1e308"), "gel.chi"),
    ("end nan", _fe("end = 3000.0", "end = nan"), "time.end"),
    ("dt_max inf", _fe("dt_max = 400.0", "dt_max = inf"), "time.dt_max"),
    # PETSc options, judged by PETSc before the run
    (
        "snes_type garbage",
        _with(BASE_1D, "numerics.petsc", 'snes_type = "garbage"'),
        "numerics.petsc.snes_type",
    ),
    (
        "ksp_rtol text",
        _with(_with(BASE_1D, "numerics", 'solver = "iterative"'), "numerics.petsc", 'ksp_rtol = "abc"'),
        "numerics.petsc.ksp_rtol",
    ),
    (
        "mat solver garbage",
        _with(BASE_1D, "numerics.petsc", 'pc_factor_mat_solver_type = "garbage"'),
        "numerics.petsc.pc_factor_mat_solver_type",
    ),
    ("petsc nested", _with(BASE_1D, "numerics.petsc", "pc_type = [1, 2]"), "numerics.petsc.pc_type"),
    ("petsc option name", _with(BASE_1D, "numerics.petsc", '"-snes type" = 1'), "numerics.petsc"),
    # mesh files
    ("mesh missing", _fe("[geometry]", '[geometry]\nmesh = "/nonexistent/gel.msh"'), "geometry.mesh"),
    ("mesh a directory", _fe("[geometry]", f'[geometry]\nmesh = "{ROOT}"'), "geometry.mesh"),
    # no swelling equilibrium (a network far too soft for the Donnan pressure)
    (
        "no equilibrium",
        replace(STATISTICAL, "shear_modulus = 1.0e4", "shear_modulus = 1.0"),
        "gel.shear_modulus",
    ),
    # discrete elements
    ("DE chem_steps 0", replace(FIBER_ABS, "chem_steps = 40", "chem_steps = 0"), "discrete.chem_steps"),
    ("DE chem_steps < 0", replace(FIBER_ABS, "chem_steps = 40", "chem_steps = -3"), "discrete.chem_steps"),
    ("DE damping nan", replace(FIBER_ABS, "damping = 0.9", "damping = nan"), "discrete.damping"),
    ("DE damping < 0", replace(FIBER_ABS, "damping = 0.9", "damping = -1.0"), "discrete.damping"),
    ("DE damping 1e308", replace(FIBER_ABS, "damping = 0.9", "damping = 1e308"), "discrete.damping"),
    ("DE time.end 1e308", replace(FIBER_ABS, "end = 1000.0", "end = 1e308"), "time.end"),
    ("DE in 1D", 'model = "discrete-element"\n[geometry]\ndim = 1\n', "geometry.dim"),
    # time budget
    (
        "end unreachable",
        _fe("dt_max = 400.0", "dt_max = 1e-3").replace("end = 3000.0", "end = 1e6"),
        "time.max_slabs",
    ),
    (
        "max_slabs 1e8",
        _fe("dt_max = 400.0", "dt_max = 1e-3\nmax_slabs = 100000000").replace("end = 3000.0", "end = 1e6"),
        "time.max_slabs",
    ),
    # meshes too large for the machine, refused from the scene's block counts
    ("2D bulk_size 1e-6", replace(BASE_2D, "bulk_size = 2.5e-4", "bulk_size = 1e-6"), "geometry.bulk_size"),
    ("1D 7.5e9 cells", _fe("bulk_size = 1.0e-4", "bulk_size = 1e-12"), "geometry.bulk_size"),
    ("3D from dim only", 'model = "chemo-electric"\n[geometry]\ndim = 3\n', "geometry.dim"),
    # a Darcy k that overflows the nondimensional form constants (was a C compile error)
    (
        "permeability 1e300",
        replace(POROUS, "permeability = 1.0e-14", "permeability = 1e300"),
        "gel.permeability",
    ),
    # wrong types and garbage
    ("model a table", 'model = {a = 1}\n', "model"),
    ("species name markup", _fe('name = "Na"', 'name = "<Na>"'), "species[0].name"),
    ("huge integer", _fe("end = 3000.0", "end = " + "9" * 400), "time.end"),
]


@pytest.mark.parametrize("name,text,key", CASES, ids=[c[0] for c in CASES])
def test_hostile_scene_exit_2_naming_key(name, text, key, tmp_path):
    f = tmp_path / "s.toml"
    f.write_text(text)
    rc, _, err = cli("check", f)
    assert rc == 2, (rc, err)
    line = one_error_line(err)
    assert key in line, line


@pytest.mark.parametrize(
    "data",
    [bytes(range(256)) * 4, BASE_1D.encode().replace(b"# The", "# Thé".encode("latin-1"))],
    ids=["binary", "latin-1"],
)
def test_non_utf8_scene_file(data, tmp_path):
    f = tmp_path / "s.toml"
    f.write_bytes(data)
    rc, _, err = cli("check", f)
    assert rc == 2
    assert "scene file" in one_error_line(err) and "UTF-8" in err


def test_garbage_and_wrong_dimension_mesh_files(tmp_path):
    bad = tmp_path / "garbage.msh"
    bad.write_text("garbage\n" * 20)
    f = tmp_path / "s.toml"
    f.write_text(_fe("[geometry]", f'[geometry]\nmesh = "{bad}"'))
    rc, _, err = cli("check", f)
    assert rc == 2 and "not a readable Gmsh mesh" in one_error_line(err)
    # a 2D mesh (the DE demo's) for a 1D scene
    f.write_text(_fe("[geometry]", f'[geometry]\nmesh = "{ROOT / "meshes" / "fiber_quarter.msh"}"'))
    rc, _, err = cli("check", f)
    assert rc == 2 and "is a 2D mesh, but geometry.dim = 1" in one_error_line(err)


def test_check_prints_size_estimate_that_matches_the_mesh(tmp_path):
    """The estimate comes from the block counts before meshing; it must equal the cells
    Gmsh then builds (the 1D demo: 221 cells) and the dofs dolfinx reports."""
    f = tmp_path / "s.toml"
    f.write_text(BASE_1D)
    rc, out, _ = cli("check", f)
    assert rc == 0
    assert "size: 221 cells, 222 nodes, 666 dofs (1,332 per solve)" in out
    rc, out, _ = cli("mesh", f, "--out", tmp_path / "m.msh")
    assert rc == 0 and "mesh: 221 cells" in out


CUBE_3D = """model = "chemo-electric"
[geometry]
dim = 3
bath = [0.015, 0.015, 0.015]
gel = [0.005, 0.005, 0.005]
symmetry = "eighth"
growth = 3.0
bulk_size = 2e-3
[numerics]
solver = "SOLVER"
"""


def _estimate_gb(out: str) -> float:
    return float(out.split("memory ~")[1].split(" GB")[0])


@pytest.fixture
def memory_64gb(monkeypatch):
    """The memory guard's view of a 64 GB machine (GELFEM_AVAILABLE_MEMORY, read by
    gelfem.guard.available_memory): these tests are about the estimate, not this machine's
    free memory (a 14 GB estimate failed at 13.2 GB available, issue 37)."""
    monkeypatch.setenv("GELFEM_AVAILABLE_MEMORY", "64e9")


def test_guard_refuses_above_the_available_memory_it_is_given(tmp_path, monkeypatch):
    """The 2D paper case (~0.76 GB with MUMPS): refused with exit 2 naming the size keys and
    the 0.5 GB given, accepted with 1 GB, and check prints the memory it assumed."""
    f = tmp_path / "s.toml"
    f.write_text(BASE_2D)
    monkeypatch.setenv("GELFEM_AVAILABLE_MEMORY", "0.5e9")
    rc, _, err = cli("check", f)
    line = one_error_line(err)
    assert rc == 2 and "geometry.interface_size" in line, line
    assert "more than the 0.5 GB of memory available" in line, line
    monkeypatch.setenv("GELFEM_AVAILABLE_MEMORY", "1e9")
    rc, out, err = cli("check", f)
    assert rc == 0, err
    assert "(available 1 GB)" in out and 0.63 <= _estimate_gb(out) <= 2 * 0.63


@pytest.mark.mpi
def test_check_counts_the_kronecker_solvers_3d_mechanical_run(tmp_path, memory_64gb):
    """The 3D paper case with the gel's displacement (324k slab unknowns), refused with LU
    (~43 GB), ran two 1 ms slabs with numerics.solver = "kronecker" on 2 ranks at 5.6 + 8.4 =
    14.1 GB: the 2-rank estimate covers it, within 2x."""
    f = tmp_path / "cube.toml"
    text = CUBE_3D.replace("SOLVER", "kronecker").replace(
        'model = "chemo-electric"', 'model = "chemo-electro-mechanical"'
    )
    f.write_text(text)
    p = run_mpi(["-m", "gelfem.cli", "check", f], timeout=300)
    assert "324,000 per solve" in p.stdout
    assert 14.1 <= _estimate_gb(p.stdout) <= 2 * 14.1


@pytest.mark.mpi
@pytest.mark.parametrize("solver", ["lu", "iterative", "kronecker"])
def test_check_counts_the_ranks_of_a_3d_run(tmp_path, solver, memory_64gb):
    """The 3D paper case (eighth cube, growth 3, 162k slab unknowns) measured 8.4 GB serial
    and 12.7 GB on 2 ranks together with LU (README), 6.1 GB on 2 ranks with the iterative
    solver, 3.6 GB with "kronecker" (its first 14 slabs, to 0.05 s; LU 7.9 GB there): the
    estimate of the ranks `gelfem check` runs on covers each, within 2x."""
    f = tmp_path / "cube.toml"
    f.write_text(CUBE_3D.replace("SOLVER", solver))
    rc, out, _ = cli("check", f)
    assert rc == 0 and "162,000 per solve" in out
    p = run_mpi(["-m", "gelfem.cli", "check", f], timeout=300)
    serial, ranks2 = _estimate_gb(out), _estimate_gb(p.stdout)
    measured = {"lu": (8.4, 12.7), "iterative": (None, 6.1), "kronecker": (None, 3.6)}[solver]
    if measured[0] is not None:
        assert measured[0] <= serial <= 2 * measured[0]
    assert measured[1] <= ranks2 <= 2 * measured[1]


@pytest.mark.parametrize("package,measured", [("mumps", 0.63), ("superlu_dist", 1.45)])
def test_check_counts_the_lu_package(tmp_path, package, measured, memory_64gb):
    """The 2D paper case (82k slab unknowns) measured 0.63 GB serial with MUMPS and 1.45 GB
    with SuperLU_DIST (README, demos/benchmark_scaling.py --backends): the estimate covers
    each, within 2x."""
    f = tmp_path / "s.toml"
    f.write_text(BASE_2D + f'\n[numerics.petsc]\npc_factor_mat_solver_type = "{package}"\n')
    rc, out, err = cli("check", f)
    assert rc == 0, err
    assert "82,134 per solve" in out
    assert measured <= _estimate_gb(out) <= 2 * measured


def test_factor_package_in_upper_case_runs(tmp_path):
    """PETSc finds "SUPERLU_DIST" as it finds "superlu_dist", but its clean-up did not: the
    run factorised and then stopped with PETSc's error 77 and a traceback. The scene writes
    the package in lower case, so the run ends as the lower-case one does."""
    runs = {}
    for name in ("SUPERLU_DIST", "superlu_dist"):
        f = tmp_path / f"{name}.toml"
        f.write_text(BASE_1D + f'\n[numerics.petsc]\npc_factor_mat_solver_type = "{name}"\n')
        rc, _, err = cli("run", f, "--out", tmp_path / name)
        assert rc == 0, err
        runs[name] = json.loads((tmp_path / name / "summary.json").read_text())["gel_center"]
    # equal to the last bits on Debian 12; Debian 13's SuperLU_DIST runs OpenMP threads
    # (two runs of one spelling differ by ~1e-16 there)
    assert runs["SUPERLU_DIST"] == pytest.approx(runs["superlu_dist"], rel=1e-12)


def test_mesh_and_run_refuse_too_large(tmp_path):
    f = tmp_path / "s.toml"
    f.write_text(replace(BASE_2D, "bulk_size = 2.5e-4", "bulk_size = 1e-6"))
    for cmd in (("mesh", f, "--out", tmp_path / "m.msh"), ("run", f, "--out", tmp_path / "o")):
        rc, _, err = cli(*cmd)
        assert rc == 2 and "geometry.bulk_size" in one_error_line(err)
    assert not (tmp_path / "m.msh").exists()


def test_strict_json_summary(tmp_path):
    from gelfem.outdir import write_summary

    write_summary(tmp_path / "summary.json", {"a": math.inf, "b": [1.0, math.nan], "c": {"d": -math.inf}})
    text = (tmp_path / "summary.json").read_text()
    s = json.loads(text, parse_constant=lambda c: pytest.fail(f"non-strict JSON {c}"))
    assert s["a"] is None and s["b"] == [1.0, None] and s["c"]["d"] is None
    assert set(s["null_reasons"]) == {"a", "b[1]", "c.d"}


def test_statistical_run_summary_is_strict_json(tmp_path):
    f = tmp_path / "s.toml"
    f.write_text(STATISTICAL)
    rc, _, err = cli("run", f, "--out", tmp_path / "o")
    assert rc == 0, err
    s = json.loads(
        (tmp_path / "o" / "summary.json").read_text(),
        parse_constant=lambda c: pytest.fail(f"non-strict JSON {c}"),
    )
    assert s["status"] == "complete" and s["swelling_ratio"] > 1


def test_lattice_that_cannot_settle_stops_with_exit_3(tmp_path, monkeypatch):
    """The relaxation cap used to be hit silently at every chemistry step (damping 1e308 ran
    for more than 300 s and gave Q = 1); now the first miss ends the run: exit 3, one line,
    summary.json "incomplete" with the reason."""
    import gelfem.de.runner as der

    monkeypatch.setattr(der, "MAX_RELAX_STEPS", 5)
    f = tmp_path / "s.toml"
    f.write_text(replace(FIBER_ABS, "chem_steps = 40", "chem_steps = 2") + "\n[output]\npng = false\n")
    rc, _, err = cli("run", f, "--out", tmp_path / "o")
    assert rc == 3, err
    assert "did not settle within 5 steps" in err and "Traceback" not in err
    s = json.loads((tmp_path / "o" / "summary.json").read_text())
    assert s["status"] == "incomplete" and "discrete.damping" in s["reason"]


def test_internal_error_still_leaves_an_incomplete_summary(tmp_path, monkeypatch):
    """A bug (not a scene or solver problem) keeps its traceback, but summary.json says the
    run is incomplete and why, and the output directory is unlocked."""
    import gelfem.theory.statistical as stat

    def broken(scene, out, **_):  # (every runner takes comm, workspace, resume)
        raise ZeroDivisionError("planted")

    monkeypatch.setattr(stat, "run", broken)
    f = tmp_path / "s.toml"
    f.write_text(STATISTICAL)
    with pytest.raises(ZeroDivisionError):
        cli("run", f, "--out", tmp_path / "o")
    s = json.loads((tmp_path / "o" / "summary.json").read_text())
    assert s["status"] == "incomplete" and "ZeroDivisionError: planted" in s["reason"]
    assert not (tmp_path / "o" / ".gelfem.lock").exists()


# ---------------------------------------------------------------- size of the gel-only levels and DE
GEL_SCENES = {
    "electroneutral": """model = "electroneutral"
[geometry]
dim = 1
gel = [0.005]
symmetry = "half"
bulk_size = 1.0e-4
[time]
end = 0.004
dt_max = 1e-3
[output]
png = false
xdmf = false
""",
    "porous-media": """model = "porous-media"
[geometry]
dim = 2
gel = [0.005, 0.005]
symmetry = "quarter"
bulk_size = 2.5e-4
[gel]
permeability = 1e-12
[time]
end = 0.004
dt_max = 1e-3
[output]
png = false
xdmf = false
""",
    "discrete-element": """model = "discrete-element"
[geometry]
dim = 2
bath = [0.015, 0.015]
gel = [0.005, 0.005]
symmetry = "quarter"
interface_size = 5.0e-4
bulk_size = 5.0e-4
cells = "quad"
[gel]
shear_modulus = 1.0e4
chi = 0.5
polymer_fraction = 0.02
[time]
end = 10.0
[discrete]
chem_steps = 2
[output]
png = false
""",
}


def _size_line(out: str) -> list[int]:
    import re

    line = next(ln for ln in out.splitlines() if ln.startswith("size: "))
    m = re.match(r"size: ([\d,]+) cells, ([\d,]+) nodes, ([\d,]+) dofs \(([\d,]+) per solve\)", line)
    return [int(v.replace(",", "")) for v in m.groups()]


@pytest.mark.parametrize("level", list(GEL_SCENES))
def test_size_estimate_of_gel_only_levels_and_de_matches_the_run(level, tmp_path):
    """The estimate (from the block counts, before meshing) equals the cells and unknowns the
    run then reports: the gel-only mesh's cells and dofs (per solve: dG(1), two copies), the
    DE lattice's cells, particles and particle unknowns (3 per particle in 2D)."""
    f = tmp_path / "s.toml"
    f.write_text(GEL_SCENES[level])
    rc, out, err = cli("check", f)
    assert rc == 0, err
    cells, nodes, dofs, slab = _size_line(out)
    rc, _, err = cli("run", f, "--out", tmp_path / "o")
    assert rc == 0, err
    mesh = json.loads((tmp_path / "o" / "summary.json").read_text())["mesh"]
    assert mesh["cells"] == cells and mesh["dofs"] == dofs
    if level == "discrete-element":
        assert mesh["particles"] == nodes and slab == dofs
    else:
        assert mesh["slab_dofs"] == slab == 2 * dofs


TOO_LARGE = {  # 1D: 2.5e9 cells; 2D: 6e8 gel cells (DE: 2e10 Gmsh cells with the bath)
    "electroneutral": [("bulk_size = 1.0e-4", "bulk_size = 1e-12")],
    "porous-media": [("bulk_size = 2.5e-4", "bulk_size = 1e-7")],
    "discrete-element": [("bulk_size = 5.0e-4", "bulk_size = 1e-7"), ("interface_size = 5.0e-4", "")],
}


@pytest.mark.parametrize("level", list(GEL_SCENES))
def test_gel_only_levels_and_de_refuse_too_large(level, tmp_path, memory_64gb):
    """check, run and mesh refuse at once with exit 2 naming the size keys (even with 64 GB)."""
    text = GEL_SCENES[level]
    for old, new in TOO_LARGE[level]:
        text = replace(text, old, new)
    f = tmp_path / "s.toml"
    f.write_text(text)
    cases = [("check", f), ("run", f, "--out", tmp_path / "o"), ("mesh", f, "--out", tmp_path / "m.msh")]
    for cmd in cases:
        rc, _, err = cli(*cmd)
        line = one_error_line(err)
        assert rc == 2 and "geometry.bulk_size" in line and "memory" in line, (cmd, line)
    assert not (tmp_path / "m.msh").exists() and not (tmp_path / "o" / "summary.json").exists()


@pytest.mark.mpi
def test_petsc_option_rejected_only_in_parallel_is_named(tmp_path):
    """MUMPS's parallel analysis (mat_mumps_icntl_28 = 2) needs PT-SCOTCH or ParMETIS, which
    Debian 12's MUMPS lacks: a serial trial accepts the option, the run then failed under
    mpirun with exit 3 ("initial equilibrium did not converge") without naming it. The option
    check runs on the run's ranks: exit 2 naming the option, or (a MUMPS with a parallel
    ordering) the run goes through; never exit 3."""
    f = tmp_path / "s.toml"
    f.write_text(_with(_fe("end = 3000.0", "end = 1.0"), "numerics.petsc", "mat_mumps_icntl_28 = 2"))
    p = run_mpi(["-m", "gelfem.cli", "run", f, "--out", tmp_path / "o"], timeout=600, check=False)
    if p.returncode == 0:
        assert json.loads((tmp_path / "o" / "summary.json").read_text())["status"] == "complete"
        return
    errors = [ln for ln in p.stderr.splitlines() if ln.startswith("gelfem: error: ")]
    assert p.returncode == 2 and len(errors) == 1, (p.returncode, p.stdout[-2000:], p.stderr[-2000:])
    assert "numerics.petsc.mat_mumps_icntl_28" in errors[0] and "Traceback" not in p.stderr


# ---------------------------------------------------------------- second fuzzing pass (issue 15 stop)
def test_out_paths_the_system_refuses_and_directories_at_output_names(tmp_path):
    """A name part longer than the file system allows, a loop of links, and a directory where
    a run writes a file (fields.h5, history.csv, checkpoint.npz, ...): exit 2 naming the path,
    before any work (these ended in OSError, HDF5's RuntimeError or IsADirectoryError)."""
    f = tmp_path / "s.toml"
    f.write_text(BASE_1D)
    long = "x" * 300
    loop = tmp_path / "loop.msh"
    loop.symlink_to(loop)
    for args in (
        ("run", f, "--out", tmp_path / long),
        ("mesh", f, "--out", tmp_path / f"{long}.msh"),
        ("mesh", f, "--out", loop),
        ("check", tmp_path / f"{long}.toml"),
        ("view", tmp_path / long, "--out", tmp_path / "v.png"),
    ):
        rc, _, err = cli(*args)
        assert rc == 2 and "cannot be used" in one_error_line(err), (args, err)
    for name in ("fields.h5", "fields.xdmf.good", "history.csv", "checkpoint.npz"):
        out = tmp_path / f"o-{name}"
        (out / name).mkdir(parents=True)
        rc, _, err = cli("run", f, "--out", out)
        assert rc == 2 and f"{name} is a directory" in one_error_line(err), (name, err)
        assert (out / name).is_dir()
    out = tmp_path / "o-resume"
    (out / "fields.h5").mkdir(parents=True)
    (out / "checkpoint.npz").write_bytes(b"")
    rc, _, err = cli("run", f, "--out", out, "--resume")
    assert rc == 2 and "fields.h5 is a directory" in one_error_line(err), err
    (out / "fields.h5").rmdir()
    (out / "fields.old").mkdir()  # the user's own: no output name of gelfem's
    rc, _, err = cli("run", f, "--out", out, "--resume")
    assert rc == 2 and "not a readable checkpoint" in one_error_line(err), err
    (tmp_path / "v.json").mkdir()
    rc, _, err = cli("view", out, "--out", tmp_path / "v.png")
    assert rc == 2 and "v.json is a directory" in one_error_line(err), err


def test_compare_refuses_an_unusable_level_directory(tmp_path):
    out = tmp_path / "o"
    out.mkdir()
    (out / "statistical").write_text("a file where the level's directory goes")
    rc, _, err = cli("compare", ROOT / "demos" / "bench_1d.toml", "--out", out, "--levels", "statistical")
    assert rc == 2 and "statistical exists and is not a directory" in one_error_line(err), err


def test_resume_from_a_cut_checkpoint_is_refused(tmp_path):
    """A checkpoint.npz cut short (a full disk, a copy interrupted): exit 2, not BadZipFile."""
    import numpy as np

    f = tmp_path / "s.toml"
    f.write_text(BASE_1D)
    out = tmp_path / "o"
    out.mkdir()
    np.savez(out / "checkpoint.npz", meta=np.frombuffer(b'{"version": 1}', np.uint8), x=np.arange(4000.0))
    data = (out / "checkpoint.npz").read_bytes()
    (out / "checkpoint.npz").write_bytes(data[: len(data) // 2])
    rc, _, err = cli("run", f, "--out", out, "--resume")
    assert rc == 2 and "is not a readable checkpoint" in one_error_line(err), err
    np.savez(out / "checkpoint.npz", meta=np.frombuffer(b"[1]", np.uint8))  # JSON, not a table
    rc, _, err = cli("run", f, "--out", out, "--resume")
    assert rc == 2 and "is not a readable checkpoint" in one_error_line(err), err


def test_view_time_must_be_finite_and_huge_times_mean_the_last(tmp_path):
    from gelfem.scene import SceneError
    from gelfem.view import nearest

    for t in ("nan", "inf", "-inf"):
        rc, _, err = cli("view", tmp_path, "--out", tmp_path / "v.png", f"--time={t}")
        assert rc == 2 and "--time" in one_error_line(err), (t, err)
    times = (0.0, 0.005, 0.01)
    # |t - 1e300| rounds to 1e300 for every saved time: a tie that picked the first one
    picked = [nearest(times, t) for t in (1e300, -1e300, 0.006, 0.0074, None)]
    assert picked == [0.01, 0.0, 0.005, 0.005, 0.01]
    assert nearest((0.01, 0.0, 0.005), None) == 0.01  # unsorted (a reader's order)
    with pytest.raises(SceneError, match="no saved times"):
        nearest((), 0.0)
    with pytest.raises(SceneError, match="--time"):
        nearest(times, float("nan"))  # the API's render(), without the command line's check
