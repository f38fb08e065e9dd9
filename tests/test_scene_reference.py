"""Issue 32 item 8: the scene reference is generated from the scene's definitions (one
source of truth) and the committed page demos/scene-reference.md is its output."""

import dataclasses

from conftest import ROOT, run_cli
from gelfem import reference, scene_spec


def test_every_scene_key_has_its_documentation_and_unit():
    for name, cls in (*scene_spec.SECTIONS.items(), ("species", scene_spec.Species)):
        for f in dataclasses.fields(cls):
            assert f.metadata.get("doc"), f"{name}.{f.name} has no doc"
            assert "unit" in f.metadata, f"{name}.{f.name} has no unit"
    # the validators' bounds are the definitions' (old texts kept: messages unchanged)
    assert scene_spec.BOUNDS["gel.fixed_charge"] == (0.0, 1e5, "mol/m^3 (pure water is 5.5e4 mol/m^3)")
    assert scene_spec.INT_BOUNDS["time.max_slabs"] == (1, 10**7)


def test_reference_names_every_key_default_unit_and_group():
    text = reference.markdown()
    for name, cls in scene_spec.SECTIONS.items():
        assert f"## [{name}]" in text
        for f in dataclasses.fields(cls):
            assert f"| `{f.name}` |" in text
    assert "| `fixed_charge` | 2 | mol/m^3 | [0, 100000] |" in text
    for group, tag in (
        ("gel", 1),
        ("bath", 2),
        ("interface", 11),
        ("outer", 12),
        ("symmetry", 13),
        ("surface", 12),
    ):
        assert f"| {group} | {tag} |" in text


def test_committed_page_is_the_commands_output():
    p = run_cli(["scene-reference"], timeout=120)
    assert p.returncode == 0 and p.stderr == "", p.stderr
    page = (ROOT / "demos" / "scene-reference.md").read_text()
    assert p.stdout == page, (
        "demos/scene-reference.md is stale: gelfem scene-reference > demos/scene-reference.md"
    )
