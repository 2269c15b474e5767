"""Every notebook in notebooks/ runs top to bottom (nbclient) and is stored without outputs."""

from __future__ import annotations

import os
from pathlib import Path

import pytest

from tests.support.erd_robots import needs_robots

nbformat = pytest.importorskip("nbformat")
nbclient = pytest.importorskip("nbclient")
pytest.importorskip("ipykernel")

NOTEBOOK_DIR = Path(__file__).resolve().parent.parent / "notebooks"
NOTEBOOKS = sorted(NOTEBOOK_DIR.glob("*.ipynb"))
CELL_TIMEOUT = 240  # [s]
# the optional extras' packages a notebook runs on (a replay needs meshcat, the rig twin
# python-can); 06 loads the UR5 of example-robot-data
NEEDS = {
    "01_quickstart": ("meshcat",),
    "03_any_n": ("meshcat",),
    "04_rig": ("meshcat", "can"),
    "05_momentum": ("meshcat",),
    "07_identification": ("can",),
}


def _runnable(path: Path) -> object:
    marks = [pytest.mark.needs(*NEEDS.get(path.stem, ()))]
    if path.stem == "06_space_robot":
        marks.append(needs_robots)
    return pytest.param(path, marks=marks, id=path.stem)


def test_the_story_notebooks_exist() -> None:
    names = [path.stem for path in NOTEBOOKS]
    for expected in ("01_quickstart", "02_paper_cases", "03_any_n", "05_momentum"):
        assert expected in names


@pytest.mark.parametrize("path", NOTEBOOKS, ids=[p.stem for p in NOTEBOOKS])
def test_notebook_is_stored_without_outputs(path: Path) -> None:
    notebook = nbformat.read(path, as_version=4)
    nbformat.validate(notebook)
    for cell in notebook.cells:
        if cell.cell_type == "code":
            assert cell.outputs == [], f"{path.name}: strip the outputs before committing"
            assert cell.execution_count is None, f"{path.name}: strip the execution counts"


@pytest.mark.parametrize("path", [_runnable(path) for path in NOTEBOOKS])
def test_notebook_runs_top_to_bottom(
    path: Path, tmp_path: Path, monkeypatch: pytest.MonkeyPatch
) -> None:
    monkeypatch.setenv("PA_OSC_NOTEBOOK_FAST", "1")
    monkeypatch.setenv("MPLBACKEND", "module://matplotlib_inline.backend_inline")
    monkeypatch.chdir(tmp_path)  # anything a notebook writes lands in tmp_path
    notebook = nbformat.read(path, as_version=4)
    client = nbclient.NotebookClient(
        notebook,
        timeout=CELL_TIMEOUT,
        kernel_name="python3",
        resources={"metadata": {"path": str(NOTEBOOK_DIR)}},
    )
    client.execute()  # raises CellExecutionError, with the traceback, on any error
    outputs = [out for cell in notebook.cells if cell.cell_type == "code" for out in cell.outputs]
    assert not [out for out in outputs if out.get("output_type") == "error"]
    images = [out for out in outputs if "image/png" in out.get("data", {})]
    assert images, f"{path.name} drew no matplotlib figure"
    if path.stem in ("01_quickstart", "03_any_n", "04_rig", "05_momentum"):
        html = [out["data"]["text/html"] for out in outputs if "text/html" in out.get("data", {})]
        assert any("<iframe srcdoc=" in text for text in html), "no inline Meshcat replay"
    assert os.environ["PA_OSC_NOTEBOOK_FAST"] == "1"
