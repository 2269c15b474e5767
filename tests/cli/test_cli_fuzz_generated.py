"""Generated bad inputs for every subcommand: exit 2, a short stderr, no traceback, nothing
damaged. Where tests/test_cli_fuzz.py checks a table of mistakes seen, this draws them:
config documents (random mappings, wrong types, non-finite numbers, other encodings,
binary bytes, nesting, aliases, duplicate keys), special paths (folders, FIFOs, devices,
links, missing files, an output that is an input) and option values, and hands them to
each command that reads a file or takes a number.

The default profile (tests/conftest.py "ci") draws a few derandomized cases per test; a
long run: ``PA_OSC_FUZZ_EXAMPLES=2000 pytest tests/test_cli_fuzz_generated.py``
(random, not derandomized).
"""

from __future__ import annotations

import contextlib
import io
import math
import os
import tempfile
from collections.abc import Callable, Iterator
from pathlib import Path
from typing import Any

import pytest
import yaml
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from pa_osc.cli import main

REPO = Path(__file__).resolve().parents[2]
_LONG = os.environ.get("PA_OSC_FUZZ_EXAMPLES")
long_run: Callable[[Any], Any] = (
    settings(
        max_examples=int(_LONG),
        derandomize=False,
        database=None,
        deadline=None,
        suppress_health_check=(HealthCheck.too_slow, HealthCheck.filter_too_much),
    )
    if _LONG
    else (lambda test: test)
)

# keys the loaders know, so generated documents reach the checks behind the key check
KEYS = [
    "name", "robot", "law", "gains", "kp", "kd", "task", "type", "target", "duration", "dt",
    "substeps", "qp", "r", "mode", "q0", "dq0", "torque_limit", "links", "mass", "length",
    "com", "inertia", "convention", "base", "grid", "random", "count", "overrides", "seed",
    "joints", "bus", "loop_rate", "emulator", "plant", "friction", "null_space", "paper",
]  # fmt: skip

scalars = st.one_of(
    st.integers(min_value=-(10**30), max_value=10**30),
    st.floats(allow_nan=True, allow_infinity=True),
    st.text(max_size=30),
    st.booleans(),
    st.none(),
    st.sampled_from(["pa2", "pa2_rig", "../robots/pa2.yaml", "1e-3", "nan", "inf", "auto"]),
)
values = st.recursive(
    scalars,
    lambda inner: st.one_of(
        st.lists(inner, max_size=6),
        st.dictionaries(st.sampled_from(KEYS) | st.text(max_size=8), inner, max_size=6),
    ),
    max_leaves=30,
)
mappings = st.dictionaries(st.sampled_from(KEYS), values, min_size=1, max_size=10)


def _yaml(data: Any) -> str:
    return yaml.safe_dump(data, allow_unicode=True, sort_keys=False)


def _alias_bomb(levels: int, width: int) -> str:
    lines = [f"l0: &l0 [{', '.join(['x'] * width)}]"]
    lines += [f"l{i}: &l{i} [{', '.join([f'*l{i - 1}'] * width)}]" for i in range(1, levels)]
    return "\n".join([*lines, f"gains: {{kp: *l{levels - 1}}}", "name: bomb"]) + "\n"


documents = st.one_of(
    mappings.map(lambda d: _yaml(d).encode()),
    st.tuples(mappings, st.sampled_from(["utf-16", "utf-16-le", "utf-32", "latin-1", "cp1252"]))
    .map(lambda p: _yaml(p[0]).encode(p[1], errors="replace")),
    st.binary(max_size=300),
    st.binary(max_size=64).map(lambda b: b"\x7fELF\x02\x01\x01\x00" + b),
    st.tuples(st.integers(3, 12), st.integers(2, 12)).map(lambda p: _alias_bomb(*p).encode()),
    st.integers(20, 3000).map(lambda d: (f"gains: {'[' * d}{']' * d}\n").encode()),
    st.sampled_from(["name: a\nname: b\n", "a: &a [1, *a]\n", "[1, 2]\n", "", "---\n...\n",
                     "key: [unclosed\n", "\ufeffname: bom\n", "name: x\x00\n",
                     "!!python/object:os.system {}\n"]).map(str.encode),
    st.text(max_size=200).map(lambda t: t.encode("utf-8", errors="surrogatepass")),
)  # fmt: skip

