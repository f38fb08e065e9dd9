"""Writing output files so that a failure (a full disk, an I/O error) ends a run cleanly: one
:class:`OutputFailure` naming the file and the space left, raised on every rank together
(no rank left waiting in a collective), the files written before it left as they were.

Every file gelfem writes goes through :func:`writing` (or :class:`CsvLog` and
:func:`savefig`, built on it); that is also where ``gelfem.faults`` injects its write
failures. With ``comm`` (the ranks that all pass the same write, be it collective like HDF5
or done by rank 0 alone) a failure is agreed after the write, so that every rank raises
(and an injected fault before it, so that no rank enters a collective write alone). Rows
that rank 0 alone writes during a parallel run (history, profiles) and pictures are not
agreed one by one: a failure there is kept (:func:`defer`) and raised on every rank at the
next slab boundary (``stop.requested``, which agrees anyway) or when the run is over
(:func:`raise_pending`), so that the ranks writing nothing go on in step meanwhile.
"""

from __future__ import annotations

import csv
import errno
import os
import re
import shutil
from contextlib import contextmanager
from pathlib import Path

from . import faults
from .collective import allgather
from .errors import RunFailure

_STATE: dict = {"depth": 0, "pending": None, "expected": None}


class OutputFailure(RunFailure):
    """A file of the run could not be written; the message names it and the space left."""


def _size(b: float) -> str:
    return f"{b / 1e9:.3g} GB" if b >= 1e9 else f"{b / 1e6:.3g} MB" if b >= 1e6 else f"{b / 1e3:.3g} kB"


def free_bytes(path: Path) -> float | None:
    """Bytes free to this user on the file system of ``path`` (or its nearest ancestor)."""
    for p in (Path(path), *Path(path).parents):
        try:
            st = os.statvfs(p)
            return float(st.f_bavail * st.f_frsize)
        except OSError:
            continue
    return None


def expect(total: float | None) -> None:
    """The run's estimated output in bytes (said when the disk is full)."""
    _STATE["expected"] = total


def describe(path: Path, err: BaseException) -> str:
    """One line: the file, what went wrong, the space free there and the space the run needs."""
    if isinstance(err, OutputFailure):
        return str(err)
    what = err.strerror if isinstance(err, OSError) and err.strerror else (str(err).splitlines() or [""])[0]
    text = f"cannot write {path}: {what or type(err).__name__}"
    free = free_bytes(Path(path).parent)
    full = isinstance(err, OSError) and err.errno == errno.ENOSPC
    if free is not None and (full or free < 1e6):
        need = _STATE["expected"]
        text += f" ({_size(free)} free there" + (f"; the run's output needs ~{_size(need)})" if need else ")")
    if (Path(path).parent / "checkpoint.npz").is_file():
        text += "; its checkpoint is kept: free space, then continue with --resume"
    return text


def _agree(comm, err: str | None, label: str) -> None:
    """Raise OutputFailure on every rank of ``comm`` when ``err`` is set on any (collective)."""
    if comm is not None and comm.size > 1:
        err = next((e for e in allgather(comm, err, label) if e), None)
    if err:
        raise OutputFailure(err)


HDF5_LIB = re.compile(r"libhdf5(_openmpi|_mpich|_serial)?\.so[.0-9]*")


def quiet_hdf5() -> None:
    """Keep the HDF5 library's own error stack (HDF5-DIAG, ~30 lines to stderr) out of the
    output once dolfinx has loaded it: a failed write is said in one line (its message)."""
    if _STATE.get("hdf5_quiet"):
        return
    try:
        with open("/proc/self/maps") as fh:
            libs = [ln.split()[-1] for ln in fh if "libhdf5" in ln]
        lib = next((p for p in libs if HDF5_LIB.fullmatch(Path(p).name)), None)
        if lib is None:
            return  # not loaded yet
        import ctypes

        ctypes.CDLL(lib).H5Eset_auto2(ctypes.c_int64(0), None, None)  # H5E_DEFAULT, no printer
        _STATE["hdf5_quiet"] = True
    except (OSError, AttributeError):
        _STATE["hdf5_quiet"] = True  # not Linux, or no such library: nothing to quieten


