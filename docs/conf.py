"""Sphinx configuration of the pa_osc documentation site (``make docs``).

The pages of ``docs/`` are Markdown (MyST); the API reference is generated from the
Google-style docstrings (autodoc + napoleon), one page per public module, by
:func:`write_api_pages` each time the site is built, so a module added to the package
gets its page without editing this file. ``make docs`` builds with ``-W --keep-going``:
any warning fails it — a module that does not import, a docstring that is not valid
reST, an ambiguous or duplicate object, a page outside every toctree, a MyST link to a
missing page. References that resolve to nothing are not warned about (``nitpicky`` is
off): the signatures name numpy and standard-library types, and without network there
is no intersphinx inventory to resolve them against.
"""

from __future__ import annotations

import importlib
import inspect
import os
import pkgutil
import re
import sys
from pathlib import Path
from types import ModuleType
from typing import Any

DOCS = Path(__file__).resolve().parent
ROOT = DOCS.parent
sys.path.insert(0, str(ROOT))  # document the checkout, not an installed copy

project = "pa_osc"
author = "the pa_osc authors"
copyright = "the pa_osc authors"

extensions = [
    "myst_nb",  # MyST Markdown (it loads myst_parser) and the notebooks, executed
    "sphinx.ext.autodoc",
    "sphinx.ext.napoleon",
    "sphinx.ext.mathjax",
    "sphinx.ext.viewcode",
]

source_suffix = {".md": "myst-nb", ".ipynb": "myst-nb", ".rst": "restructuredtext"}
root_doc = "index"
exclude_patterns = ["_build", "Thumbs.db", ".DS_Store", "**.ipynb_checkpoints"]

# MyST: GitHub-style anchors for headings (so `mathematics.md#singularities` works both
# on the forge and here), $…$ math, and tables/definition lists as on GitHub.
myst_heading_anchors = 3
myst_enable_extensions = ["dollarmath", "amsmath", "deflist", "colon_fence"]

# myst-nb: the notebooks of notebooks/ (copied to docs/notebooks/ by
# :func:`copy_notebooks`) and the gallery page run at build time, through jupyter-cache:
# a page whose code did not change is not run again (the cache lives in docs/_build/, so
# `make clean` or a fresh checkout runs everything). Any cell that raises fails the build,
# with its traceback in the log.
nb_execution_mode = "cache"
nb_execution_cache_path = str(DOCS / "_build" / ".jupyter_cache")
nb_execution_timeout = 600  # [s] per cell
nb_execution_raise_on_error = True
nb_execution_show_tb = True
nb_execution_allow_errors = False
nb_merge_streams = True
# The notebooks' short runs (PA_OSC_NOTEBOOK_FAST, as in the test suite) unless
# PA_OSC_DOCS_FULL=1 asks for the full durations; the kernels inherit this environment.
if os.environ.get("PA_OSC_DOCS_FULL") != "1":
    os.environ.setdefault("PA_OSC_NOTEBOOK_FAST", "1")
os.environ.setdefault("MPLBACKEND", "module://matplotlib_inline.backend_inline")

# autodoc + napoleon: Google style; documented in the order of the source.
autodoc_member_order = "bysource"
autodoc_typehints = "signature"
autodoc_class_signature = "separated"
napoleon_google_docstring = True
napoleon_numpy_docstring = False
napoleon_use_ivar = True  # "Attributes:" as fields, not a second description of each field
napoleon_use_rtype = False

html_theme = "furo"
html_title = "pa_osc"
html_static_path: list[str] = []

# Modules that are not part of the API reference: the command line (documented by
# `pa-osc --help` and the README) and `python -m pa_osc`.
SKIP_PREFIXES = ("pa_osc.cli", "pa_osc.__main__")


def _own_members(module: ModuleType) -> list[str]:
    """Public names defined in ``module`` itself (not imported into it)."""
    name = module.__name__
    own = []
    for attr, value in vars(module).items():
        if attr.startswith("_"):
            continue
        if (inspect.isclass(value) or inspect.isfunction(value)) and value.__module__ == name:
            own.append(attr)
    return own


def public_modules() -> list[str]:
    """Every module of pa_osc that defines public API, in import order.

    Private modules are left out: each object is documented once, where it lives.
    Packages are kept: their page shows the package docstring and what it re-exports.
    """
    import pa_osc

    names = ["pa_osc"]
    for info in pkgutil.walk_packages(pa_osc.__path__, "pa_osc."):
        if info.name.startswith(SKIP_PREFIXES) or any(
            part.startswith("_") for part in info.name.split(".")
        ):
            continue
        module = importlib.import_module(info.name)
        if info.ispkg or _own_members(module):
            names.append(info.name)
    return names