# commands that read one input file {f}, writing to {o} (a fresh path) where they write
COMMANDS = [
    ["simulate", "{f}"],
    ["simulate", "{f}", "--out", "{o}.npz"],
    ["urdf", "--config", "{f}", "-o", "{o}.urdf"],
    ["view", "{f}"],
    ["rig", "check", "{f}"],
    ["rig", "emulate", "{f}", "--duration", "0.1"],
    ["rig", "recover", "{f}", "--out", "{o}.npz"],
    ["sweep", "{f}", "--out", "{o}"],
    ["sweep", "report", "{f}", "--out", "{o}.png"],
    ["bench", "--scenario", "{f}"],
    ["paper", "--scenarios", "{f}"],
]


@contextlib.contextmanager
def _workspace() -> Iterator[Path]:
    with tempfile.TemporaryDirectory(prefix="pa_osc-fuzz-") as name:
        yield Path(name)


def _snapshot(root: Path) -> dict[str, tuple[int, int]]:
    return {
        str(p): (p.stat().st_mtime_ns, p.stat().st_size)
        for p in sorted(root.rglob("*"))
        if p.is_file() and not p.is_symlink()
    }


GUARDED = {name: _snapshot(REPO / name) for name in ("configs", "urdf") if (REPO / name).exists()}


def _run(argv: list[str]) -> tuple[int, str, str]:
    out, err = io.StringIO(), io.StringIO()
    with contextlib.redirect_stdout(out), contextlib.redirect_stderr(err):
        code = main(argv)
    return code, out.getvalue(), err.getvalue()


def _check_refused(argv: list[str], code: int, err: str) -> None:
    assert code == 2, (argv, code, err)
    assert "Traceback" not in err, (argv, err)
    lines = err.strip().splitlines()
    assert 1 <= len(lines) <= 3 and len(err) < 2000, (argv, err[:3000])
    assert lines[0].startswith("pa-osc"), (argv, err)


def _check_nothing_damaged() -> None:
    for name, before in GUARDED.items():
        assert _snapshot(REPO / name) == before, f"{name}/ changed"


def _fill(template: list[str], **paths: str) -> list[str]:
    return [part.format(**paths) for part in template]


@long_run
@given(document=documents, command=st.sampled_from(COMMANDS), suffix=st.sampled_from(
    [".yaml", ".urdf", ".npz", ".partial", ".npz.partial", ""]))  # fmt: skip
def test_a_generated_file_given_to_any_command_is_refused_cleanly(
    document: bytes, command: list[str], suffix: str
) -> None:
    with _workspace() as tmp:
        given_file = tmp / f"input{suffix}"
        given_file.write_bytes(document)
        argv = _fill(command, f=str(given_file), o=str(tmp / "out"))
        code, _, err = _run(argv)
        _check_refused(argv, code, err)
        assert given_file.read_bytes() == document  # the input is never written
        assert not list(tmp.glob("out*")), (argv, list(tmp.iterdir()))  # nothing created
    _check_nothing_damaged()


def _special(tmp: Path, kind: str) -> str:
    path = tmp / f"special-{kind}.yaml"
    if kind == "folder":
        path.mkdir()
    elif kind == "fifo":
        os.mkfifo(path)
    elif kind == "link-to-fifo":
        os.mkfifo(tmp / "fifo")
        path.symlink_to(tmp / "fifo")
    elif kind == "dangling-link":
        path.symlink_to(tmp / "nowhere.yaml")
    elif kind == "device":
        return "/dev/zero"
    elif kind == "empty-name":
        return ""
    return str(path)


SPECIAL = ["folder", "fifo", "link-to-fifo", "dangling-link", "device", "missing", "empty-name"]


@long_run
@given(kind=st.sampled_from(SPECIAL), command=st.sampled_from(COMMANDS))
def test_a_special_input_path_is_refused_without_blocking(kind: str, command: list[str]) -> None:
    with _workspace() as tmp:
        argv = _fill(command, f=_special(tmp, kind), o=str(tmp / "out"))
        code, _, err = _run(argv)
        _check_refused(argv, code, err)
    _check_nothing_damaged()


