"""Output directories and files: writable or creatable (checked at the start), locked by the
run that uses them (``.gelfem.lock`` holding its pid), cleared of an earlier run's files so
that a directory holds one run; summary.json written as strict JSON, atomically.
"""

from __future__ import annotations

import json
import math
import os
from dataclasses import dataclass
from pathlib import Path

from .scene import SceneError, usable_path

LOCK = ".gelfem.lock"
# what any gelfem command writes into its --out directory (removed before a new run)
RUN_FILES = (
    "summary.json",
    "history.csv",
    "history.png",
    "fields.png",
    "profiles.csv",
    "profiles.png",
    "swelling.png",
    "particles.png",
    "outline.png",
    "mesh.msh",
    "salt_curve.csv",
    "fixed_charge_curve.csv",
    "statistical_curves.png",
    "checkpoint.npz",
    "fields.xdmf",
    "fields.h5",
    "fields.xdmf.good",
    "fields.pvd",
    "particles.xdmf",
    "particles.h5",
    "particles3d.png",
    "particles3d.json",
    "view3d.png",
    "compare.csv",
    "compare.pvd",
    "figure7.png",
    "figure7.csv",
    "work_precision.csv",
    "work_precision.png",
    "stability.csv",
    "stability.png",
)
RUN_PATTERNS = (
    "fields.*",
    "fields*.vtu",
    "fields*.pvtu",
    "fields_from_*.pvd",  # the series of a resumed run
    "particles.*",
    "checkpoint*.tmp*",
    "summary.json.tmp*",
)


def _blocking_ancestor(path: Path) -> Path | None:
    """The nearest existing ancestor of ``path`` if it is not a directory."""
    for anc in path.parents:
        if anc.exists():
            return None if anc.is_dir() else anc
    return None


def _alive(pid: int) -> bool:
    try:
        os.kill(pid, 0)
    except ProcessLookupError:
        return False
    except PermissionError:
        return True
    return True


@dataclass
class OutDir:
    path: Path
    lock: Path | None = None

    def release(self) -> None:
        if self.lock is None:
            return
        try:
            if self.lock.read_text().strip() == str(os.getpid()):
                self.lock.unlink()
        except OSError:
            pass
        self.lock = None


def check_dir_text(out: str, key: str = "--out") -> Path:
    if out is None or not str(out).strip():
        raise SceneError(f"{key}: must name a directory, got an empty string")
    return Path(out)


def creatable(out: str, key: str = "--out") -> Path:
    """``out`` as an existing or newly made, writable directory (rank 0 only). Exit 2
    (SceneError naming ``key``) when it is a file, under a file, or cannot be made or written."""
    path = check_dir_text(out, key)
    usable_path(key, path)
    if path.exists() and not path.is_dir():
        raise SceneError(f"{key}: {path} exists and is not a directory")
    anc = _blocking_ancestor(path)
    if anc is not None:
        raise SceneError(f"{key}: {path} cannot be created: {anc} is a file")
    try:
        path.mkdir(parents=True, exist_ok=True)
    except OSError as err:
        raise SceneError(f"{key}: {path} cannot be created ({err.strerror})") from None
    probe = path / f".gelfem-probe-{os.getpid()}"
    try:
        probe.write_text("probe")
        probe.unlink()
    except OSError as err:
        raise SceneError(f"{key}: {path} is not writable ({err.strerror})") from None
    return path


def prepare(out: str, resume: bool = False, lock: bool = True) -> OutDir:
    """Make ``out`` a usable, locked run directory (rank 0 only). Exit 2 (SceneError) when it
    is a file, under a file, cannot be created or written, or is in use by another run."""
    path = creatable(out)
    od = OutDir(path)
    if lock:
        od.lock = _take_lock(path)
    try:
        for p in (path / n for n in RUN_FILES):  # exact names: a user's fields.old/ stays
            if p.is_dir():
                raise SceneError(f"--out: {p} is a directory; {p.name} cannot be written there")
        if resume:
            if not (path / "checkpoint.npz").is_file():
                raise SceneError(f"--resume: {path} holds no checkpoint.npz to continue from")
        else:
            clear_run_files(path)
    except BaseException:
        od.release()
        raise
    return od


