"""Hardware layer: rig config, joint↔motor mapping, VESC CAN codec, encoders, emulated rig,
runner. Optional: needs python-can (``pip install 'pa_osc[rig]'``); the core never imports
it. Submodules load on use: ``from pa_osc.hardware.session import open_session``.
"""

from pa_osc.hardware.errors import RigError, RigFault

__all__ = ["RigError", "RigFault"]
