"""linkwork — position, velocity and acceleration of every body and point of a
multi-body system, numerically (batched NumPy) and symbolically (SymPy), from one
implementation of the algorithms.

>>> import linkwork as lw
>>> m = lw.mechanisms.planar_3r(1.0, 1.0, 1.0)
>>> kin = lw.kinematics(m, [0.1, 0.2, 0.3], [1.0, 0.0, 0.0], [0.0, 0.0, 0.0])
>>> kin.a_WB_B.shape
(5, 3)
"""

from . import numba_cache

numba_cache.install()       # before any kernel is decorated: our Numba cache files are authenticated

from . import (backend, codegen, compiled, engines, fast, framemotion, interop, io, joints, loops, mechanisms, mobility,
               notebook, platform, plot, reduction, se3, so3, symbolic, testing)
from .dh import from_dh
from .compiled import CompiledKinematics, compile_kinematics
from .fast import fast_jacobian, fast_kinematics
from .io import load_urdf, parse_urdf
from .errors import ConvergenceError, InputError, LinkworkError, ModelError, SingularityError
from .jacobians import jacobian_bias
from .framemotion import FrameMotion
from .kinematics import BodyState, Kinematics, body_step, joint_vector
from .engines import jacobian, kinematics   # the reference or a compiled engine: engine="auto"|"numpy"|...
from .loops import (LoopMotion, LoopSolution, LoopWarning, Mechanism, MobilityWarning, NoAssemblyError,
                    SingularityReport, SingularityWarning, assembly_modes, classify_singularity, constraint_bias,
                    constraint_equations, constraint_jacobian, constraints, follow, motion, solve)
from .loops.ik import IKSolution, inverse_kinematics
from .mobility import MobilityReport, grubler_kutzbach, mobility
from .platform import PointFrame, angular_acceleration, angular_velocity, frame_from_points
from .sweep import SweepResult, load_sweep, sweep
from .model import Frame, Model, ModelBuilder
from .reduction import merge_fixed
from .points import FrameKinematics, PointKinematics, frame_kinematics, point_kinematics

notebook.install()          # Jupyter display hooks (the top floor attaches them to the classes)

__version__ = "0.1.0"

__all__ = [
    "backend", "codegen", "compiled", "engines", "fast", "framemotion", "joints", "notebook", "interop", "io",
    "loops", "mechanisms", "platform", "plot", "reduction", "se3", "so3", "symbolic", "testing", "load_urdf", "parse_urdf",
    "from_dh", "fast_kinematics", "fast_jacobian", "compile_kinematics", "CompiledKinematics", "merge_fixed",
    "jacobian", "jacobian_bias", "kinematics", "joint_vector",
    "Kinematics", "Model", "ModelBuilder", "Frame", "FrameMotion", "BodyState", "body_step",
    "PointKinematics", "FrameKinematics", "point_kinematics", "frame_kinematics",
    "Mechanism", "solve", "assembly_modes", "follow", "motion", "classify_singularity", "constraints",
    "constraint_jacobian", "constraint_bias", "constraint_equations", "LoopSolution", "LoopMotion",
    "SingularityReport", "LoopWarning", "SingularityWarning", "MobilityWarning", "NoAssemblyError",
    "inverse_kinematics", "IKSolution",
    "mobility", "grubler_kutzbach", "MobilityReport",
    "frame_from_points", "angular_velocity", "angular_acceleration", "PointFrame",
    "sweep", "load_sweep", "SweepResult",
    "LinkworkError", "ModelError", "InputError", "ConvergenceError", "SingularityError",
]
