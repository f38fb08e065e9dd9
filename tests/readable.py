"""Whether every file a run left is readable by the tools a user opens it with (tests only):
JSON, CSV, the checkpoint, XDMF with every HDF5 dataset it points to, VTK XML, Gmsh, PNG."""

from __future__ import annotations

import csv
import json
import xml.etree.ElementTree as ET
from pathlib import Path

import numpy as np


def _xdmf(path: Path) -> None:
    import h5py

    root = ET.parse(path).getroot()
    assert root.find("Domain") is not None, "no Domain"
    for item in root.iter("DataItem"):
        if item.get("Format") != "HDF":
            continue
        name, _, dataset = item.text.strip().partition(":")
        with h5py.File(path.parent / name, "r") as h5:
            h5[dataset][()]


def _png(path: Path) -> None:
    data = path.read_bytes()
    assert data[:8] == b"\x89PNG\r\n\x1a\n" and data.rstrip()[-8:-4] == b"IEND", "not a whole PNG"


def _one(path: Path) -> None:
    name, suffix = path.name, path.suffix
    if suffix == ".json":
        json.loads(path.read_text())
    elif suffix == ".csv":
        with open(path, newline="") as fh:
            list(csv.reader(fh))
    elif suffix == ".npz":
        with np.load(path) as z:
            json.loads(bytes(z["meta"]).decode())
            [z[k] for k in z.files]
    elif suffix == ".xdmf":
        _xdmf(path)
    elif suffix == ".h5":
        import h5py

        with h5py.File(path, "r"):
            pass
    elif suffix in (".pvd", ".pvtu", ".vtu", ".good"):
        ET.parse(path)
    elif suffix == ".png":
        _png(path)
    elif suffix == ".msh":
        import meshio

        meshio.read(str(path), file_format="gmsh")
    elif "tmp" in name:
        raise AssertionError("a temporary file was left")


def unreadable(out: Path) -> dict[str, str]:
    """{file name: why} for every file of ``out`` that cannot be read (empty: all good)."""
    bad = {}
    for path in sorted(Path(out).iterdir()):
        if path.is_file() and not path.name.startswith(".gelfem"):
            try:
                _one(path)
            except Exception as err:  # any reader's failure is the finding
                bad[path.name] = f"{type(err).__name__}: {err}"[:200]
    return bad
