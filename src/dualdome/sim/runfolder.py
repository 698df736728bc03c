"""A run's output folder: checked before any work, owned by one live run, replaced cleanly.

* :meth:`RunFolder.check` refuses, before anything is computed or written, a folder that is
  a file, not empty without ``--force``, or not writable (a read-only file system, no
  permission): one line naming ``--out``.
* :meth:`RunFolder.claim` makes the folder and takes an exclusive lock on
  ``.dualdome-run.lock`` inside it (``fcntl.flock``) for the run's lifetime. A second live
  run aimed at the same folder is refused with one line naming the holder's process id; the
  lock of a run that was killed is released by the kernel with its process, so the next run
  takes it over. The lock file is removed when the run ends. Only then are the old outputs
  removed (``--force``).
* The log is written in place (it must stay readable up to its last flush if the run is
  killed); the report, replay and CSV files are written to ``NAME.part`` and renamed into
  place, so a reader never sees half of one. With the lock, no second run can write into the
  folder meanwhile, so a reader never sees a mix of two runs either. :func:`write_replacing`
  does that, and removes the ``.part`` when the write fails (a full disk) or is interrupted
  (SIGINT/SIGTERM).
"""

from __future__ import annotations

import errno
import fcntl
import os
import shutil
import tempfile
from pathlib import Path

from ..errors import DualdomeInputError, LogWriteError

LOCK_NAME = ".dualdome-run.lock"


class RunFolder:
    """The output folder ``path`` of one run; ``outputs`` are the names a run replaces, which an
    earlier run's files may only be replaced with ``force``."""

    def __init__(self, path: Path, outputs: tuple[str, ...], *, force: bool = False):
        self.path = Path(path)
        self.outputs = outputs
        self.force = force
        self._lock_fd: int | None = None

    def _contents(self) -> list[Path]:
        return [p for p in self.path.iterdir() if p.name != LOCK_NAME]

    def check(self) -> None:
        """Refuse a folder this run could not own; writes nothing."""
        out = self.path
        if out.exists() and not out.is_dir():
            raise DualdomeInputError(f"--out: {out} exists and is not a folder")
        if out.is_dir():
            if self._contents() and not self.force:
                raise DualdomeInputError(f"--out: folder {out} exists and is not empty; "
                                         "use --force to overwrite its run outputs")
            self._probe_writable(out)
            self._refuse_if_held()
        else:
            parent = next((p for p in out.absolute().parents if p.exists()), None)
            if parent is None or not parent.is_dir():
                raise DualdomeInputError(f"--out: cannot create folder {out}: no existing parent folder")
            self._probe_writable(parent)

    def _refuse_if_held(self) -> None:
        """Refuse early (before any work) when a live run holds the folder; takes nothing."""
        if self._lock_fd is not None or not (self.path / LOCK_NAME).is_file():
            return
        fd = os.open(self.path / LOCK_NAME, os.O_RDONLY)
        try:
            fcntl.flock(fd, fcntl.LOCK_SH | fcntl.LOCK_NB)
        except BlockingIOError:
            holder = os.pread(fd, 32, 0).decode("ascii", "replace").strip() or "?"
            raise DualdomeInputError(f"--out: folder {self.path} is in use by a live run (process {holder}); "
                                     "wait for it to end or choose another --out") from None
        finally:
            os.close(fd)      # closing drops the shared lock taken for the test

    @staticmethod
    def _probe_writable(folder: Path) -> None:
        # os.access says yes to root even on a read-only file system: try for real.
        try:
            with tempfile.TemporaryFile(dir=folder, prefix=".dualdome-probe-"):
                pass
        except OSError as exc:
            reason = "read-only file system" if exc.errno == errno.EROFS else (exc.strerror or str(exc))
            raise DualdomeInputError(f"--out: cannot write into {folder}: {reason}") from None

    def claim(self) -> None:
        """Make the folder, lock it for this run, then clear the old outputs (with ``force``)."""
        self.check()
        lock = self.path / LOCK_NAME
        while True:
            try:
                self.path.mkdir(parents=True, exist_ok=True)
                fd = os.open(lock, os.O_RDWR | os.O_CREAT, 0o644)
            except OSError as exc:
                raise DualdomeInputError(f"--out: cannot create folder {self.path}: {exc.strerror}") from None
            try:
                fcntl.flock(fd, fcntl.LOCK_EX | fcntl.LOCK_NB)
            except BlockingIOError:
                holder = os.pread(fd, 32, 0).decode("ascii", "replace").strip() or "?"
                os.close(fd)
                raise DualdomeInputError(f"--out: folder {self.path} is in use by a live run (process {holder}); "
                                         "wait for it to end or choose another --out") from None
            # The run that held the lock removes the file when it ends: if it did so between our
            # open and our flock, we hold a lock on a file nobody else will open again. Retry.
            try:
                if os.fstat(fd).st_ino == os.stat(lock).st_ino:
                    break
            except FileNotFoundError:
                pass
            os.close(fd)
        os.ftruncate(fd, 0)
        os.pwrite(fd, f"{os.getpid()}\n".encode("ascii"), 0)
        self._lock_fd = fd
        for name in self.outputs:
            for target in (self.path / name, self.path / f"{name}.part"):
                if target.is_dir():
                    shutil.rmtree(target)
                elif target.exists():
                    target.unlink()

    def release(self) -> None:
        """Give the folder up: the lock file is removed while still held (see :meth:`claim`)."""
        if self._lock_fd is not None:
            try:
                os.unlink(self.path / LOCK_NAME)
            except FileNotFoundError:
                pass
            fcntl.flock(self._lock_fd, fcntl.LOCK_UN)
            os.close(self._lock_fd)
            self._lock_fd = None

    def __enter__(self) -> "RunFolder":
        self.claim()
        return self

    def __exit__(self, *exc) -> None:
        self.release()


def write_replacing(path: Path, content, *, encoding: str = "utf-8", what: str = "report") -> Path:
    """Write ``content`` to ``path`` through ``PATH.part`` and a rename; return ``path``.

    ``content`` is the text, or a function that writes it to the open text file it is given
    (for a file written as it is made). Whatever stops the write (a full disk, a signal)
    removes the ``.part``: a reader finds the whole file or none. A failed write raises
    :class:`LogWriteError` naming ``what``. ``encoding`` is the text's (UTF-8 by default).
    """
    path = Path(path)
    tmp = path.with_name(path.name + ".part")
    try:
        with open(tmp, "w", encoding=encoding, newline="\n") as fh:
            if callable(content):
                content(fh)
            else:
                fh.write(content)
        tmp.replace(path)
    except BaseException as exc:
        try:
            tmp.unlink()
        except OSError:
            pass
        if isinstance(exc, OSError):
            raise LogWriteError(path, exc.errno, what=what, strerror=exc.strerror or str(exc)) from None
        raise
    return path
