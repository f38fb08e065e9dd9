"""Issue 38 item 5: valid edge values run. An uncharged gel (gel.fixed_charge = 0) runs on
every level (chemo-electro-mechanical divided by it at the start, the discrete elements
after the whole run); discrete.chem_steps = 1 reaches time.end (it stopped at 1e-4 of it)."""

from __future__ import annotations

import json
import math
import re

import pytest

from hostile import cli, replace
from tiny import SCENES


def _with_uncharged_gel(text: str) -> str:
    if re.search(r"^fixed_charge = ", text, re.M):
        return re.sub(r"^fixed_charge = [^\n]*$", "fixed_charge = 0.0", text, flags=re.M)
    if "[gel]\n" in text:
        return text.replace("[gel]\n", "[gel]\nfixed_charge = 0.0\n", 1)
    return text + "[gel]\nfixed_charge = 0.0\n"


@pytest.mark.parametrize("level", list(SCENES))
def test_an_uncharged_gel_runs_on_every_level(level, tmp_path):
    f = tmp_path / "s.toml"
    f.write_text(_with_uncharged_gel(SCENES[level]))
    rc, _, err = cli("run", f, "--out", tmp_path / "o")
    assert rc == 0, err[-3000:]
    s = json.loads((tmp_path / "o" / "summary.json").read_text())
    assert s["status"] == "complete" and "null_reasons" not in s, s.get("null_reasons")
    assert all(math.isfinite(v) for v in s["gel_center"].values())


def test_one_chemical_step_reaches_the_end(tmp_path):
    f = tmp_path / "s.toml"
    f.write_text(replace(SCENES["discrete-element"], "chem_steps = 8", "chem_steps = 1"))
    rc, _, err = cli("run", f, "--out", tmp_path / "o")
    assert rc == 0, err[-3000:]
    s = json.loads((tmp_path / "o" / "summary.json").read_text())
    assert s["status"] == "complete" and s["final_time"] == 100.0 and s["steps"] == 1
