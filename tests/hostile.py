"""Shared helpers for the hostile-input tests: the command line in-process, scene texts."""

from __future__ import annotations

import contextlib
import io

from conftest import ROOT

DEMOS = ROOT / "demos"
BASE_1D = (DEMOS / "fixed_domain_1d.toml").read_text()
STATISTICAL = (DEMOS / "statistical.toml").read_text()
FIBER = (DEMOS / "fiber.toml").read_text()
BASE_2D = (DEMOS / "fixed_domain.toml").read_text()


def cli(*argv) -> tuple[int, str, str]:
    """gelfem.cli.main in this process: (exit status, stdout, stderr). Any exception that
    escapes (a traceback for the user) fails the calling test."""
    from gelfem.cli import main

    out, err = io.StringIO(), io.StringIO()
    with contextlib.redirect_stdout(out), contextlib.redirect_stderr(err):
        try:
            rc = main([str(a) for a in argv])
        except SystemExit as e:  # argparse
            rc = e.code
    return rc, out.getvalue(), err.getvalue()


def check_scene(path, d: dict) -> tuple[int, str]:
    """``gelfem check`` of the scene dict ``d`` written as TOML to ``path``: (status, stderr)."""
    from conftest import scene_toml

    path.write_text(scene_toml(d))
    rc, _, err = cli("check", path)
    return rc, err


def one_error_line(err: str) -> str:
    """The single 'gelfem: error: ...' line of stderr (asserts there is exactly one line)."""
    lines = [ln for ln in err.splitlines() if ln.strip()]
    assert len(lines) == 1, err
    assert lines[0].startswith("gelfem: error: "), err
    assert "Traceback" not in err
    return lines[0]


def replace(text: str, old: str, new: str) -> str:
    assert old in text, old
    return text.replace(old, new, 1)
