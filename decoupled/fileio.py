"""Output files: checked before any work, written all-or-nothing.

:func:`check_output_path` is called by every command before it starts
computing, so that a bad path fails in a second, not after the run.
:func:`atomic_path` writes under a temporary name in the same folder and
renames into place only when complete, so an interrupted run never leaves a
half-written file behind.
"""

from __future__ import annotations

import contextlib
import os
import tempfile
from pathlib import Path

from decoupled.errors import InputError

#: Formats matplotlib writes that the toolkit offers for figures.
FIGURE_SUFFIXES = (".png", ".svg", ".pdf")


def check_output_path(path, suffixes=None) -> Path:
    """``path`` as a Path, or InputError if it cannot be written.

    The parent must be an existing folder in which a file can be created (it
    is tried), ``path`` must not be a folder or another non-regular file (a
    device, a FIFO), and with ``suffixes`` given its suffix must be one of them.
    """
    if not str(path).strip():
        raise InputError("the output path is empty")
    path = Path(path)
    folder = path.parent
    try:
        _check_output_kind(path, folder)
    except OSError as e:  # e.g. a name too long for the file system, a loop of links
        raise InputError(f"cannot write {_shortened(path)}: {e.strerror}") from None
    if suffixes is not None and path.suffix.lower() not in suffixes:
        raise InputError(f"cannot write {_shortened(path)}: the file name must end in "
                         + ", ".join(suffixes))
    check_writable_folder(folder, what=f"cannot write {_shortened(path)}")
    return path


def _check_output_kind(path: Path, folder: Path) -> None:
    if not folder.exists():
        raise InputError(f"cannot write {_shortened(path)}: folder {folder} does not exist")
    if not folder.is_dir():
        raise InputError(f"cannot write {_shortened(path)}: {folder} is not a folder")
    if path.is_dir():
        raise InputError(f"cannot write {_shortened(path)}: it is a folder")
    if path.exists() and not path.is_file():
        raise InputError(f"cannot write {_shortened(path)}: it is not a regular file")


def _shortened(path: Path, limit: int = 120) -> str:
    """``path`` for a one-line message: long names cut in the middle."""
    text = str(path)
    return text if len(text) <= limit else f"{text[:limit // 2]}…{text[-limit // 2:]}"


def check_writable_folder(folder, *, what: str | None = None) -> Path:
    """InputError unless a file can be created in ``folder`` (tried: permissions,
    read-only or immutable folders and pseudo-filesystems all show)."""
    folder = Path(folder)
    try:
        # Named as a partial file, so that remove_partial_files() also takes it when
        # its process is killed between creating and deleting it.
        fd, probe = tempfile.mkstemp(prefix=f".decoupled-write-test{PARTIAL}", dir=folder)
    except OSError as e:
        raise InputError(f"{what or f'cannot write into {folder}'}: folder {folder} is not "
                         f"writable ({e.strerror})") from None
    os.close(fd)
    with contextlib.suppress(OSError):
        os.unlink(probe)
    return folder


def make_folder(path) -> Path:
    """Creates folder ``path`` (and its parents) or raises InputError saying
    why not; the folder must be writable."""
    if not str(path).strip():
        raise InputError("the output folder is empty")
    path = Path(path)
    try:
        path.mkdir(parents=True, exist_ok=True)
    except OSError as e:
        raise InputError(f"cannot create folder {path}: {e.strerror}") from None
    return check_writable_folder(path, what=f"cannot write into {path}")


PARTIAL = ".partial-"
"""Marks the temporary files of :func:`atomic_path` (``.NAME.partial-XXXX.SUFFIX``)."""


def remove_partial_files(folder) -> None:
    """Deletes what writers killed mid-write (e.g. worker processes terminated
    on Ctrl-C, which cannot clean up) left of :func:`atomic_path` in ``folder``
    and its subfolders."""
    for leftover in Path(folder).rglob(f".*{PARTIAL}*"):
        with contextlib.suppress(OSError):
            if leftover.is_file():
                leftover.unlink()


@contextlib.contextmanager
def atomic_path(path):
    """Yields a temporary path beside ``path``; renames it to ``path`` on success.

    The temporary file keeps ``path``'s suffix, so writers that choose a format
    by extension (matplotlib, Graphviz) behave as for ``path`` itself.
    """
    path = check_output_path(path)
    fd, tmp = tempfile.mkstemp(prefix=f".{path.stem}{PARTIAL}", suffix=path.suffix or ".tmp",
                               dir=path.parent)
    os.close(fd)
    os.chmod(tmp, 0o666 & ~_umask())  # mkstemp creates 0600; give the usual mode.
    try:
        yield Path(tmp)
        os.replace(tmp, path)
    except BaseException as e:
        with contextlib.suppress(FileNotFoundError):
            os.unlink(tmp)
        if isinstance(e, OSError):  # e.g. the disk is full: bad output, not a bug
            raise InputError(f"cannot write {path}: {e.strerror or e}") from None
        raise


def _umask() -> int:
    mask = os.umask(0)
    os.umask(mask)
    return mask


def write_text(path, text: str) -> Path:
    """Writes ``text`` to ``path`` atomically; returns the path."""
    with atomic_path(path) as tmp:
        tmp.write_text(text, encoding="utf-8")
    return Path(path)