def _take_lock(path: Path) -> Path:
    lock = path / LOCK
    for _ in range(2):
        try:
            fd = os.open(lock, os.O_CREAT | os.O_EXCL | os.O_WRONLY, 0o644)
        except FileExistsError:
            try:
                pid = int(lock.read_text().strip() or 0)
            except (OSError, ValueError):
                pid = 0
            if pid and pid != os.getpid() and _alive(pid):
                raise SceneError(
                    f"--out: {path} is in use by pid {pid} (another gelfem run); "
                    "wait for it or choose another directory"
                ) from None
            try:
                lock.unlink()  # stale: its run is gone
            except FileNotFoundError:
                pass
            continue
        except OSError as err:
            raise SceneError(f"--out: {path} is not writable ({err.strerror})") from None
        with os.fdopen(fd, "w") as fh:
            fh.write(f"{os.getpid()}\n")
        return lock
    raise SceneError(f"--out: {path}: could not take the lock {lock}")


def clear_run_files(path: Path) -> list[str]:
    """Remove what an earlier gelfem run wrote into ``path`` (nothing else)."""
    gone = []
    names = {path / n for n in RUN_FILES}
    for pattern in RUN_PATTERNS:
        names.update(path.glob(pattern))
    for p in sorted(names):
        if p.is_file() or p.is_symlink():
            try:
                p.unlink()
                gone.append(p.name)
            except OSError as err:
                raise SceneError(f"--out: cannot remove {p} of an earlier run ({err.strerror})") from None
    return gone


def check_file_target(out: str, suffix: str, also: str | None = None) -> Path:
    """``gelfem mesh --out FILE``: a file path (not a directory) with ``suffix``, its directory
    creatable and writable; ``also``: the suffix of a file written beside it (not a directory
    either)."""
    if out is None or not str(out).strip():
        raise SceneError(f"--out: must name a {suffix} file, got an empty string")
    path = Path(out)
    usable_path("--out", path)
    if path.is_dir():
        raise SceneError(f"--out: {path} is a directory; give a {suffix} file name")
    if path.suffix != suffix:
        raise SceneError(f"--out: {path} must end in {suffix}")
    if also and path.with_suffix(also).is_dir():
        raise SceneError(f"--out: {path.with_suffix(also)} is a directory; it is written beside {path.name}")
    anc = _blocking_ancestor(path)
    if anc is not None:
        raise SceneError(f"--out: {path} cannot be created: {anc} is a file")
    try:
        path.parent.mkdir(parents=True, exist_ok=True)
        probe = path.parent / f".gelfem-probe-{os.getpid()}"
        probe.write_text("probe")
        probe.unlink()
    except OSError as err:
        raise SceneError(f"--out: {path.parent} is not writable ({err.strerror})") from None
    return path


# ---------------------------------------------------------------- strict JSON
def strict(value, where: str = "", reasons: dict | None = None):
    """``value`` with every non-finite number replaced by null, the reason recorded in
    ``reasons[where]``; numpy scalars and tuples become plain JSON values."""
    reasons = {} if reasons is None else reasons
    if isinstance(value, dict):
        return {str(k): strict(v, f"{where}.{k}" if where else str(k), reasons) for k, v in value.items()}
    if isinstance(value, (list, tuple)):
        return [strict(v, f"{where}[{i}]", reasons) for i, v in enumerate(value)]
    if isinstance(value, bool) or value is None or isinstance(value, (str, int)):
        return value
    try:
        x = float(value)
    except (TypeError, ValueError):
        return str(value)
    if math.isfinite(x):
        return int(value) if hasattr(value, "dtype") and value.dtype.kind in "iu" else x
    reasons[where] = f"not a finite number ({x!r})"
    return None


def write_summary(path: Path, summary: dict) -> None:
    """summary.json: strict JSON (nulls where a value is not finite, ``null_reasons`` says
    why), written to a temporary file and renamed so that it is never half written."""
    reasons: dict = {}
    clean = strict(summary, "", reasons)
    if reasons:
        clean["null_reasons"] = reasons
    tmp = path.with_name(path.name + f".tmp{os.getpid()}")
    tmp.write_text(json.dumps(clean, indent=2, allow_nan=False) + "\n")
    os.replace(tmp, path)
