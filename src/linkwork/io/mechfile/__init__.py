"""Mechanism files (TOML): read, validate and write a :class:`~linkwork.loops.Mechanism`.

A mechanism file describes bodies and joints as a graph that may contain loops —
each joint names its parent and child body and its frame's placement on **both**,
which URDF cannot express — plus named points, extra constraints, the actuated
joints and a ``[parameters]`` table.  The format is documented, key by key, in
``docs/file-format.md``.

* :func:`load_mechanism` — a ``.toml`` file, a ``.urdf`` file, or the name of a
  file shipped with the library (``"three_rps"``, ``"puma560"``, …).
* :func:`parse_mechanism` — TOML text.
* :func:`dump_mechanism` / :func:`save_mechanism` — the inverse: plain numbers
  written with ``repr`` precision, so reading the text back gives the same
  mechanism (:func:`mechanisms_equal`), to the last bit.
* :func:`mechanism_from_model` — a tree :class:`~linkwork.model.Model` (a DH arm,
  a URDF robot) as a mechanism with one joint per body.

The modules: :mod:`~linkwork.io.mechfile.reader` (one method per table of the file),
:mod:`~linkwork.io.mechfile.values` (numbers, expressions, rotations, ``[parameters]``),
:mod:`~linkwork.io.mechfile.lines` (line numbers; :class:`MechanismFileError`),
:mod:`~linkwork.io.mechfile.vocabulary` (tables, keys, joint types from :mod:`linkwork.joints`),
:mod:`~linkwork.io.mechfile.writer`, :mod:`~linkwork.io.mechfile.compare` and
:mod:`~linkwork.io.mechfile.convert`.  The shipped files' catalogue is
:mod:`linkwork.mechanisms.catalogue` (its names are re-exported here).

Safety: the text is read by the standard library's ``tomllib``; parameter
expressions (``"a*sqrt(3)"``) go to :func:`linkwork.io.expressions.evaluate`, a
recursive-descent parser over floats — nothing is passed to ``eval``, ``exec`` or
``sympify``.

Every problem is a :class:`MechanismFileError` (a :class:`~linkwork.errors.ModelError`)
whose message is ``"<file>: line N: <key path>: <problem>"``; ``joint[2]`` is the
second ``[[joint]]`` table of the file (counting from 1).

>>> m = parse_mechanism('''
... [mechanism]
... name = "pendulum"
... [parameters]
... L = 0.5
... [[joint]]
... name = "theta"
... type = "R"
... parent = "ground"
... child = "rod"
... axis = [0, 1, 0]
... [[point]]
... name = "bob"
... body = "rod"
... xyz = [0, 0, "-L"]
... ''')
>>> m.name, m.actuated, m.points["bob"][1].tolist()
('pendulum', ('theta',), [0.0, 0.0, -0.5])
>>> mechanisms_equal(parse_mechanism(dump_mechanism(m)), m)
True
>>> parse_mechanism('[mechanism]\\nname = "x"\\n[[joint]]\\nname = "j"\\ntype = "R"\\nparent = "ground"\\n'
...                 'chlid = "b"\\n')
Traceback (most recent call last):
...
linkwork.io.mechfile.MechanismFileError: <string>: line 7: joint[1]: unknown key 'chlid'; did you mean 'child'?
"""

from ...mechanisms.catalogue import (SHIPPED_DIR, SHIPPED_NAMES, shipped_builders, shipped_mechanism_texts,
                                     shipped_mechanisms, write_shipped_mechanisms)
from .compare import mechanism_differences, mechanisms_equal
from .convert import mechanism_from_model
from .lines import MechanismFileError
from .reader import load_mechanism, parse_mechanism
from .vocabulary import CONSTRAINT_TYPES, JOINT_TYPES
from .writer import dump_mechanism, save_mechanism

__all__ = [
    "MechanismFileError", "load_mechanism", "parse_mechanism", "dump_mechanism", "save_mechanism",
    "mechanism_from_model", "mechanisms_equal", "mechanism_differences", "shipped_mechanisms",
    "shipped_mechanism_texts", "write_shipped_mechanisms", "shipped_builders", "SHIPPED_DIR", "SHIPPED_NAMES",
    "JOINT_TYPES", "CONSTRAINT_TYPES",
]
