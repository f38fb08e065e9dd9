"""A truss lattice as a LAMMPS run (Debian's `lammps` package, binary `lmp`): the data file
(atom_style bond, bond_style harmonic with K = k_a/2, so E = K (l - r0)^2 is the truss's
k_a/2 (l - L_rest)^2), an NVE velocity-Verlet input, and the run's loop time and final
positions. Used by demos/benchmark_de.py (steps/s side by side) and by the tests (the same
trajectory as gelfem's truss mode). LAMMPS keeps one (K, r0) per bond type: bond_types
groups the springs and gives the values both codes then use, identical to the last bit."""

from __future__ import annotations

import os
import re
import shutil
import subprocess
from pathlib import Path

import numpy as np

from .truss import TrussSet

BINARIES = ("lmp", "lmp_serial", "lmp_mpi")


def binary() -> str | None:
    """Path of the LAMMPS executable, or None when LAMMPS is not installed."""
    for name in BINARIES:
        path = shutil.which(name)
        if path:
            return path
    return None


def bond_types(ka: np.ndarray, rest: np.ndarray, digits: int = 10):
    """(type per spring, k_a per type, rest length per type): springs whose k_a and rest
    length agree to ``digits`` significant digits share a type; a type's values are those
    of its first spring."""

    def key(v):
        scale = np.abs(v).max() or 1.0
        return np.round(v / scale * 10.0**digits).astype(np.int64)

    _, first, kind = np.unique(
        np.column_stack([key(ka), key(rest)]), axis=0, return_index=True, return_inverse=True
    )
    kind = kind.ravel()
    return kind, ka[first], rest[first]


def write_data(path, t: TrussSet, x: np.ndarray, mass: float, ka_type, rest_type, kind):
    """LAMMPS data file of the springs ``t`` at positions ``x`` (one atom type of ``mass``)."""
    n = len(x)
    lo, hi = x.min(axis=0), x.max(axis=0)
    pad = 0.5 * float(np.max(hi - lo))
    g = "%.17g"
    lines = [
        "LAMMPS data file: gelfem truss lattice",
        "",
        f"{n} atoms",
        "1 atom types",
        f"{len(t.i)} bonds",
        f"{len(ka_type)} bond types",
        "",
    ]
    for a, name in enumerate("xyz"):
        if a < t.dim:
            lines.append(f"{g % (lo[a] - pad)} {g % (hi[a] + pad)} {name}lo {name}hi")
        else:
            lines.append(f"{g % -pad} {g % pad} zlo zhi")
    lines += ["", "Masses", "", f"1 {g % mass}", "", "Bond Coeffs # harmonic", ""]
    lines += [f"{k + 1} {g % (0.5 * ka_type[k])} {g % rest_type[k]}" for k in range(len(ka_type))]
    xyz = np.zeros((n, 3))
    xyz[:, : t.dim] = x
    ids = np.arange(1, n + 1)
    atoms = np.column_stack([ids, np.ones(n), np.ones(n), xyz])
    bonds = np.column_stack([np.arange(1, len(t.i) + 1), kind + 1, t.i + 1, t.j + 1])
    with open(path, "w") as fh:
        fh.write("\n".join(lines) + "\n\nAtoms # bond\n\n")
        np.savetxt(fh, atoms, fmt=["%d", "%d", "%d", g, g, g])
        fh.write("\nBonds\n\n")
        np.savetxt(fh, bonds, fmt="%d")


def input_script(dim: int, dt: float, steps: int, skin: float, dump: str | None) -> str:
    """NVE velocity Verlet of the bonds alone (no pair style), thermo only at the ends."""
    boundary = "s s p" if dim == 2 else "s s s"
    out = [
        "units si",
        f"dimension {dim}",
        f"boundary {boundary}",
        "atom_style bond",
        "bond_style harmonic",
        "read_data lattice.data",
        f"neighbor {skin:.17g} bin",
        "neigh_modify every 1 delay 0 check yes",
        "fix 1 all nve",
        f"timestep {dt:.17g}",
        "thermo_style custom step pe ke",
        f"thermo {steps}",
        "thermo_modify format float %.17g",
        f"run {steps}",
    ]
    if dump:
        out.append(f"write_dump all custom {dump} id x y z modify sort id format float %.17g")
    return "\n".join(out) + "\n"


def _lammps(exe: str, work: Path, timeout: float) -> str:
    """Run LAMMPS on ``work``/in.lammps (one thread, MPI as root); its log."""
    env = dict(
        os.environ,
        OMP_NUM_THREADS="1",
        OMPI_ALLOW_RUN_AS_ROOT="1",
        OMPI_ALLOW_RUN_AS_ROOT_CONFIRM="1",
        OMPI_MCA_btl_tcp_if_include="lo",
    )
    cmd = [exe, "-in", "in.lammps", "-log", "log.lammps", "-screen", "none", "-nocite"]
    p = subprocess.run(cmd, check=False, cwd=work, env=env, capture_output=True, text=True, timeout=timeout)
    log = (work / "log.lammps").read_text() if (work / "log.lammps").exists() else ""
    if p.returncode != 0:
        raise RuntimeError(f"LAMMPS failed ({p.returncode}): {(log + p.stdout + p.stderr)[-1500:]}")
    return log


def run(
    t: TrussSet,
    x: np.ndarray,
    mass: float,
    rest: np.ndarray,
    dt: float,
    steps: int,
    workdir,
    dump: bool = True,
    timeout: float = 600.0,
) -> dict:
    """Run LAMMPS on the springs from positions x at rest (zero velocities) for ``steps``
    steps of ``dt``; returns loop_time (s, LAMMPS's own wall time of the steps), cpu_time
    (the loop's CPU time, from LAMMPS's "% CPU use"), pe (final
    bond energy) and x (final positions, when ``dump``). ``rest`` and t.ka must already be
    one value per bond type (see bond_types)."""
    exe = binary()
    if exe is None:
        raise FileNotFoundError("LAMMPS (lmp) is not installed")
    work = Path(workdir)
    work.mkdir(parents=True, exist_ok=True)
    kind, ka_type, rest_type = bond_types(t.ka, rest)
    if not (np.array_equal(ka_type[kind], t.ka) and np.array_equal(rest_type[kind], rest)):
        raise ValueError("lammps.run: k_a and rest lengths must be one value per bond type (use bond_types)")
    write_data(work / "lattice.data", t, x, mass, ka_type, rest_type, kind)
    # the skin: larger than any displacement, so LAMMPS never rebuilds its bond lists
    skin = float(np.ptp(x, axis=0).max())
    (work / "in.lammps").write_text(input_script(t.dim, dt, steps, skin, "final.dump" if dump else None))
    log = _lammps(exe, work, timeout)
    loop = re.search(r"Loop time of ([0-9.eE+-]+) on (\d+) procs for (\d+) steps", log)
    thermo = re.findall(rf"^\s*{steps}\s+(\S+)\s+(\S+)\s*$", log, re.MULTILINE)
    cpu = re.search(r"([0-9.]+)% CPU use", log)  # CPU time / wall time of the loop
    res = {
        "loop_time": float(loop.group(1)),
        "procs": int(loop.group(2)),
        "cpu_time": float(loop.group(1)) * float(cpu.group(1)) / 100.0 if cpu else float("nan"),
        "pe": float(thermo[-1][0]) if thermo else float("nan"),
        "log": log,
    }
    if dump:
        rows = np.loadtxt(work / "final.dump", skiprows=9)
        res["x"] = rows[np.argsort(rows[:, 0]), 1 : 1 + t.dim]
    return res
