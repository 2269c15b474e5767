"""Optional parts, checked before any work: a command that needs an extra that is not
installed stops at once with the ``pip install 'pa_osc[…]'`` line, not with an
ImportError traceback after minutes of simulation."""

from __future__ import annotations

import importlib.util

from pa_osc.errors import ConfigError

__all__ = ["EXTRAS", "installed", "require"]

EXTRAS: dict[str, tuple[str, ...]] = {
    "viz": ("meshcat",),
    "sweep": ("pandas", "pyarrow"),
    "rig": ("can",),
}
"""The modules each extra of pyproject.toml provides that the commands import."""


def installed(module: str) -> bool:
    """Whether ``module`` can be imported (found without importing it)."""
    try:
        return importlib.util.find_spec(module) is not None
    except (ImportError, ValueError):
        return False


def require(extra: str, what: str) -> None:
    """Refuse ``what`` (e.g. ``"--html"``) if a module of ``extra`` is missing.

    Raises:
        ConfigError: naming the missing modules and the install command.
    """
    missing = [module for module in EXTRAS[extra] if not installed(module)]
    if missing:
        raise ConfigError(
            f"{what} needs {', '.join(missing)}, which is not installed; "
            f"pip install 'pa_osc[{extra}]'"
        )