@contextmanager
def writing(path, comm=None):
    """Around the write of ``path``: an injected fault (``gelfem.faults``) or an OSError /
    RuntimeError (HDF5) becomes OutputFailure; with ``comm``, on every rank together. A
    ``writing`` inside another one only writes (the outer one counts and agrees)."""
    if _STATE["depth"]:
        yield
        return
    path = Path(path)
    err = None
    quiet_hdf5()
    _STATE["depth"] += 1
    try:
        try:
            faults.write(path.name)
        except OSError as e:
            err = describe(path, e)
        if faults.active() or comm is None or comm.size == 1:  # (no real failure before the write)
            _agree(comm, err, "write agreement")
        try:
            yield
        except RunFailure:
            raise
        except (OSError, RuntimeError) as e:
            if comm is None or comm.size == 1:
                raise OutputFailure(describe(path, e)) from None
            err = describe(path, e)
    finally:
        _STATE["depth"] -= 1
    _agree(comm, err, "write agreement")


def savefig(fig, path, dpi: int = 110) -> None:
    """A picture: written, or (full disk) its partial file removed and the failure kept for
    :func:`raise_pending`, so that the other ranks' work goes on in step."""
    try:
        with writing(path):
            fig.savefig(path, dpi=dpi)
    except OutputFailure as err:
        Path(path).unlink(missing_ok=True)
        defer(err)


def defer(err: OutputFailure) -> None:
    """Keep the first failure of a write that only this rank made, for later."""
    if _STATE["pending"] is None:
        _STATE["pending"] = str(err)


def pending() -> bool:
    return _STATE["pending"] is not None


def raise_pending(comm=None) -> None:
    """Raise (on every rank of ``comm``: collective) the first failure kept by :func:`defer`."""
    err, _STATE["pending"] = _STATE["pending"], None
    _agree(comm, err, "deferred write failure")


def clear_pending() -> None:
    _STATE["pending"] = None


class CsvLog:
    """A CSV file written by rank 0 of ``comm`` row by row and flushed after each, so that a
    stopped run leaves a readable file (``path = None``: nothing written). A row that cannot
    be written raises OutputFailure on every rank; the file is then left as it is."""

    def __init__(self, path: Path | None, header, comm=None, fmt=None):
        self.path, self.comm, self.fh = path, comm, None
        self.fmt = fmt or (lambda v: f"{v:.10g}" if isinstance(v, float) else v)
        self.broken = False
        if path is None or (comm is not None and comm.rank != 0):
            return
        self._write(lambda: self._open(header))

    def _open(self, header) -> None:
        self.fh = open(self.path, "w", newline="")
        self.w = csv.writer(self.fh)
        self.w.writerow(header)
        self.fh.flush()

    def _write(self, action) -> None:
        """One process writes: a failure is raised at once when it runs alone, else kept for
        every rank (``defer``); the file is then written no more."""
        try:
            with writing(self.path):
                action()
        except OutputFailure as err:
            self.broken = True
            if self.comm is None or self.comm.size == 1:
                raise
            defer(err)

    def add(self, row) -> None:
        self.rows([row])

    def rows(self, rows) -> None:
        if self.fh is None or self.broken:
            return
        self._write(lambda: self._rows(rows))

    def _rows(self, rows) -> None:
        self.w.writerows([[self.fmt(v) for v in row] for row in rows])
        self.fh.flush()

    def close(self) -> None:
        """Close (a file whose last write failed loses only that unwritten row)."""
        if self.fh is not None:
            try:
                self.fh.close()
            except OSError:
                pass
            self.fh = None


def copy_whole(src: Path, dst: Path) -> None:
    """``dst`` becomes a copy of ``src``, written beside it and renamed (never half written)."""
    tmp = dst.with_name(dst.name + ".tmp")
    try:
        shutil.copyfile(src, tmp)
        os.replace(tmp, dst)
    except BaseException:
        tmp.unlink(missing_ok=True)
        raise


HDF5_SIGNATURE = b"\x89HDF\r\n\x1a\n"


def hdf5_cut_short(path: Path) -> bool:
    """Whether an HDF5 file is shorter than the end-of-file address its superblock records
    (a kill or a full disk while it was written; HDF5 then refuses to open it). Read from
    the superblock (versions 0-3, at offset 0), without h5py."""
    with open(path, "rb") as fh:
        head = fh.read(96)
        size = fh.seek(0, 2)
    if head[:8] != HDF5_SIGNATURE:
        return True  # not HDF5, or cut inside its signature
    version = head[8]
    if version in (0, 1):
        width, at = head[13], 24 + (4 if version == 1 else 0)
        eof_at = at + 2 * width  # base address, free-space address, end-of-file address
    else:
        width = head[9]
        eof_at = 12 + 2 * width  # base address, extension address, end-of-file address
    if len(head) < eof_at + width:
        return True
    eof = int.from_bytes(head[eof_at : eof_at + width], "little")
    return size < eof
