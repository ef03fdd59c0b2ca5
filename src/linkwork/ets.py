"""Elementary transform sequences (ETS), as the Robotics Toolbox writes them, to a :class:`Model`.

An ETS is a product, read left to right, of elementary transforms: rotations ``Rx Ry Rz`` about and
translations ``tx ty tz`` along the axes of the current frame.  Each is a constant (``tz(0.333)``,
``Rx(-pi/2)``) or a joint (``Rz()``: its amount is a joint coordinate; ``flip=True`` or a name
``"-q2"`` moves it by −q), as in Corke and Haviland's ``ET.Rz()`` / ``ET.tz(0.333)``:

    T_W,tool(q) = E₁ · E₂ · … · E_m

The model has one body per joint, ``link1 … linkn``: the constants before a joint are folded into
one placement, that joint's frame J in the previous body (the ground for the first), and the joint
moves about/along J's x, y or z (−x, −y, −z when flipped).  So body k's frame is the ETS's frame
just after its k-th joint (the Toolbox's link frame).  The constants after the last joint are the
named frame ``tool`` on the last body.  Joint coordinates are named ``q1 … qn`` unless a joint
carries a name or ``q_names`` is given.

Text (``"tz(0.333) Rz(q1) Rx(-pi/2) Rz(q2)"``) is read by :func:`linkwork.io.ets_text.parse_ets`
with the file's safe arithmetic grammar; ``lw.from_ets`` takes either.

>>> import numpy as np, linkwork as lw
>>> m = from_ets(Rz() * tx(1.0) * Rz() * tx(1.0))            # the planar 2R arm
>>> m.q_names, m.names
(('q1', 'q2'), ('ground', 'link1', 'link2'))
>>> np.round(lw.kinematics(m, [0.0, np.pi / 2]).frame("tool").p, 12) + 0.0
array([1., 1., 0.])
"""

from __future__ import annotations

import re
from dataclasses import dataclass
from typing import Sequence

import numpy as np

from . import backend as bk
from .errors import ModelError, did_you_mean
from .model import Model, ModelBuilder, check_limits, constant
from .so3 import rot_x, rot_y, rot_z

__all__ = ["ET", "ETS", "KINDS", "kind_hint", "Rx", "Ry", "Rz", "tx", "ty", "tz", "as_ets", "from_ets"]

#: the six elementary transforms: three rotations, three translations
KINDS = ("Rx", "Ry", "Rz", "tx", "ty", "tz")
_ROT = {"x": rot_x, "y": rot_y, "z": rot_z}
_UNIT = {"x": (1.0, 0.0, 0.0), "y": (0.0, 1.0, 0.0), "z": (0.0, 0.0, 1.0)}
_NAME = re.compile(r"[A-Za-z_][A-Za-z0-9_]*", re.ASCII)
#: a joint written as text: an optional sign and a coordinate's name
JOINT_NAME = re.compile(r"\s*([+-]?)\s*([A-Za-z_][A-Za-z0-9_]*)\s*", re.ASCII)


def kind_hint(kind) -> str:
    """``"; did you mean 'Rz'?"`` for a misspelt transform (``rz``, ``Tz``, ``Rzz``), else ``""``."""
    same = [k for k in KINDS if isinstance(kind, str) and k.lower() == kind.lower()]
    return f"; did you mean {same[0]!r}?" if same else did_you_mean(kind, KINDS)


def _kind(kind, where: str) -> str:
    if kind not in KINDS:
        raise ModelError(f"{where}: unknown elementary transform {kind!r}{kind_hint(kind)}; "
                         f"use one of {', '.join(KINDS)}")
    return kind


