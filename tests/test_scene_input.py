"""Issue 38 item 4 (scene values), issue 37 item 5 ("did you mean"): every number and path of
a scene is parsed with a clear error naming the key; a Scene built or changed in Python is
checked like a file, types included."""

import dataclasses

import pytest

import gelfem
from conftest import ROOT
from gelfem import scene as scn
from hostile import BASE_1D, STATISTICAL, cli, one_error_line, replace

SCENE = ROOT / "demos" / "fixed_domain_1d.toml"


@pytest.mark.parametrize(
    "data, hint",
    [
        (
            {"model": "chemo-electric", "gel": {"fixd_charge": 1.0}},
            "gel.fixd_charge: unknown key (did you mean 'fixed_charge'?)",
        ),
        ({"model": "statistical", "bth": {}}, "bth: unknown key (did you mean 'bath'?)"),
        ({"model": "chemo-elctric"}, "model: 'chemo-elctric' is not known (did you mean 'chemo-electric'?)"),
        (
            {"model": "statistical", "species": [{"name": "Na", "z": 1, "D": 1e-9, "stoich": 1.0}]},
            "species[0].stoich: unknown key (did you mean 'stoichiometry'?)",
        ),
    ],
)
def test_a_mistyped_key_gets_did_you_mean(data, hint):
    with pytest.raises(scn.SceneError) as e:
        scn.parse(data)
    assert str(e.value).startswith(hint)


@pytest.mark.parametrize(
    "over, hint",
    [
        ({"bath.slat": 1.0}, "bath.slat: unknown key (did you mean 'salt'?)"),
        ({"baht.salt": 1.0}, "baht.salt: unknown key (did you mean 'bath.salt'?)"),
        ({"modle": "statistical"}, "modle: unknown key (did you mean 'model'?)"),
        ({"bath": "x"}, "bath: must be a dict of bath keys"),
    ],
)
def test_a_mistyped_override_gets_did_you_mean(over, hint):
    with pytest.raises(scn.SceneError) as e:
        scn.override(scn.load(SCENE), over)
    assert str(e.value).startswith(hint)


def test_a_mistyped_key_in_a_file_says_did_you_mean(tmp_path):
    f = tmp_path / "s.toml"
    f.write_text(replace(STATISTICAL, "[bath]", "[bath]\nsalt_inital = 2.0"))
    rc, _, err = cli("check", f)
    assert rc == 2 and "(did you mean 'salt_initial'?)" in one_error_line(err)


@pytest.mark.parametrize(
    "section, key", [("time", "max_slabs"), ("gel", "chi"), ("numerics.petsc", "ksp_max_it")]
)
def test_a_5000_digit_integer_names_its_key(section, key, tmp_path):
    """(before: Python's "ValueError: Exceeds the limit (4300 digits)" traceback)"""
    f = tmp_path / "s.toml"
    text = BASE_1D + ("" if f"[{section}]" in BASE_1D else f"\n[{section}]\n")
    f.write_text(text.replace(f"[{section}]\n", f"[{section}]\n{key} = {'9' * 5000}\n", 1))
    rc, _, err = cli("check", f)
    line = one_error_line(err)
    assert rc == 2 and f"error: {section}.{key}: an integer of over 4300 digits" in line


def test_a_nul_byte_in_a_path_is_refused_by_run_and_check(tmp_path):
    f = tmp_path / "s.toml"
    f.write_text(replace(BASE_1D, "[geometry]", '[geometry]\nmesh = "a\\u0000.msh"'))
    for cmd in (("check", f), ("run", f, "--out", tmp_path / "o")):
        rc, _, err = cli(*cmd)
        assert rc == 2 and "geometry.mesh: must not contain a NUL byte" in one_error_line(err)
    with pytest.raises(scn.SceneError, match="out: .* NUL byte"):
        gelfem.run(SCENE, out=str(tmp_path / "a\x00b"), overrides={"time.end": 0.01})


def _built(**sections):
    base = scn.load(SCENE)
    return dataclasses.replace(
        base, **{k: dataclasses.replace(getattr(base, k), **v) for k, v in sections.items()}
    )


@pytest.mark.parametrize(
    "scene, key",
    [
        (lambda: _built(geometry={"dim": 1.0}), "geometry.dim: must be an integer"),
        (lambda: _built(numerics={"newton_max_it": 2.5}), "numerics.newton_max_it: must be an integer"),
        (lambda: _built(discrete={"chem_steps": 5.5}), "discrete.chem_steps: must be an integer"),
        (lambda: _built(discrete={"coupling_passes": 1.5}), "discrete.coupling_passes: must be an integer"),
        (lambda: _built(output={"png": "no"}), "output.png: must be true or false"),
        (lambda: _built(time={"adaptive": "false"}), "time.adaptive: must be true or false"),
        (lambda: _built(time={"max_slabs": 300.5}), "time.max_slabs: must be an integer"),
        (lambda: _built(time={"max_slabs": 10**5000}), "time.max_slabs: must be a 64-bit integer"),
        (lambda: dataclasses.replace(scn.load(SCENE), time="x"), "time: must be a gelfem.scene.Time"),
        (lambda: dataclasses.replace(scn.load(SCENE), species=({"name": "Na"},)), "species[0]: must be"),
        (lambda: scn.load(SCENE).with_(time={"ends": 1.0}), "time.ends: unknown key (did you mean 'end'?)"),
        (lambda: scn.load(SCENE).with_(time="x"), "time: must be a gelfem.scene.Time"),
        (lambda: scn.load(SCENE).with_(tme={}), "tme: unknown key (did you mean 'time'?)"),
    ],
)
def test_a_scene_built_in_python_is_checked_like_a_file(scene, key):
    """(before: TypeError, AttributeError or PETSc errors deep in the run, or silently taken)"""
    with pytest.raises(scn.SceneError) as e:
        gelfem.run(scene(), overrides={"time.end": 0.01})
    assert str(e.value).startswith(key), e.value


def test_a_scene_built_in_python_gets_the_types_a_file_gives():
    """A list of sides and a dict of PETSc options are what a file holds: taken, as tuples."""
    s = scn.validate(_built(geometry={"bath": [0.015]}, numerics={"petsc": {"ksp_type": "preonly"}}))
    assert s.geometry.bath == (0.015,) and s.numerics.petsc == (("ksp_type", "preonly"),)
    assert isinstance(s.time.end, float) and scn.validate(_built(time={"end": 5})).time.end == 5.0
