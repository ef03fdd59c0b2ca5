"""Reading and writing model descriptions.

* :func:`load_urdf` / :func:`parse_urdf` — a URDF file or text to a
  :class:`~linkwork.model.Model` (safe parsing: no DTDs, no entities, no eval).
* :func:`load_mjcf` / :func:`parse_mjcf` — a MuJoCo MJCF file or text to a Model, or to a
  :class:`~linkwork.loops.Mechanism` when it has ``<equality>`` connect/weld constraints (docs/mjcf.md).
* :func:`to_urdf` / :func:`save_urdf`, :func:`to_mjcf` / :func:`save_mjcf` — a Model as URDF, a Model or a
  Mechanism as MJCF with its loops as equality constraints (docs/export.md).
* :func:`load_mechanism` / :func:`parse_mechanism` — a mechanism file (TOML, loops
  allowed; see docs/file-format.md), a URDF file or a shipped mechanism's name to a
  :class:`~linkwork.loops.Mechanism`; :func:`save_mechanism` / :func:`dump_mechanism`
  write one back (exactly); :func:`mechanism_from_model` turns a tree model into one;
  :func:`shipped_mechanisms` lists the shipped files (:mod:`linkwork.mechanisms.catalogue`).
"""

from .mechfile import (MechanismFileError, dump_mechanism, load_mechanism, mechanism_differences,
                       mechanism_from_model, mechanisms_equal, parse_mechanism, save_mechanism,
                       shipped_mechanisms)
from .mjcf import load_mjcf, parse_mjcf
from .mjcf_writer import save_mjcf, to_mjcf
from .urdf import URDF_JOINT_TYPES, load_urdf, parse_urdf
from .urdf_writer import save_urdf, to_urdf

__all__ = ["load_urdf", "parse_urdf", "load_mjcf", "parse_mjcf", "to_urdf", "save_urdf", "to_mjcf", "save_mjcf", "URDF_JOINT_TYPES", "load_mechanism", "parse_mechanism",
           "save_mechanism", "dump_mechanism", "mechanism_from_model", "mechanisms_equal",
           "mechanism_differences", "shipped_mechanisms", "MechanismFileError"]
