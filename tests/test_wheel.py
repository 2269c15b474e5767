"""The built wheel works outside the checkout.

The wheel is built from a copy of the sources, installed with ``--no-deps`` into a fresh
venv made without pip, and run from an unrelated directory. To stay fast and offline the
fresh venv borrows its third-party packages from the running (dev) venv through a
``.pth`` file that lists the dev venv's site-packages, and the ``.pth`` files that set up
those packages (Pinocchio's ``cmeel.pth``, ...). The dev venv's editable install of
pa_osc is *not* borrowed: its ``__editable__`` hook is a ``.pth`` file that runs only in
a site directory, and a directory added by a ``.pth`` line is not one. The first test
checks that, so every later ``import pa_osc`` can only come from the wheel.
"""

from __future__ import annotations

import json
import os
import shutil
import subprocess
import sys
import sysconfig
import venv
import zipfile
from dataclasses import dataclass
from pathlib import Path

import numpy as np
import pytest

from pa_osc import Scenario

ROOT = Path(__file__).resolve().parent.parent
SOURCES = ("pyproject.toml", "README.md", "pa_osc")
TIMEOUT = 300  # [s] for one subprocess


@dataclass(frozen=True)
class FreshVenv:
    """A venv without pa_osc's sources on its path.

    Attributes:
        root: the venv directory.
        python: its interpreter.
        bin: its scripts directory (``pa-osc`` lands there).
        site: its site-packages directory.
        elsewhere: an empty working directory outside the checkout.
    """

    root: Path
    python: Path
    bin: Path
    site: Path
    elsewhere: Path

    def run(self, *args: str | Path) -> subprocess.CompletedProcess[str]:
        """Run ``args`` in :attr:`elsewhere` with no PYTHONPATH; the result, checked."""
        env = {k: v for k, v in os.environ.items() if k not in ("PYTHONPATH", "PYTHONHOME")}
        env["PATH"] = f"{self.bin}{os.pathsep}{env.get('PATH', '')}"
        env["VIRTUAL_ENV"] = str(self.root)
        return subprocess.run(
            [str(a) for a in args],
            cwd=self.elsewhere,
            env=env,
            capture_output=True,
            text=True,
            timeout=TIMEOUT,
            check=False,
        )

    def python_code(self, code: str) -> subprocess.CompletedProcess[str]:
        """Run ``python -c code`` with the venv's interpreter, like :meth:`run`."""
        return self.run(self.python, "-c", code)


def _dev_site_dirs() -> list[Path]:
    """The site-packages directories of the interpreter running the tests."""
    paths = sysconfig.get_paths()
    return sorted({Path(paths["purelib"]), Path(paths["platlib"])})


def _borrowed_pth_lines(site: Path) -> list[str]:
    """The import lines of ``site``'s .pth files, except the editable pa_osc install's."""
    lines: list[str] = []
    for pth in sorted(site.glob("*.pth")):
        if "pa_osc" in pth.name or pth.name == "distutils-precedence.pth":
            continue
        lines += [line for line in pth.read_text().splitlines() if line.startswith("import")]
    return lines


def _checkout_free(out: str) -> bool:
    return str(ROOT) not in out


@pytest.fixture(scope="module")
def fresh(tmp_path_factory: pytest.TempPathFactory) -> FreshVenv:
    """A fresh venv whose third-party packages come from the dev venv, no pa_osc yet."""
    root = tmp_path_factory.mktemp("wheel") / "venv"
    venv.EnvBuilder(with_pip=False, symlinks=True).create(root)
    python = root / "bin" / "python"
    site = Path(
        subprocess.run(
            [python, "-c", "import sysconfig; print(sysconfig.get_paths()['purelib'])"],
            capture_output=True,
            text=True,
            check=True,
        ).stdout.strip()
    )
    lines = [str(path) for path in _dev_site_dirs()]
    for path in _dev_site_dirs():
        lines += _borrowed_pth_lines(path)
    # the name sorts first, so the borrowed directories are on sys.path before the
    # borrowed import lines run
    (site / "00_dev_venv.pth").write_text("\n".join(lines) + "\n")
    elsewhere = tmp_path_factory.mktemp("elsewhere")
    return FreshVenv(root, python, root / "bin", site, elsewhere)


@pytest.fixture(scope="module")
def wheel(tmp_path_factory: pytest.TempPathFactory) -> Path:
    """The wheel, built from a copy of the sources (the checkout gets no build/)."""
    src = tmp_path_factory.mktemp("src")
    for name in SOURCES:
        source = ROOT / name
        if source.is_dir():
            shutil.copytree(source, src / name, ignore=shutil.ignore_patterns("__pycache__"))
        else:
            shutil.copy2(source, src / name)
    out = tmp_path_factory.mktemp("dist")
    pip_wheel = [sys.executable, "-m", "pip", "wheel", "--no-deps", "--no-build-isolation"]
    build = subprocess.run(
        [*pip_wheel, "--no-index", "-q", "-w", str(out), str(src)],
        capture_output=True,
        text=True,
        timeout=TIMEOUT,
        check=False,
    )
    assert build.returncode == 0, build.stderr[-3000:]
    (found,) = out.glob("pa_osc-*.whl")
    return found


