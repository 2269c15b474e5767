"""Files in and out: the one door every loader reads through, and atomic writes.

Reading (:func:`input_file`, :func:`read_text`, :func:`load_yaml_mapping`): the path
must name a regular file (a FIFO, a device or a folder is refused before it is opened,
so nothing blocks), no larger than a cap, and text must be UTF-8 (a UTF-16 or Latin-1
file, or a binary one, is named as such). YAML mappings refuse duplicate keys and bound
the nesting depth and the size of the document once its aliases are expanded, so a few
hundred bytes of nested aliases ("billion laughs") fail at once instead of expanding.
"""

from __future__ import annotations

import contextlib
import os
import re
import stat
import tempfile
from pathlib import Path
from typing import Any

import yaml

from pa_osc.errors import ConfigError, OutputError, PaOscError, preview

YAML_LIMIT = 1 << 20
"""The largest YAML config read [bytes] (1 MiB: the shipped ones are a few KiB)."""
TEXT_LIMIT = 16 << 20
"""The largest other text input read, e.g. a URDF [bytes] (16 MiB)."""
MAX_DEPTH = 32
"""The deepest nesting of mappings and lists a YAML config may have."""
MAX_NODES = 100_000
"""The most values a YAML document may hold once its aliases are expanded."""

__all__ = [
    "MAX_DEPTH",
    "MAX_NODES",
    "TEXT_LIMIT",
    "YAML_LIMIT",
    "atomic_write_bytes",
    "atomic_write_text",
    "input_file",
    "load_yaml_mapping",
    "output_target",
    "parse_yaml",
    "read_text",
    "relative_path",
]


class _Loader(yaml.SafeLoader):
    """``yaml.SafeLoader`` that also reads ``1e-3`` and ``1e300`` as floats (YAML 1.2).

    PyYAML follows YAML 1.1, where a float needs a dot and a signed exponent, so an
    unquoted ``1e-3`` would arrive as the string ``"1e-3"``. Since strings are not
    numbers (:mod:`pa_osc.config.coerce`), plain scalars written like numbers are read
    as numbers here; quoted ones (``"1.0"``) stay strings and are refused as numbers.
    """

    def __init__(self, stream: str) -> None:
        super().__init__(stream)
        self._depth = 0

    def compose_node(self, parent: Any, index: Any) -> Any:
        """Compose a node, refusing nesting deeper than :data:`MAX_DEPTH`."""
        self._depth += 1
        try:
            if self._depth > MAX_DEPTH:
                raise _RefusedError(
                    f"nested deeper than {MAX_DEPTH} levels; a config is a few levels deep"
                )
            return super().compose_node(parent, index)
        finally:
            self._depth -= 1

    def compose_document(self) -> Any:
        """Compose the document and refuse it if its aliases expand past :data:`MAX_NODES`."""
        node = super().compose_document()
        _expanded_size(node)
        return node

    def construct_mapping(self, node: Any, deep: bool = False) -> dict[Any, Any]:
        """A mapping, refusing a key given twice (YAML would keep the last silently)."""
        if isinstance(node, yaml.MappingNode):
            seen: set[Any] = set()
            for key_node, _ in node.value:
                if key_node.tag == "tag:yaml.org,2002:merge":
                    continue
                key = self.construct_object(key_node, deep=True)
                try:
                    duplicate = key in seen
                    seen.add(key)
                except TypeError:  # an unhashable key: SafeLoader refuses it below
                    continue
                if duplicate:
                    mark = key_node.start_mark
                    raise _RefusedError(
                        f"the key {preview(key)} is given twice (line {mark.line + 1}); "
                        "keep one of them"
                    )
        return super().construct_mapping(node, deep=deep)


class _RefusedError(Exception):
    """A YAML document the loader refuses (the message says why)."""


def _expanded_size(root: Any) -> int:
    """The number of nodes of ``root`` with every alias expanded, counted without
    expanding (each shared node is sized once), refusing more than :data:`MAX_NODES`
    and a recursive alias."""
    sizes: dict[int, int] = {}
    open_nodes: set[int] = set()

    def size(node: Any) -> int:
        key = id(node)
        if key in sizes:
            return sizes[key]
        if key in open_nodes:
            raise _RefusedError("an alias refers to a value that contains it; remove the loop")
        open_nodes.add(key)
        total = 1
        if isinstance(node, yaml.MappingNode):
            for k, v in node.value:
                total += size(k) + size(v)
        elif isinstance(node, yaml.SequenceNode):
            for item in node.value:
                total += size(item)
        if total > MAX_NODES:
            raise _RefusedError(
                f"its aliases (*name) expand to more than {MAX_NODES:,} values; write the "
                "values out or use fewer nested aliases"
            )
        open_nodes.discard(key)
        sizes[key] = total
        return total

    return size(root)


