"""Watching rollouts: a Meshcat replay in the browser, live or as one offline HTML file.

Importing this package is cheap: meshcat, Tornado and Pinocchio's kinematics load
when a function below is first called. Without meshcat installed they raise
ImportError with the install hint (``pip install 'pa_osc[viz]'``).

* :func:`build_replay_scene` turns a rollout into the Meshcat commands that draw and
  animate it (:mod:`pa_osc.viz.meshcat_scene`; the arm's shapes come from the URDF's
  visuals, :mod:`pa_osc.viz.urdf_visuals`).
* :func:`build_model_replay_scene` does the same for any URDF with its meshes (STL,
  Collada, OBJ) on a free-flying, planar or fixed base, from times and Pinocchio
  configurations (:mod:`pa_osc.viz.model_scene`); :func:`replay_inputs` reads those
  from a rollout whose meta names a ``root_joint`` (:mod:`pa_osc.viz.model_replay`).
* :func:`write_replay_html` writes a self-contained animated replay (no server, no
  network; play / pause / scrub in the page's Meshcat controls).
* :func:`serve_replay` starts a viewer server on 127.0.0.1 and returns a
  :class:`ReplayServer` (``.url``, ``.close()``, a context manager).
* :func:`show_replay` puts the replay inline in a notebook.
* :func:`plot_rollout` draws the paper-style matplotlib figure (:mod:`pa_osc.viz.plots`).

The command-line flags that drive these (``--viz``, ``--html``, …) live with the CLI,
in :mod:`pa_osc.cli.viz_args`.
"""

from __future__ import annotations

import importlib
from typing import TYPE_CHECKING, Any

if TYPE_CHECKING:
    from pa_osc.viz.html_export import replay_html, show_replay, write_replay_html
    from pa_osc.viz.meshcat_scene import ReplayScene, build_replay_scene
    from pa_osc.viz.model_replay import ModelReplayInputs, replay_inputs
    from pa_osc.viz.model_scene import build_model_replay_scene
    from pa_osc.viz.plots import plot_rollout
    from pa_osc.viz.server import ReplayServer, serve_replay

__all__ = [
    "ModelReplayInputs",
    "ReplayScene",
    "ReplayServer",
    "build_model_replay_scene",
    "build_replay_scene",
    "plot_rollout",
    "replay_html",
    "replay_inputs",
    "serve_replay",
    "show_replay",
    "write_replay_html",
]

_LAZY = {
    "ReplayScene": "pa_osc.viz.meshcat_scene",
    "build_replay_scene": "pa_osc.viz.meshcat_scene",
    "ModelReplayInputs": "pa_osc.viz.model_replay",
    "replay_inputs": "pa_osc.viz.model_replay",
    "build_model_replay_scene": "pa_osc.viz.model_scene",
    "replay_html": "pa_osc.viz.html_export",
    "show_replay": "pa_osc.viz.html_export",
    "write_replay_html": "pa_osc.viz.html_export",
    "ReplayServer": "pa_osc.viz.server",
    "serve_replay": "pa_osc.viz.server",
    "plot_rollout": "pa_osc.viz.plots",
}


def __getattr__(name: str) -> Any:
    module = _LAZY.get(name)
    if module is None:
        raise AttributeError(f"module 'pa_osc.viz' has no attribute {name!r}")
    value = getattr(importlib.import_module(module), name)
    globals()[name] = value
    return value


def __dir__() -> list[str]:
    return sorted(set(globals()) | set(__all__))