def test_the_fresh_venv_sees_the_dev_packages_but_not_the_checkout(fresh: FreshVenv) -> None:
    done = fresh.python_code("import numpy, pinocchio, proxsuite, xacro, yaml; print('ok')")
    assert done.returncode == 0, done.stderr
    done = fresh.python_code("import pa_osc")
    assert done.returncode != 0
    assert "No module named 'pa_osc'" in done.stderr


def test_the_wheel_carries_the_template_and_the_reference_configs(wheel: Path) -> None:
    names = set(zipfile.ZipFile(wheel).namelist())
    assert "pa_osc/data/urdf/pa_arm.urdf.xacro" in names
    assert "pa_osc/py.typed" in names
    for kind in ("robots", "scenarios", "rigs", "sweeps"):
        folder = ROOT / "pa_osc" / "data" / "configs" / kind
        shipped = {p.name for p in folder.iterdir() if p.suffix in (".yaml", ".urdf")}
        assert any(name.endswith(".yaml") for name in shipped)
        prefix = f"pa_osc/data/configs/{kind}/"
        in_wheel = {n.removeprefix(prefix) for n in names if n.startswith(prefix)}
        assert in_wheel == shipped, kind


@pytest.fixture(scope="module")
def installed(fresh: FreshVenv, wheel: Path) -> FreshVenv:
    """The fresh venv with the wheel installed (no dependencies, no index)."""
    before = fresh.python_code("import pa_osc")
    assert "No module named 'pa_osc'" in before.stderr, "the checkout leaks into the venv"
    done = fresh.run(
        fresh.python, "-m", "pip", "install", "-q", "--no-deps", "--no-index",
        "--ignore-installed", "--disable-pip-version-check", wheel,
    )  # fmt: skip
    assert done.returncode == 0, done.stderr[-3000:]
    return fresh


def test_pa_osc_is_imported_from_the_wheel(installed: FreshVenv) -> None:
    done = installed.python_code(
        "import json, pa_osc; r = pa_osc.Robot.uniform(3); "
        "print(json.dumps({'file': pa_osc.__file__, 'n': r.n}))"
    )
    assert done.returncode == 0, done.stderr
    report = json.loads(done.stdout.strip().splitlines()[-1])
    assert Path(report["file"]).is_relative_to(installed.site)
    assert _checkout_free(report["file"])
    assert report["n"] == 3


@pytest.mark.parametrize("command", [[], ["simulate"], ["paper"], ["bench"]])
def test_the_console_script_answers_help(installed: FreshVenv, command: list[str]) -> None:
    script = installed.bin / "pa-osc"
    assert script.is_file()
    done = installed.run(script, *command, "--help")
    assert done.returncode == 0, done.stderr
    assert done.stdout.startswith(f"usage: pa-osc{' ' + command[0] if command else ''}")


def test_simulate_finds_the_reference_case_by_name(installed: FreshVenv) -> None:
    """The README's command, by name, from an unrelated directory: the shipped case runs."""
    out = installed.elsewhere / "out" / "pa2_stabilization.npz"
    done = installed.run(
        installed.bin / "pa-osc", "simulate", "pa2_stabilization", "--out", out, "--no-progress"
    )
    assert done.returncode == 0, done.stderr
    assert "final" in done.stdout
    with np.load(out) as data:
        t, err = data["t"], data["err"]
        meta = json.loads(str(data["meta"]))
    expected = Scenario.from_yaml(ROOT / "configs" / "scenarios" / "pa2_stabilization.yaml")
    assert t[0] == 0.0 and t[-1] == pytest.approx(expected.duration)
    assert err[-1] < 1e-3 * err[0]  # it ran the real case, not an empty file
    assert meta["scenario"] == "pa2_stabilization"
    # the scenario file and the URDF template came from the installed wheel
    assert Path(meta["scenario_file"]).is_relative_to(installed.site)
    assert "<robot" in meta["robot_urdf"]


def test_bench_finds_its_reference_scenario_from_outside(installed: FreshVenv) -> None:
    """A smoke run (not a measurement: no time is asserted) of `pa-osc bench` by default."""
    done = installed.run(
        installed.bin / "pa-osc", "bench", "--quick", "--sizes", "3", "--iterations", "20",
        "--repeats", "1",
    )  # fmt: skip
    assert done.returncode == 0, done.stderr
    assert "rollout pa2_stabilization" in done.stdout
    assert "| 3 | pd |" in done.stdout and "| 3 | id |" in done.stdout