_Loader.add_implicit_resolver(
    "tag:yaml.org,2002:float",
    re.compile(r"^[-+]?(?:[0-9][0-9_]*(?:\.[0-9_]*)?|\.[0-9_]+)[eE][-+]?[0-9]+$"),
    list("-+0123456789."),
)


def relative_path(value: Any, base_dir: Path | None) -> Path:
    """A path a config file names: relative ones are read from ``base_dir`` (the file's
    folder), absolute ones as they are; ``base_dir`` None leaves the path as given."""
    path = Path(str(value))
    return base_dir / path if base_dir is not None and not path.is_absolute() else path


def input_file(
    path: str | os.PathLike[str],
    *,
    what: str = "file",
    limit: int | None = None,
    error: type[PaOscError] = ConfigError,
    fix: str = "",
) -> Path:
    """Check, before opening it, that ``path`` is a regular file of at most ``limit`` bytes.

    A FIFO or a device would block or never end when read, a folder cannot be read: each
    is refused by name. Symbolic links are followed (the file they name is checked).

    Args:
        path: the input.
        what: what the file should be, for the message (e.g. ``"scenario YAML"``).
        limit: the largest size accepted [bytes]; None for any.
        error: the :class:`~pa_osc.errors.PaOscError` subclass raised.
        fix: what to give instead, for a file that is not a regular file (default:
            "give a regular file").

    Returns:
        ``path`` as a :class:`~pathlib.Path`.
    """
    path = Path(path)
    try:
        info = path.stat()
    except FileNotFoundError:
        raise error(f"{path}: cannot read the file (no such {what}); check the path") from None
    except OSError as exc:
        reason = exc.strerror or type(exc).__name__
        raise error(f"{path}: cannot read the file ({reason}); check the path") from None
    kind = _special_kind(info.st_mode)
    if kind:
        raise error(f"{path}: is {kind}, not a {what}; {fix or 'give a regular file'}")
    if limit is not None and info.st_size > limit:
        raise error(
            f"{path}: is {info.st_size / 2**20:.3g} MiB, over the {limit / 2**20:.3g} MiB a "
            f"{what} may have; check that it is the right file"
        )
    return path


def _special_kind(mode: int) -> str:
    """What a file that is not a regular file is ("" for a regular file)."""
    if stat.S_ISREG(mode):
        return ""
    if stat.S_ISDIR(mode):
        return "a folder"
    if stat.S_ISFIFO(mode):
        return "a FIFO (named pipe)"
    if stat.S_ISCHR(mode):
        return "a character device"
    if stat.S_ISBLK(mode):
        return "a block device"
    if stat.S_ISSOCK(mode):
        return "a socket"
    return "a special file"


def read_text(
    path: str | os.PathLike[str],
    *,
    what: str = "text file",
    limit: int = TEXT_LIMIT,
    error: type[PaOscError] = ConfigError,
) -> str:
    """The UTF-8 text of a regular file (:func:`input_file`), or an error naming the
    encoding found: a UTF-16/32 file by its byte-order mark, else where the first byte
    that is not UTF-8 is (a Latin-1 file, or a binary file given as text)."""
    path = input_file(path, what=what, limit=limit, error=error)
    try:
        with path.open("rb") as handle:
            payload = handle.read(limit + 1)
    except OSError as exc:
        reason = exc.strerror or type(exc).__name__
        raise error(f"{path}: cannot read the file ({reason}); check the path") from None
    if len(payload) > limit:  # grew since the check
        raise error(f"{path}: is over the {limit / 2**20:.3g} MiB a {what} may have")
    for bom, name in _BOMS:
        if payload.startswith(bom) or _looks_like(payload, name):
            raise error(
                f"{path}: is {name} text; save it as UTF-8 (e.g. `iconv -f {name} -t UTF-8`)"
            )
    try:
        text = payload.decode("utf-8")
    except UnicodeDecodeError as exc:
        kind = "a binary file" if b"\0" in payload[:4096] else "not UTF-8 text"
        raise error(
            f"{path}: {kind} (byte {exc.start}: {payload[exc.start : exc.start + 1]!r} is not "
            f"UTF-8); give a {what} saved as UTF-8"
        ) from None
    if "\0" in text:
        raise error(f"{path}: a binary file (it holds NUL bytes); give a {what}")
    return text.removeprefix("\ufeff")


def _looks_like(payload: bytes, encoding: str) -> bool:
    """``payload`` is UTF-16 text without a byte-order mark (every other byte NUL)."""
    sample = payload[:256]
    if encoding not in ("UTF-16LE", "UTF-16BE") or len(sample) < 4:
        return False
    zeros = sample[1::2] if encoding == "UTF-16LE" else sample[0::2]
    return zeros.count(0) >= 0.9 * len(zeros)