# commands with a valid input and a generated output path {o}
OUTPUTS = [
    ["simulate", "pa2_stabilization", "--out", "{o}"],
    ["simulate", "pa2_stabilization", "--plot", "{o}"],
    ["simulate", "pa2_stabilization", "--html", "{o}"],
    ["urdf", "--config", "{i}", "-o", "{o}"],
    ["campaign", "--cases", "1", "--json", "{o}"],
    ["rig", "recover", "{i}", "--out", "{o}"],
]


def _output(tmp: Path, kind: str, given_input: Path) -> str:
    if kind == "the-input":
        return str(given_input)
    if kind == "link-to-input":
        (tmp / "link").symlink_to(given_input)
        return str(tmp / "link")
    if kind == "fifo":
        os.mkfifo(tmp / "fifo.npz")
        return str(tmp / "fifo.npz")
    if kind == "folder":
        (tmp / "folder.npz").mkdir()
        return str(tmp / "folder.npz")
    if kind == "under-a-file":
        (tmp / "file").write_text("x")
        return str(tmp / "file" / "out.npz")
    return "/dev/null/out.npz"  # under a device


@long_run
@given(
    kind=st.sampled_from(["the-input", "link-to-input", "fifo", "folder", "under-a-file", "dev"]),
    command=st.sampled_from(OUTPUTS),
)
def test_a_bad_output_path_is_refused_before_any_work(kind: str, command: list[str]) -> None:
    with _workspace() as tmp:
        given_input = tmp / "input.npz.partial"
        given_input.write_bytes(b"an input that must survive")
        argv = _fill(command, i=str(given_input), o=_output(tmp, kind, given_input))
        code, _, err = _run(argv)
        _check_refused(argv, code, err)
        assert given_input.read_bytes() == b"an input that must survive"
    _check_nothing_damaged()


def _parses_as_usable(text: str) -> bool:
    try:
        value = float(text)
    except ValueError:
        return False
    return math.isfinite(value) and value > 0


bad_numbers = st.one_of(
    st.sampled_from(["nan", "inf", "-inf", "-1", "0", "-0", "1e400", "-1e-300", "", " ",
                     "0x10", "1,5", "one", "½", "--", "1e", "+", "NaN"]),
    st.text(max_size=12).filter(lambda t: not _parses_as_usable(t) and not t.startswith("-")),
    # digits of other scripts (١٢) are numbers to Python, and so usable: not drawn
    st.integers(max_value=0).map(str),
    st.floats(max_value=0.0, allow_nan=False).map(repr),
)  # fmt: skip
NUMBER_OPTIONS = [
    ["simulate", "pa2_stabilization", "--duration", "{v}"],
    ["simulate", "pa2_stabilization", "--fps", "{v}", "--html", "{o}.html"],
    ["urdf", "--n", "{v}"],
    ["campaign", "--cases", "{v}"],
    ["campaign", "--workers", "{v}"],
    ["sweep", "pa2_workspace", "--out", "{o}", "--workers", "{v}"],
    ["paper", "--workers", "{v}"],
    ["rig", "emulate", "pa2_rig", "--duration", "{v}"],
    ["view", "{o}.npz", "--fps", "{v}"],
]


@long_run
@given(value=bad_numbers, command=st.sampled_from(NUMBER_OPTIONS))
def test_a_bad_number_for_any_option_is_refused(value: str, command: list[str]) -> None:
    with _workspace() as tmp:
        argv = [part.replace("{v}", value).replace("{o}", str(tmp / "out")) for part in command]
        code, _, err = _run(argv)
        _check_refused(argv, code, err)
        assert not list(tmp.iterdir()), (argv, list(tmp.iterdir()))
    _check_nothing_damaged()


def test_the_strategies_reach_every_kind_of_document() -> None:
    """The generators above are not vacuous: one example of each family is refused."""
    for document in (_alias_bomb(9, 9).encode(), "name: a\nname: b\n".encode("utf-16"), b"\x00"):
        with _workspace() as tmp:
            (tmp / "s.yaml").write_bytes(document)
            code, _, err = _run(["simulate", str(tmp / "s.yaml")])
            _check_refused(["simulate"], code, err)


pytestmark = pytest.mark.filterwarnings("ignore::ResourceWarning")