def _reexports(module: ModuleType) -> list[tuple[str, str]]:
    """(name, canonical dotted path) of the classes and functions a package re-exports."""
    rows = []
    for attr in getattr(module, "__all__", ()):
        value: Any = getattr(module, attr, None)
        defined = inspect.isclass(value) or inspect.isfunction(value)
        if defined and value.__module__ != module.__name__:
            rows.append((attr, f"{value.__module__}.{value.__qualname__}"))
    return rows


def _page(name: str) -> str:
    """The Markdown of one module's API page."""
    module = importlib.import_module(name)
    # what the module defines itself; names it re-exports are linked below and documented
    # on the page of the module that defines them
    directive = [f".. automodule:: {name}", "   :members:", "   :ignore-module-all:"]
    directive.append("   :show-inheritance:")
    lines = [f"# `{name}`", "", "```{eval-rst}", *directive, "```", ""]
    rows = _reexports(module)
    if rows:
        lines += ["Re-exported here from where they are defined:", ""]
        lines += [f"- {{py:obj}}`{attr} <{target}>`" for attr, target in rows]
        lines.append("")
    return "\n".join(lines)


# In the docstrings |u| is an absolute value (|u| ≤ 10 N·m), never a reST substitution:
# escape such pairs before docutils reads them. Grid-table rows (lines starting with
# "|" or "+") are left alone.
_ABS = re.compile(r"(?<![\\|`])\|(?=[^|\s])([^|`]*?[^|\s])\|(?![|_`])")

# Docstrings that do not parse as reST yet, shown verbatim instead of failing the
# build; each entry says what to fix in the docstring (then delete the entry).
VERBATIM = {
    "pa_osc.hardware.vesc": "the command table's first column is narrower than "
    "``SET_CURRENT_BRAKE``: widen its ==== rule",
}


def _process_docstring(
    app: Any, what: str, name: str, obj: object, options: Any, lines: list[str]
) -> None:
    """Escape |x| pairs; show the docstrings of :data:`VERBATIM` as literal blocks."""
    if name in VERBATIM:
        lines[:] = ["::", ""] + [f"    {line}" for line in lines]
        return
    for i, line in enumerate(lines):
        if not line.lstrip().startswith(("|", "+")):
            lines[i] = _ABS.sub(r"\\|\1\\|", line)


def setup(app: Any) -> None:
    """Sphinx extension hook of this configuration."""
    app.connect("autodoc-process-docstring", _process_docstring)


NOTEBOOKS = ROOT / "notebooks"


def copy_notebooks() -> None:
    """Copy ``notebooks/*.ipynb`` to ``docs/notebooks/`` (generated, not committed).

    Sphinx reads pages only from ``docs/``; the notebooks stay where users open them.
    A notebook finds ``configs/`` by walking up from its working directory, which is
    ``docs/notebooks/`` when myst-nb runs it. Files are rewritten only when they
    changed, so jupyter-cache and Sphinx see an unchanged notebook as unchanged.
    """
    out = DOCS / "notebooks"
    out.mkdir(exist_ok=True)
    wanted = {path.name for path in NOTEBOOKS.glob("*.ipynb")}
    for stale in out.glob("*.ipynb"):
        if stale.name not in wanted:
            stale.unlink()
    for name in sorted(wanted):
        _write_if_changed(out / name, (NOTEBOOKS / name).read_text())
    toc = "\n".join(f"{Path(name).stem}" for name in sorted(wanted))
    index = (
        "# Notebooks\n\n"
        "The notebooks of `notebooks/`, run when this site was built (their code and "
        "outputs as a reader of the notebook sees them). Open them with `jupyter lab "
        "notebooks/` from the repository root to run them yourself.\n\n"
        f"```{{toctree}}\n:maxdepth: 1\n\n{toc}\n```\n"
    )
    _write_if_changed(out / "index.md", index)


def write_api_pages() -> None:
    """Write ``docs/api/<module>.md`` for every public module, and the API index."""
    out = DOCS / "api"
    out.mkdir(exist_ok=True)
    modules = public_modules()
    wanted = {f"{name}.md" for name in modules} | {"index.md"}
    for stale in out.glob("*.md"):
        if stale.name not in wanted:
            stale.unlink()
    for name in modules:
        _write_if_changed(out / f"{name}.md", _page(name))
    toc = "\n".join(modules)
    index = (
        "# API reference\n\n"
        "One page per public module, generated from the docstrings: each object is\n"
        "documented where it lives.\n\n"
        f"```{{toctree}}\n:maxdepth: 1\n\n{toc}\n```\n"
    )
    _write_if_changed(out / "index.md", index)


def _write_if_changed(path: Path, text: str) -> None:
    if not path.exists() or path.read_text() != text:
        path.write_text(text)


write_api_pages()
copy_notebooks()
