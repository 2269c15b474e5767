"""Output paths: checked before any work starts, written with a fallback when the end fails.

A command that runs for minutes and then cannot write its result has lost the run.
:func:`check_output` proves, before the work, that a file can be created where the
caller asked (by creating and removing a probe file there: the only test that is right
for read-only file systems, permissions and root alike). :func:`write_with_fallback`
writes atomically and, should the write still fail at the end (a full disk), writes the
same bytes to the temporary directory instead and says where.
"""

from __future__ import annotations

import os
import tempfile
from collections.abc import Sequence
from dataclasses import dataclass
from pathlib import Path

from pa_osc.config.io import atomic_write_bytes
from pa_osc.errors import OutputError

__all__ = ["Written", "check_output", "write_with_fallback"]


def check_output(
    path: str | os.PathLike[str],
    *,
    what: str = "output",
    suffixes: Sequence[str] = (),
) -> Path:
    """Refuse an output path that cannot be written, before any work is done.

    The parent folder is created if missing (as the writers do), then a probe file is
    created in it and removed.

    Args:
        path: the file to be written.
        what: what the file is, for the message (e.g. ``"--plot figure"``).
        suffixes: allowed extensions, lower case with the dot (e.g. ``(".png", ".svg")``);
            empty for any.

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
    parent = path.parent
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


def write_with_fallback(path: str | os.PathLike[str], payload: bytes) -> Written:
    """Write ``payload`` to ``path`` atomically; on failure, to the temporary directory.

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
    return Written(Path(name), requested, error)
