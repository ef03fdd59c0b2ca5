"""linkwork — position, velocity and acceleration of every body and point of a
multi-body system, numerically (batched NumPy) and symbolically (SymPy), from one
implementation of the algorithms.

>>> import linkwork as lw
>>> m = lw.mechanisms.planar_3r(1.0, 1.0, 1.0)
>>> kin = lw.kinematics(m, [0.1, 0.2, 0.3], [1.0, 0.0, 0.0], [0.0, 0.0, 0.0])
>>> kin.a_WB_B.shape
(5, 3)

Start-up: ``import linkwork`` loads NumPy and the small core (model, kinematics, loops); every other
submodule and name below is imported on first use (:func:`__getattr__`, PEP 562), and SymPy, Numba and
Matplotlib only by the code that needs them — symbolic input, a compiled engine, a picture.  Measured on
the shared 2-core development machine under load (best of 3-5, ``tests/test_startup.py``): ``import linkwork``
0.31-0.35 s (was 1.2-2.0 s; NumPy alone 0.14-0.23 s), ``linkwork --help`` 0.6-0.9 s (was 1.2-2.3 s).
"""

from __future__ import annotations

import importlib
import sys
import types


class _Package(types.ModuleType):
    """The package's module type: ``lw.kinematics``, ``lw.mobility`` and ``lw.sweep`` are functions, so the import
    system's binding of the same-named submodule (when one is first imported) is not kept."""

    def __setattr__(self, name, value):
        if name in ("kinematics", "mobility", "sweep") and isinstance(value, types.ModuleType):
            return
        super().__setattr__(name, value)


sys.modules[__name__].__class__ = _Package

from . import numba_cache   # noqa: E402

numba_cache.install()       # before any kernel is decorated: our Numba cache files are authenticated (a hook
                            # on Numba's import: Numba itself is not loaded here)

from .errors import ConvergenceError, InputError, LinkworkError, ModelError, SingularityError   # noqa: E402
from . import notebook      # noqa: E402

notebook.install()          # Jupyter display hooks (the top floor attaches them to the classes)

__version__ = "0.1.0"

#: the submodules listed by ``dir(lw)``, imported on first access as ``lw.<name>`` (as is any other submodule)
_SUBMODULES = frozenset((
    "backend", "codegen", "compiled", "engines", "fast", "framemotion", "interop", "io", "joints", "loops",
    "mechanisms", "mobility", "notebook", "platform", "plot", "reduction", "se3", "so3", "symbolic", "testing",
    "ets", "poe",
))

#: name -> the submodule that defines it, imported on first access as ``lw.<name>``
_NAMES = {
    "from_dh": "dh", "CompiledKinematics": "compiled", "compile_kinematics": "compiled",
    "fast_jacobian": "fast", "fast_kinematics": "fast", "load_urdf": "io", "parse_urdf": "io", "load_mjcf": "io", "parse_mjcf": "io",
    "to_urdf": "io", "save_urdf": "io", "to_mjcf": "io", "save_mjcf": "io",
    "jacobian_bias": "jacobians", "FrameMotion": "framemotion",
    "from_poe": "poe", "space_jacobian": "poe_jacobians", "body_jacobian": "poe_jacobians",
    "from_ets": "io.ets_text", "parse_ets": "io.ets_text", "ET": "ets", "ETS": "ets",
    **dict.fromkeys(("jacobian_dot", "hessian", "manipulability", "manipulability_jacobian", "condition_number",
                     "min_singular_value"), "jacobian_family"),
    "BodyState": "kinematics", "Kinematics": "kinematics", "body_step": "kinematics", "joint_vector": "kinematics",
    "jacobian": "engines", "kinematics": "engines",   # the reference or a compiled engine: engine="auto"|...
    **dict.fromkeys(("LoopMotion", "LoopSolution", "LoopWarning", "Mechanism", "MobilityWarning", "NoAssemblyError",
                     "SingularityReport", "SingularityWarning", "assembly_modes", "classify_singularity",
                     "constraint_bias", "constraint_equations", "constraint_jacobian", "constraints", "follow",
                     "motion", "solve"), "loops"),
    "IKSolution": "loops.ik", "inverse_kinematics": "loops.ik",
    "MobilityReport": "mobility", "grubler_kutzbach": "mobility", "mobility": "mobility",
    "PointFrame": "platform", "angular_acceleration": "platform", "angular_velocity": "platform",
    "frame_from_points": "platform",
    "SweepResult": "sweep", "load_sweep": "sweep", "sweep": "sweep",
    "Frame": "model", "Model": "model", "ModelBuilder": "model", "merge_fixed": "reduction", "lock_joints": "reduction",
    "FrameKinematics": "points", "PointKinematics": "points", "frame_kinematics": "points",
    "point_kinematics": "points",
    "view": "viewer",     # the browser viewer (docs/viewer.md); viser is imported when a viewer starts
}


def __getattr__(name: str):
    """``lw.<name>``: import the submodule or the name's module now, and keep the result (PEP 562)."""
    if name in _NAMES:
        value = getattr(importlib.import_module(f"linkwork.{_NAMES[name]}"), name)
    elif name in _SUBMODULES or (name.isidentifier() and not name.startswith("_")):
        try:                                        # any submodule: lw.homotopy, lw.cli, lw.demo, …
            value = importlib.import_module(f"linkwork.{name}")
        except ModuleNotFoundError as e:
            if e.name != f"linkwork.{name}":
                raise
            raise AttributeError(f"module 'linkwork' has no attribute {name!r}") from None
    else:
        raise AttributeError(f"module 'linkwork' has no attribute {name!r}")
    globals()[name] = value
    return value


def __dir__():
    return sorted(set(globals()) | _SUBMODULES | set(_NAMES))


__all__ = [
    "backend", "codegen", "compiled", "engines", "fast", "framemotion", "joints", "notebook", "interop", "io",
    "loops", "mechanisms", "platform", "plot", "reduction", "se3", "so3", "symbolic", "testing", "load_urdf", "parse_urdf", "load_mjcf", "parse_mjcf",
    "to_urdf", "save_urdf", "to_mjcf", "save_mjcf", "from_poe", "space_jacobian", "body_jacobian", "ets", "poe", "from_ets", "parse_ets", "ET", "ETS",
    "jacobian_dot", "hessian", "manipulability", "manipulability_jacobian", "condition_number", "min_singular_value",
    "from_dh", "fast_kinematics", "fast_jacobian", "compile_kinematics", "CompiledKinematics", "merge_fixed", "lock_joints",
    "jacobian", "jacobian_bias", "kinematics", "joint_vector",
    "Kinematics", "Model", "ModelBuilder", "Frame", "FrameMotion", "BodyState", "body_step",
    "PointKinematics", "FrameKinematics", "point_kinematics", "frame_kinematics",
    "Mechanism", "solve", "assembly_modes", "follow", "motion", "classify_singularity", "constraints",
    "constraint_jacobian", "constraint_bias", "constraint_equations", "LoopSolution", "LoopMotion",
    "SingularityReport", "LoopWarning", "SingularityWarning", "MobilityWarning", "NoAssemblyError",
    "inverse_kinematics", "IKSolution",
    "mobility", "grubler_kutzbach", "MobilityReport",
    "frame_from_points", "angular_velocity", "angular_acceleration", "PointFrame",
    "sweep", "load_sweep", "SweepResult", "view",
    "LinkworkError", "ModelError", "InputError", "ConvergenceError", "SingularityError",
]
