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

from .outfile import writing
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


def _pid_max() -> int:
    try:
        return int(Path("/proc/sys/kernel/pid_max").read_text())
    except (OSError, ValueError):  # pragma: no cover - not Linux
        return 2**22


def _alive(pid: int) -> bool:
    """Whether process ``pid`` exists (a pid beyond the system's largest cannot)."""
    if not 0 < pid <= _pid_max():
        return False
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


# names written per output step (VTK pieces of a deforming level's fields.pvd series): a
# directory of such a name is refused like one at an exact name
STEP_PATTERNS = ("fields*.vtu", "fields*.pvtu")


def prepare(
    out: str, resume: bool = False, lock: bool = True, key: str = "--out", need: float = 0.0
) -> OutDir:
    """Make ``out`` a usable, locked run directory (rank 0 only; the command line and the
    API alike). Exit 2 (SceneError naming ``key``) when it is a file, under a file, cannot be
    created or written, has a directory where the run writes a file, is in use by another
    run, or has clearly less free space than the run's ``need`` (bytes)."""
    path = creatable(out, key)
    od = OutDir(path)
    if lock:
        od.lock = _take_lock(path, key)
    try:
        _no_directories_at_output_names(path, key)
        if resume:
            if not (path / "checkpoint.npz").is_file():
                raise SceneError(f"--resume: {path} holds no checkpoint.npz to continue from")
        else:
            clear_run_files(path)
        _room_for(path, need, key)
    except BaseException:
        od.release()
        raise
    return od


def _no_directories_at_output_names(path: Path, key: str) -> None:
    for p in (path / n for n in RUN_FILES):  # exact names: a user's fields.old/ stays
        if p.is_dir():
            raise SceneError(f"{key}: {p} is a directory; {p.name} cannot be written there")
    for pattern in STEP_PATTERNS:
        for p in sorted(path.glob(pattern)):
            if p.is_dir():
                raise SceneError(
                    f"{key}: {p} is a directory; the run writes files named {pattern} there (remove it)"
                )


def _room_for(path: Path, need: float, key: str) -> None:
    """Refuse a run whose output clearly does not fit (the estimate is rough: refused only
    beyond twice the free space)."""
    from .outfile import free_bytes

    free = free_bytes(path)
    if need and free is not None and need > 2 * free:
        raise SceneError(
            f"{key}: {path} has {free / 1e6:.3g} MB free, the run's output needs ~{need / 1e6:.3g} MB "
            "(output.every, output.xdmf, the mesh size); free space or choose another directory"
        )


def _lock_holder(lock: Path, key: str) -> int:
    """The pid in an existing lock file (0: none written yet, or provably not a process);
    exit 2 naming the file when it is not gelfem's lock (a directory, other text)."""
    if lock.is_symlink() or (lock.exists() and not lock.is_file()):
        raise SceneError(f"{key}: {lock} is not gelfem's lock file (a directory or other kind); remove it")
    try:
        with open(lock, "rb") as fh:
            text = fh.read(64).decode(errors="replace").strip()
    except FileNotFoundError:
        return 0  # released meanwhile
    except OSError as err:
        raise SceneError(f"{key}: {lock} cannot be read ({err.strerror}); remove it") from None
    if not text.isdigit():  # (gelfem writes its pid whole: an empty lock is not gelfem's either)
        raise SceneError(
            f"{key}: {lock} holds {text[:20]!r}, not a gelfem run's pid; remove it if no run uses it"
        )
    return int(text)  # beyond the largest pid: provably stale (_alive)


def _take_lock(path: Path, key: str = "--out") -> Path:
    lock = path / LOCK
    for _ in range(2):
        try:
            _create_lock(lock)
        except FileExistsError:
            pid = _lock_holder(lock, key)
            if pid and pid != os.getpid() and _alive(pid):
                raise SceneError(
                    f"{key}: {path} is in use by pid {pid} (another gelfem run); "
                    "wait for it or choose another directory"
                ) from None
            try:
                lock.unlink()  # stale: its run is gone (or its pid cannot be a process)
            except FileNotFoundError:
                pass
            except OSError as err:
                raise SceneError(f"{key}: the stale lock {lock} cannot be removed ({err.strerror})") from None
            continue
        except OSError as err:
            raise SceneError(f"{key}: {path} is not writable ({err.strerror})") from None
        return lock
    raise SceneError(f"{key}: {path}: could not take the lock {lock}")


def _create_lock(lock: Path) -> None:
    """The lock file holding this pid, made whole at once (a hard link of a file written
    beside it; FileExistsError when another run holds it), never seen empty."""
    tmp = lock.with_name(f"{lock.name}.{os.getpid()}")
    try:
        tmp.write_text(f"{os.getpid()}\n")
        try:
            os.link(tmp, lock)
            return
        except FileExistsError:
            raise
        except OSError:  # a file system without hard links: create it exclusively
            pass
        fd = os.open(lock, os.O_CREAT | os.O_EXCL | os.O_WRONLY, 0o644)
        with os.fdopen(fd, "w") as fh:
            fh.write(f"{os.getpid()}\n")
    finally:
        tmp.unlink(missing_ok=True)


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
    try:
        with writing(path):
            tmp.write_text(json.dumps(clean, indent=2, allow_nan=False) + "\n")
            os.replace(tmp, path)
    finally:
        tmp.unlink(missing_ok=True)