@dataclass(frozen=True)
class ET:
    """One elementary transform: ``kind`` in :data:`KINDS`; ``value`` the angle (rad) or length of a
    constant, ``None`` for a joint.  A joint may be ``flip``-ped (it moves by −q), ``name``-d (its
    coordinate's name) and limited (``qlim`` = (lower, upper)).  ``a * b`` chains transforms into an
    :class:`ETS`.  Build them with :func:`Rx` … :func:`tz`.

    >>> str(Rx(-1.5)), str(Rz(name="theta", flip=True)), Rz().is_joint
    ('Rx(-1.5)', 'Rz(-theta)', True)
    """

    kind: str
    value: object = None
    flip: bool = False
    name: str | None = None
    qlim: tuple | None = None

    def __post_init__(self):
        where = f"ET {self.kind!r}"
        _kind(self.kind, where)
        if self.value is None:
            if not isinstance(self.flip, (bool, np.bool_)):
                raise ModelError(f"{where}: flip must be True or False, got {self.flip!r}")
            if self.name is not None and not (isinstance(self.name, str) and _NAME.fullmatch(self.name)):
                raise ModelError(f"{where}: a joint's name must be an identifier (q2, theta), got {self.name!r}")
            object.__setattr__(self, "qlim", check_limits(self.qlim, f"{where} joint"))
            return
        if self.flip or self.name is not None or self.qlim is not None:
            raise ModelError(f"{self.kind}({self.value!r}) is a constant: flip, name and qlim are for joints "
                             f"(give no value: {self.kind}(), {self.kind}(name='q1'))")
        arr = constant(self.value, f"{self.kind}({self.value!r})")
        if arr.shape != ():
            raise ModelError(f"{self.kind}: the value must be one number or SymPy expression, got {self.value!r}")
        if arr.dtype != object and not np.isfinite(arr):
            raise ModelError(f"{self.kind}({self.value!r}): the value is not finite")
        object.__setattr__(self, "value", arr[()] if arr.dtype == object else float(arr))

    @property
    def is_joint(self) -> bool:
        """Whether the amount is a joint coordinate."""
        return self.value is None

    @property
    def is_rotation(self) -> bool:
        """Rx, Ry, Rz (a revolute joint when it is one), else a translation (prismatic)."""
        return self.kind[0] == "R"

    @property
    def axis(self) -> str:
        """``"x"``, ``"y"`` or ``"z"``."""
        return self.kind[1]

    def text(self, k: int | None = None) -> str:
        """The transform as text :func:`linkwork.io.ets_text.parse_ets` reads back (numbers exactly, by
        ``repr``); an unnamed joint is written ``q<k>`` (``k`` its 1-based joint number), or ``()``."""
        if self.is_joint:
            q = self.name if self.name is not None else "" if k is None else f"q{k}"
            return f"{self.kind}({'-' if self.flip and q else ''}{q})"
        return f"{self.kind}({self.value!r})"

    def __str__(self) -> str:
        return self.text()

    def __repr__(self) -> str:
        return f"ET({self.text()})"

    def __mul__(self, other) -> "ETS":
        return ETS((self,)) * other

    def __rmul__(self, other) -> "ETS":
        return as_ets(other, "the left factor") * ETS((self,))


