"""The command line explains itself: a description and an example in every --help, arguments
named for what they take, --version, "did you mean ...?" for typos, and every example that
a --help shows runs (outputs redirected into a temporary directory)."""

import re
import shlex
import tomllib

import pytest

from conftest import ROOT, run_cli
from gelfem.cli import COMMANDS


def _help(*args) -> str:
    p = run_cli([*args, "--help"])
    assert p.returncode == 0, p.stderr
    return p.stdout


def _examples(text: str) -> list[str]:
    """The command lines under "example:" / "examples:" in a help text."""
    found = []
    for block in re.findall(r"^examples?:\n((?:  gelfem .*\n?)+)", text, flags=re.M):
        found += [ln.strip() for ln in block.splitlines() if ln.strip()]
    return found


def test_top_level_help_lists_every_command_without_rst():
    text = _help()
    assert "``" not in text and "`" not in text
    listed = re.findall(r"^    (\w+)\s{2,}\S", text, flags=re.M)
    assert listed == list(COMMANDS)
    assert len(_examples(text)) >= 2 and "--version" in text


@pytest.mark.parametrize("name", list(COMMANDS))
def test_every_command_has_a_description_an_example_and_named_arguments(name):
    text = _help(name)
    usage, body = text.split("\n\n", 1)
    assert body.strip() and not body.startswith("positional")  # a description first
    examples = _examples(text)
    assert len(examples) == 1 and examples[0].startswith(f"gelfem {name} ")
    positional = "RUN_DIR" if name == "view" else "SCENE"
    assert re.search(rf"^  {positional}\s+\S", text, flags=re.M), text
    if COMMANDS[name][3] is not None:  # --out: what it takes and what it is
        metavar = COMMANDS[name][3][0]
        assert re.search(rf"^  --out {re.escape(metavar)}\s+\S", text, flags=re.M), text


def test_version_is_the_package_version():
    p = run_cli(["--version"])
    version = tomllib.loads((ROOT / "pyproject.toml").read_text())["project"]["version"]
    assert p.returncode == 0 and p.stdout.strip() == f"gelfem {version}"


@pytest.mark.parametrize(
    "args,hint",
    [
        (["rn", "demos/swelling.toml"], "did you mean 'run'?"),
        (["comapre", "demos/swelling.toml"], "did you mean 'compare'?"),
        (["check", "demos/swelling.toml", "--verbsoe"], "did you mean '--verbose'?"),
    ],
)
def test_typos_get_did_you_mean(args, hint):
    p = run_cli(args)
    assert p.returncode == 2 and hint in p.stderr and "Traceback" not in p.stderr
    assert p.stderr.strip().splitlines()[-1].startswith("gelfem: error:")


def test_every_example_in_the_help_runs(tmp_path):
    """In the order they first appear (the top level's run comes before its view); out/ is
    a temporary directory. Each exits 0 and writes what its help says."""
    texts = [_help()] + [_help(name) for name in COMMANDS]
    examples = list(dict.fromkeys(ex for t in texts for ex in _examples(t)))
    assert {ex.split()[1] for ex in examples} == set(COMMANDS)
    out = tmp_path / "out"
    for ex in examples:
        args = [a.replace("out/", f"{out}/") for a in shlex.split(ex)[1:]]
        p = run_cli(args, cwd=ROOT)
        assert p.returncode == 0, f"{ex}\n{p.stdout[-2000:]}\n{p.stderr[-2000:]}"
        if args[0] == "compare":  # the result table, one row per level asked for
            rows = [ln.split()[:2] for ln in p.stdout.splitlines()]
            assert ["level", "status"] in rows and ["statistical", "ran"] in rows
            assert ["electroneutral", "ran"] in rows
        if args[0] == "view":
            drew = r"drew c_Cl \[mol/m\^3\] at t = 3000 s \(the last of \d+ saved times\)"
            assert re.search(drew, p.stdout), p.stdout
    assert (out / "electroneutral" / "summary.json").is_file()
    assert (out / "electroneutral.png").stat().st_size > 0 and (out / "fixed_domain.msh").is_file()
    assert (out / "curves" / "statistical_curves.png").is_file()
    assert (out / "bench" / "work_precision.png").is_file()


def test_mesh_writes_under_out_by_default_not_into_meshes(tmp_path):
    before = sorted(p.name for p in (ROOT / "meshes").iterdir())
    scene = tmp_path / "tiny.toml"
    scene.write_text((ROOT / "demos" / "fixed_domain_1d.toml").read_text())
    p = run_cli(["mesh", scene], cwd=tmp_path)
    assert p.returncode == 0, p.stderr
    assert (tmp_path / "out" / "tiny.msh").stat().st_size > 0
    assert sorted(p.name for p in (ROOT / "meshes").iterdir()) == before
