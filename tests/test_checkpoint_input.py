"""Issue 38 item 6: checkpoints are validated as input. An edited or damaged checkpoint.npz
(its meta rewritten as a user or a crash might) exits 2 with one line naming what is wrong,
before any work; t = NaN or t = -5 no longer resume to a 'complete' run; a truncated
fields.h5 is refused in one line (as a cut fields.xdmf without its good copy), not an HDF5
traceback."""

from __future__ import annotations

import io
import json
import zipfile

import numpy as np
import pytest

from hostile import cli, one_error_line
from tiny import CE_1D, DE_2D


def _stopped_run(tmp_path, monkeypatch, text, fault):
    """A run stopped after a checkpoint (the fault switch ends it), its scene file and out."""
    f = tmp_path / "s.toml"
    f.write_text(text)
    out = tmp_path / "o"
    monkeypatch.setenv("GELFEM_FAULTS", fault)
    rc, _, err = cli("run", f, "--out", out)
    monkeypatch.delenv("GELFEM_FAULTS")
    assert rc == 3 and (out / "checkpoint.npz").is_file(), err
    return f, out


@pytest.fixture(scope="module")
def stopped(tmp_path_factory):
    """(scene file, out) of a field run and of a DE run stopped after a checkpoint; each test
    edits a copy."""
    mp = pytest.MonkeyPatch()
    try:
        field = _stopped_run(tmp_path_factory.mktemp("field"), mp, CE_1D, "newton:12")
        de = _stopped_run(tmp_path_factory.mktemp("de"), mp, DE_2D, "collective:6")
    finally:
        mp.undo()
    return {"field": field, "de": de}


def _edit(path, meta_change=None, drop=()):
    with np.load(path) as z:
        arrays = {k: z[k] for k in z.files}
    meta = json.loads(bytes(arrays.pop("meta")).decode())
    if meta_change is not None:
        meta = meta_change(meta)
    for k in drop:
        arrays.pop(k)
    arrays["meta"] = np.frombuffer(json.dumps(meta).encode(), dtype=np.uint8)
    buf = io.BytesIO()
    np.savez(buf, **arrays)
    path.write_bytes(buf.getvalue())


def _copy(src, dst):
    import shutil

    shutil.copytree(src, dst)
    return dst


def _with(key, value):
    def change(meta):
        meta[key] = value
        return meta

    return change


def _without(key):
    def change(meta):
        meta.pop(key)
        return meta

    return change


CASES = [
    ("field", _without("scene"), (), "its scene is missing or not a table"),
    ("field", _with("scene", [1, 2]), (), "its scene is missing or not a table"),
    ("field", _with("rows", [["a", "b"]]), (), "rows are not a table of numbers"),
    ("field", _with("t", float("nan")), (), "t = nan is not a time in [0, time.end = 2 s]"),
    ("field", _with("t", -5.0), (), "t = -5.0 is not a time in [0, time.end = 2 s]"),
    ("field", _with("steps", 2.5), (), "steps = 2.5 is not an integer >= 0"),
    ("field", _with("dt", "x"), (), "dt = x is not a finite number > 0"),
    ("field", None, ("w",), "array w is missing or not finite numbers"),
    ("de", _with("energy", None), (), "energy = None is not a number"),
    ("de", None, ("state_v",), "array state_v is missing"),
    ("de", _with("snaps", {"0": 0.0, "99": 1.0}), (), "array snap99_x is missing"),
]


@pytest.mark.parametrize("kind, change, drop, message", CASES)
def test_a_damaged_checkpoint_exits_2_naming_what_is_wrong(kind, change, drop, message, stopped, tmp_path):
    f, src = stopped[kind]
    out = _copy(src, tmp_path / "o")
    _edit(out / "checkpoint.npz", change, drop)
    rc, _, err = cli("run", f, "--out", out, "--resume")
    line = one_error_line(err)
    assert rc == 2 and "checkpoint.npz is damaged: " + message in line, line
    assert "run again without --resume" in line


def test_a_checkpoint_that_is_not_a_zip_exits_2(stopped, tmp_path):
    f, src = stopped["field"]
    out = _copy(src, tmp_path / "o")
    data = (out / "checkpoint.npz").read_bytes()
    (out / "checkpoint.npz").write_bytes(data[: len(data) // 3])
    rc, _, err = cli("run", f, "--out", out, "--resume")
    assert rc == 2 and "is not a readable checkpoint" in one_error_line(err)
    assert not zipfile.is_zipfile(out / "checkpoint.npz")


def test_a_truncated_fields_h5_is_refused_in_one_line(stopped, tmp_path):
    """(was HDF5's RuntimeError traceback 'Failed to create/open HDF5 file (append mode)')"""
    f, src = stopped["field"]
    out = _copy(src, tmp_path / "o")
    h5 = out / "fields.h5"
    h5.write_bytes(h5.read_bytes()[: h5.stat().st_size // 2])
    rc, _, err = cli("run", f, "--out", out, "--resume")
    lines = [ln for ln in err.splitlines() if ln.startswith("gelfem:")]
    assert rc == 3 and len(lines) == 1 and "Traceback" not in err, err
    assert "fields.h5 is cut short" in lines[0] and "move fields.xdmf and fields.h5 away" in lines[0]
    for name in ("fields.xdmf", "fields.h5", "fields.xdmf.good"):  # as the line says
        (out / name).unlink()
    rc, _, err = cli("run", f, "--out", out, "--resume")
    assert rc == 0, err