class ETS(tuple):
    """A sequence of :class:`ET` (a tuple): ``ETS([Rz(), tx(1.0)])``, or ``Rz() * tx(1.0)``.

    ``str()`` is its text (``"Rz(q1) tx(1.0)"``, joints numbered), which
    :func:`linkwork.io.ets_text.parse_ets` reads back; ``n`` counts the joints; ``structure`` is
    their types, ``"RRP"``.

    >>> e = tz(0.5) * Rz() * tx(1.0) * tz()
    >>> str(e), e.n, e.structure
    ('tz(0.5) Rz(q1) tx(1.0) tz(q2)', 2, 'RP')
    >>> e[1:3]
    ETS('Rz(q1) tx(1.0)')
    """

    def __new__(cls, items=()):
        items = tuple(items)
        for i, e in enumerate(items):
            if not isinstance(e, ET):
                raise ModelError(f"ETS item {i + 1} must be an ET (Rz(), tz(0.3)), got {e!r}")
        return super().__new__(cls, items)

    def __getitem__(self, i):
        out = super().__getitem__(i)
        return ETS(out) if isinstance(i, slice) else out

    def __mul__(self, other) -> "ETS":
        return ETS(tuple(self) + tuple(as_ets(other, "the right factor")))

    def __rmul__(self, other) -> "ETS":
        return ETS(tuple(as_ets(other, "the left factor")) + tuple(self))

    def __add__(self, other) -> "ETS":
        return self * other

    __radd__ = __rmul__

    @property
    def n(self) -> int:
        """The number of joints."""
        return sum(e.is_joint for e in self)

    @property
    def structure(self) -> str:
        """One letter per joint, in order: R (a rotation) or P (a translation)."""
        return "".join("R" if e.is_rotation else "P" for e in self if e.is_joint)

    def __str__(self) -> str:
        out, k = [], 0
        for e in self:
            k += e.is_joint
            out.append(e.text(k if e.is_joint else None))
        return " ".join(out)

    def __repr__(self) -> str:
        return f"ETS({str(self)!r})"


def _make(kind: str):
    def factory(value=None, *, flip: bool = False, name: str | None = None, qlim=None) -> ET:
        if isinstance(value, str):                       # a joint named by text: "q2", "-q2"
            m = JOINT_NAME.fullmatch(value)
            if not m:
                raise ModelError(f"{kind}({value!r}): a text value names a joint (q2, -q2); give numbers "
                                 "as numbers, or read text with linkwork.io.ets_text.parse_ets")
            if name is not None:
                raise ModelError(f"{kind}({value!r}, name={name!r}): give the name once")
            return ET(kind, None, flip != (m.group(1) == "-"), m.group(2), qlim)
        return ET(kind, value, flip, name, qlim)

    what = "rotation about" if kind[0] == "R" else "translation along"
    factory.__name__ = factory.__qualname__ = kind
    factory.__doc__ = (f"A {what} {kind[1]}: ``{kind}(v)`` a constant (rad or length), ``{kind}()`` a joint "
                       f"(``flip=True``, ``name=``, ``qlim=``; ``{kind}(\"q2\")`` / ``{kind}(\"-q2\")`` a named "
                       "one).")
    return factory


Rx, Ry, Rz, tx, ty, tz = (_make(k) for k in KINDS)


def _item(x, i: int) -> ET:
    """One item of a sequence: an ET, or a tuple (kind,) / (kind, value) / (kind, "q2") / (kind, "-q2")."""
    if isinstance(x, ET):
        return x
    if isinstance(x, (tuple, list)) and 1 <= len(x) <= 2 and isinstance(x[0], str):
        _kind(x[0], f"ETS item {i + 1}")
        return _make(x[0])(x[1] if len(x) == 2 else None)
    raise ModelError(f"ETS item {i + 1} must be an ET (Rz(), tz(0.3)) or a tuple (kind, value), e.g. "
                     f"('tz', 0.3), ('Rz',) or ('Rz', 'q2'); got {x!r}")


def as_ets(sequence, what: str = "the sequence") -> ETS:
    """An :class:`ETS` from an ETS, one ET, or a list of ETs and tuples (``("tz", 0.3)``, ``("Rz",)``,
    ``("Rz", "-q2")``); text is refused here (read it with :func:`linkwork.io.ets_text.parse_ets`)."""
    if isinstance(sequence, ETS):
        return sequence
    if isinstance(sequence, ET):
        return ETS((sequence,))
    if isinstance(sequence, str):
        raise ModelError(f"{what} is text: read it with linkwork.io.ets_text.parse_ets, or call lw.from_ets "
                         "(which takes text)")
    if not isinstance(sequence, Sequence):
        raise ModelError(f"{what} must be a sequence of elementary transforms, got {type(sequence).__name__}")
    out = []
    for i, x in enumerate(sequence):
        out.extend(x if isinstance(x, ETS) else (_item(x, i),))
    return ETS(out)


