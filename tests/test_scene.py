"""Scene validation: every bad value exits with status 2 and one line naming the key."""

import pytest

from conftest import run_cli
from gelfem.scene import SceneError, load, parse

GOOD = """model = "chemo-electric"
[geometry]
dim = 2
bath = [0.015, 0.015]
gel = [0.005, 0.005]
symmetry = "quarter"
[gel]
fixed_charge = 2.0
[bath]
salt_initial = 2.0
salt = 1.0
[[species]]
name = "Na"
z = 1
D = 1e-7
[[species]]
name = "Cl"
z = -1
D = 1e-7
[time]
end = 10.0
"""

BAD = [
    ("salt = 1.0", "salt = -1.0", "bath.salt"),
    ("salt = 1.0", "salt = 0.0", "bath.salt"),
    ("salt_initial = 2.0", "salt_initial = 0", "bath.salt_initial"),
    ("fixed_charge = 2.0", "fixed_charge = -2.0", "gel.fixed_charge"),
    ("D = 1e-7\n[[species]]\nname = \"Cl\"", "D = -1e-7\n[[species]]\nname = \"Cl\"", "species[0].D"),
    ("D = 1e-7\n[[species]]\nname = \"Cl\"", "D = 0.0\n[[species]]\nname = \"Cl\"", "species[0].D"),
    ("gel = [0.005, 0.005]", "gel = [0.02, 0.005]", "geometry.gel"),
    ("gel = [0.005, 0.005]", "gel = [0.005]", "geometry.gel"),
    ("symmetry = \"quarter\"", "symmetry = \"eighth\"", "geometry.symmetry"),
    ("dim = 2", "dim = 4", "geometry.dim"),
    ("dim = 2", "dim = \"two\"", "geometry.dim"),
    ("model = \"chemo-electric\"", "model = \"magic\"", "model"),
    ("end = 10.0", "end = 10.0\nfoo = 1", "time.foo"),
    ("end = 10.0", "end = \"long\"", "time.end"),
    ("[time]", "[timing]", "timing"),
    ("z = 1", "z = 1.5", "species[0].z"),
    ("end = 10.0", "end = 10.0\nscheme = \"rk4\"", "time.scheme"),
    # the chemo-electric model has no P1-P1 pair to stabilise; negative values are no c
    (
        "end = 10.0",
        "end = 10.0\n[numerics]\npressure_stabilisation = 0.25",
        "numerics.pressure_stabilisation",
    ),
    (
        "model = \"chemo-electric\"",
        "model = \"porous-media\"\n[numerics]\npressure_stabilisation = -1.0",
        "numerics.pressure_stabilisation",
    ),
]


@pytest.mark.parametrize("old,new,key", BAD)
def test_bad_value_names_key(old, new, key, tmp_path):
    text = GOOD.replace(old, new, 1)
    assert text != GOOD
    f = tmp_path / "bad.toml"
    f.write_text(text)
    with pytest.raises(SceneError, match=key.replace("[", r"\[").replace("]", r"\]")):
        load(f)


def test_cli_exit_2_one_line_no_traceback(tmp_path):
    f = tmp_path / "bad.toml"
    f.write_text(GOOD.replace("salt = 1.0", "salt = -1.0"))
    p = run_cli(["run", f, "--out", tmp_path / "o"])
    assert p.returncode == 2
    lines = [ln for ln in p.stderr.strip().splitlines() if ln.strip()]
    assert len(lines) == 1 and "bath.salt" in lines[0] and "Traceback" not in p.stderr


def test_missing_file_and_invalid_toml(tmp_path):
    p = run_cli(["run", tmp_path / "nope.toml", "--out", tmp_path / "o"])
    assert p.returncode == 2 and "does not exist" in p.stderr
    f = tmp_path / "broken.toml"
    f.write_text("model = \n")
    p = run_cli(["check", f])
    assert p.returncode == 2 and "not valid TOML" in p.stderr


def test_good_scene_is_frozen_and_defaults(tmp_path):
    f = tmp_path / "ok.toml"
    f.write_text(GOOD)
    s = load(f)
    assert s.geometry.bath == (0.015, 0.015) and s.species[1].z == -1
    with pytest.raises(Exception):
        s.bath.salt = 3.0  # frozen
    s2 = s.with_(bath={"salt": 0.5})
    assert s.bath.salt == 1.0 and s2.bath.salt == 0.5


def test_dimension_defaults():
    s = parse({"model": "statistical", "geometry": {"dim": 1}})
    assert s.geometry.bath == (0.015,) and s.geometry.symmetry == "half"
    with pytest.raises(SceneError, match="geometry.symmetry"):
        parse({"model": "statistical", "geometry": {"dim": 1, "symmetry": "quarter"}})


def test_bad_mechanics_key_is_a_clear_error(tmp_path):
    f = tmp_path / "cem.toml"
    f.write_text('model = "chemo-electro-mechanical"\n[mechanics]\nboundary = "glued"\n')
    p = run_cli(["run", f, "--out", tmp_path / "o"])
    assert p.returncode == 2 and "mechanics.boundary" in p.stderr and "Traceback" not in p.stderr
