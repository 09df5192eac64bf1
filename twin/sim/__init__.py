"""The MuJoCo twin: cell models, robot API, sheet parts with plastic hinges, grip and fold
rehearsal, virtual test bends.  Import the submodules (``twin.sim.robot`` ...); this
package imports nothing heavy.  Without a display, MuJoCo's offscreen rendering defaults
to EGL (set ``MUJOCO_GL`` to override); this must happen before ``import mujoco``."""

import os as _os

if not _os.environ.get("DISPLAY"):
    _os.environ.setdefault("MUJOCO_GL", "egl")
    _os.environ.setdefault("PYOPENGL_PLATFORM", "egl")

__all__ = ["bendtest", "calibrate_demo", "cell", "die", "faults", "fold", "grip", "hinge", "ik", "media", "poses",
           "rehearse", "rehearse_fold", "robot", "sheet", "trajectory"]