def _placement(e: ET):
    """(R, p) of the constant ``e``."""
    v = e.value
    sym = bk.is_symbolic(v)
    if e.is_rotation:
        return _ROT[e.axis](bk.asarray(v, symbolic=True) if sym else v), np.zeros(3)
    p = np.array([0, 0, 0], dtype=object) if sym else np.zeros(3)
    p["xyz".index(e.axis)] = v
    return np.eye(3), p


def _joint_names(seq: ETS, q_names) -> list[str]:
    joints = [e for e in seq if e.is_joint]
    if q_names is not None:
        if isinstance(q_names, str) or len(q_names) != len(joints):
            raise ModelError(f"q_names must give {len(joints)} names, one per joint, got {q_names!r}")
        names = [str(n) for n in q_names]
    else:
        names = [e.name if e.name is not None else f"q{k + 1}" for k, e in enumerate(joints)]
    seen = {}
    for k, n in enumerate(names):
        if n in seen:
            raise ModelError(f"joint name {n!r} is used by joints {seen[n] + 1} and {k + 1}: every joint of an "
                             "ETS needs its own coordinate (coupled joints are not supported)")
        seen[n] = k
    return names


def from_ets(sequence, *, name: str | None = None, q_names: Sequence[str] | None = None,
             tool: str | None = "tool") -> Model:
    """A serial :class:`Model` from an elementary transform sequence (see the module docstring).

    ``sequence``: an :class:`ETS` (``tz(0.333) * Rz() * …``), or a list of ETs and tuples
    (``[("tz", 0.333), ("Rz",), ("Rx", -np.pi / 2), ("Rz", "q2")]``); values may be SymPy expressions
    (a symbolic model).  ``name``: the prefix of the body names (default ``"link"``: link1 … linkn).
    ``q_names``: the coordinates' names (default: each joint's own name, else q1 … qn).  ``tool``: the
    name of the frame the constants after the last joint make (identity if there are none), or None
    for no such frame (then the sequence must end with a joint).

    >>> m = from_ets([("tz", 0.3), ("Rz",), ("tx", 0.5), ("tz", "-d")])
    >>> m.joint_type[1:], m.q_names, m.axis[2].tolist()
    (('R', 'P'), ('q1', 'd'), [0.0, 0.0, -1.0])
    """
    seq = as_ets(sequence)
    prefix = "link" if name is None else name
    if not isinstance(prefix, str) or not prefix:
        raise ModelError(f"name (the body names' prefix) must be a non-empty string, got {name!r}")
    if seq.n == 0:
        raise ModelError(f"the ETS {str(seq)!r} has no joint: write a joint as Rz() or tz(q1)" if seq else
                         "the ETS is empty: give at least one joint (Rz(), tz(q1), …)")
    names = _joint_names(seq, q_names)
    b = ModelBuilder()
    R, p = np.eye(3), np.zeros(3)
    parent, k = "ground", 0
    for e in seq:
        if not e.is_joint:
            R_e, p_e = _placement(e)
            R, p = R @ R_e, p + R @ p_e
            continue
        axis = [-c if c else 0.0 for c in _UNIT[e.axis]] if e.flip else _UNIT[e.axis]
        parent = b.add_body(f"{prefix}{k + 1}", parent, "R" if e.is_rotation else "P", q_name=names[k], R=R,
                            xyz=p, axis=axis, limits=e.qlim, where=f"ETS joint {k + 1} ({e.text(k + 1)})")
        R, p, k = np.eye(3), np.zeros(3), k + 1
    if tool is not None:
        b.add_frame(tool, parent, xyz=p, R=R)
    elif not seq[-1].is_joint:
        raise ModelError("the ETS ends in constant transforms after its last joint: name the frame they make "
                         "with tool='tool' (tool=None is for a sequence that ends with a joint)")
    return b.build()
