"""Output paths: checked before any work starts, written with a fallback when the end fails.

A command that runs for minutes and then cannot write its result has lost the run.
:func:`check_output` proves, before the work, that a file can be created where the
caller asked (by creating and removing a probe file there: the only test that is right
for read-only file systems, permissions and root alike). :func:`write_with_fallback`
writes atomically and, should the write still fail at the end (a full disk), writes the
same bytes to the temporary directory instead and says where; every such fallback is
recorded in :data:`FALLBACKS`, which ``pa-osc`` reads to exit non-zero naming both paths.

Special paths: a symbolic link is written through (the file it names is replaced, the link
stays), since that is what ``cmd > link`` does and what a user who linked a results file
expects; a dangling link creates the file it names. A character device (``/dev/null``) is
written in place, never replaced by a regular file. A FIFO (the write would block until a
reader comes), a block device, a socket or a folder is refused, and so is an output that
is also one of the command's inputs (the input would be overwritten before it is read).
"""

from __future__ import annotations

import os
import tempfile
from collections.abc import Sequence
from dataclasses import dataclass
from pathlib import Path

from pa_osc.config.io import atomic_write_bytes, output_target
from pa_osc.errors import OutputError

__all__ = ["FALLBACKS", "Written", "check_output", "write_with_fallback"]


def check_output(
    path: str | os.PathLike[str],
    *,
    what: str = "output",
    suffixes: Sequence[str] = (),
    inputs: Sequence[str | os.PathLike[str] | None] = (),
) -> Path:
    """Refuse an output path that cannot be written, before any work is done.

    The parent folder is created if missing (as the writers do), then a probe file is
    created in it and removed.

    Args:
        path: the file to be written.
        what: what the file is, for the message (e.g. ``"--plot figure"``).
        suffixes: allowed extensions, lower case with the dot (e.g. ``(".png", ".svg")``);
            empty for any.
        inputs: the files the command reads (None entries are skipped): an output that
            is one of them is refused.

    Returns:
        ``path`` as a :class:`~pathlib.Path`.

    Raises:
        OutputError: naming the path, the cause and the fix.
    """
    path = Path(path)
    if suffixes and path.suffix.lower() not in suffixes:
        raise OutputError(
            f"{what} {path}: the extension {path.suffix or '(none)'!r} is not one of "
            f"{', '.join(suffixes)}; name the file with one of them"
        )
    if path.is_dir():
        raise OutputError(f"{what} {path}: is a folder; give a file name inside it")
    for given in inputs:
        if given is not None and _same_file(path, Path(given)):
            raise OutputError(
                f"{what} {path}: is also an input of this command ({given}); writing it "
                "would destroy what is read; give another path"
            )
    target, kind = output_target(path)
    if kind == "a character device":
        if not os.access(target, os.W_OK):
            raise OutputError(f"{what} {path}: the device is not writable; choose a file")
        return path
    if kind:
        raise OutputError(
            f"{what} {path}: is {kind}, not a file to write; give a regular file name"
        )
    parent = target.parent
    existing = parent
    while not existing.exists() and existing != existing.parent:
        existing = existing.parent
    if existing.exists() and not existing.is_dir():
        raise OutputError(
            f"{what} {path}: cannot create a file under {existing}: a file is in the way "
            "where a folder is needed; choose another path or move the file"
        )
    try:
        parent.mkdir(parents=True, exist_ok=True)
        fd, probe = tempfile.mkstemp(prefix=f".{path.name}.", suffix=".probe", dir=parent)
    except OSError as exc:
        reason = exc.strerror or type(exc).__name__
        raise OutputError(
            f"{what} {path}: cannot create a file in {parent} ({reason}); choose a writable folder"
        ) from None
    os.close(fd)
    Path(probe).unlink(missing_ok=True)
    return path


def _same_file(a: Path, b: Path) -> bool:
    """``a`` and ``b`` name the same file (through links), or the same new path."""
    try:
        return os.path.samefile(a, b)
    except OSError:
        return os.path.realpath(a) == os.path.realpath(b)


@dataclass(frozen=True)
class Written:
    """Where :func:`write_with_fallback` wrote.

    Attributes:
        path: the file that holds the bytes.
        requested: the file the caller asked for.
        error: why ``requested`` could not be written ("" when it was).
    """

    path: Path
    requested: Path
    error: str = ""

    @property
    def fell_back(self) -> bool:
        """The bytes are in the temporary directory, not at ``requested``."""
        return self.path != self.requested


FALLBACKS: list[Written] = []
"""Every write of this process that went to the temporary directory instead (in order)."""


def write_with_fallback(path: str | os.PathLike[str], payload: bytes) -> Written:
    """Write ``payload`` to ``path`` atomically; on failure, to the temporary directory
    (recorded in :data:`FALLBACKS`).

    Raises:
        OutputError: neither ``path`` nor the fallback could be written.
    """
    requested = Path(path)
    try:
        return Written(atomic_write_bytes(requested, payload), requested)
    except OSError as exc:
        error = f"{exc.strerror or type(exc).__name__}"
    fd, name = tempfile.mkstemp(prefix=f"pa_osc-{requested.stem}-", suffix=requested.suffix)
    try:
        with os.fdopen(fd, "wb") as handle:
            handle.write(payload)
            handle.flush()
            os.fsync(handle.fileno())
    except OSError as exc:
        Path(name).unlink(missing_ok=True)
        raise OutputError(
            f"{requested}: cannot write it ({error}) nor a fallback in "
            f"{tempfile.gettempdir()} ({exc.strerror}); free disk space and run again"
        ) from exc
    written = Written(Path(name), requested, error)
    FALLBACKS.append(written)
    return written