_BOMS = (
    (b"\xff\xfe\x00\x00", "UTF-32LE"),
    (b"\x00\x00\xfe\xff", "UTF-32BE"),
    (b"\xff\xfe", "UTF-16LE"),
    (b"\xfe\xff", "UTF-16BE"),
)


def parse_yaml(text: str, source: str) -> Any:
    """The value of a YAML document, through the bounded loader (duplicate keys, depth
    and alias expansion refused with :class:`~pa_osc.errors.ConfigError`)."""
    try:
        return yaml.load(text, Loader=_Loader)
    except _RefusedError as exc:
        raise ConfigError(f"{source}: {exc}") from None
    except RecursionError:
        raise ConfigError(f"{source}: nested too deeply; a config is a few levels deep") from None
    except yaml.YAMLError as exc:
        raise ConfigError(
            f"{source}: not valid YAML ({preview_error(exc)}); fix the syntax"
        ) from None


def preview_error(exc: Exception, limit: int = 300) -> str:
    """A parser's message on one line, cut to ``limit`` characters."""
    text = " ".join(str(exc).split())
    return text if len(text) <= limit else f"{text[: limit - 1]}…"


def load_yaml_mapping(path: str | os.PathLike[str], *, what: str = "YAML config") -> dict[str, Any]:
    """Read a YAML file whose top level is a mapping, through the one door.

    Numbers in exponent form without a dot (``1e-3``) are read as floats.

    Raises:
        ConfigError: the file is missing or not a regular file, larger than
            :data:`YAML_LIMIT`, not UTF-8, not valid YAML, has a key twice, nests or
            expands its aliases past the bounds, or is not a mapping.
    """
    path = Path(path)
    data = parse_yaml(read_text(path, what=what, limit=YAML_LIMIT), str(path))
    if not isinstance(data, dict):
        raise ConfigError(
            f"{path}: the top level must be a mapping of keys, got {type(data).__name__}"
        )
    return data


def atomic_write_text(path: str | os.PathLike[str], text: str) -> Path:
    """Write ``text`` to ``path`` through a temporary file and ``os.replace``."""
    return atomic_write_bytes(path, text.encode())


def _umask() -> int:
    """The process umask, read without changing it where the OS allows (Linux ≥ 4.7)."""
    with contextlib.suppress(OSError, ValueError):
        for line in Path("/proc/self/status").read_text().splitlines():
            if line.startswith("Umask:"):
                return int(line.split()[1], 8)
    mask = os.umask(0o022)  # elsewhere: read by setting, then restore at once
    os.umask(mask)
    return mask


def output_target(path: str | os.PathLike[str]) -> tuple[Path, str]:
    """Where a write to ``path`` lands, and what is there: ``(target, kind)``.

    A symbolic link is written through: the target is the file it names (the link stays a
    link, as after ``cat > link``). ``kind`` is "" for a regular file or a new path,
    "a character device" for one (``/dev/null``: written in place, never replaced), else
    what the node is (a folder, a FIFO, a block device, a socket): those are refused.
    """
    target = Path(os.path.realpath(path)) if Path(path).is_symlink() else Path(path)
    try:
        mode = target.stat().st_mode
    except OSError:
        return target, ""
    return target, _special_kind(mode)


def atomic_write_bytes(path: str | os.PathLike[str], payload: bytes) -> Path:
    """Write ``payload`` to ``path`` atomically: readers see the old file or the new one.

    Through a symbolic link, the file it names is replaced (the link stays). A character
    device (``/dev/null``) is written in place: a rename would replace the device node.

    Raises:
        OutputError: ``path`` is a folder, a FIFO, a block device or a socket.
        OSError: the write failed (a full disk, no permission).
    """
    path, kind = output_target(path)
    if kind == "a character device":
        try:
            with path.open("wb") as handle:
                handle.write(payload)
        except OSError as exc:  # /dev/full: name the device
            raise OSError(exc.errno, exc.strerror, str(path)) from None
        return path
    if kind:
        raise OutputError(f"{path}: is {kind}, not a file to write; give a file name")
    path.parent.mkdir(parents=True, exist_ok=True)
    try:
        mode = stat.S_IMODE(path.stat().st_mode)  # replacing a file keeps its permissions
    except OSError:
        mode = 0o666 & ~_umask()  # what open() would have given a new file
    fd, tmp = tempfile.mkstemp(prefix=f".{path.name}.", suffix=".tmp", dir=path.parent)
    try:
        with os.fdopen(fd, "wb") as handle:
            if hasattr(os, "fchmod"):  # POSIX; mkstemp creates 0600
                os.fchmod(handle.fileno(), mode)
            handle.write(payload)
            handle.flush()
            os.fsync(handle.fileno())
        os.replace(tmp, path)
    except BaseException:
        Path(tmp).unlink(missing_ok=True)
        raise
    return path
