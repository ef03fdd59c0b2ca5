"""xacro files expanded to URDF text, on request: :func:`expand_xacro` (the ``xacro`` extra, xacrodoc).

A ``.urdf.xacro`` file is a macro program, not a description: its ``${…}`` expressions and
``<xacro:if value=…>`` conditions are evaluated as Python by the xacro processor (with builtins
removed, but evaluated all the same), and ``<xacro:include>`` reads other files.  linkwork never
evaluates text from a file itself, so it expands xacro only when asked — ``load_urdf(path,
xacro={...})``, or ``--xacro [NAME=VALUE …]`` on the command line — through the ROS project's own
``xacro`` package as packaged by `xacrodoc <https://pypi.org/project/xacrodoc/>`_ (no ROS
installation needed; ``package://`` paths resolved by walking up from the file).  Only for files you
trust.  Without the request a xacro file is refused with the way round it.

>>> import tempfile, pathlib
>>> src = ('<robot name="r" xmlns:xacro="http://www.ros.org/wiki/xacro">'
...        '<xacro:property name="l" value="0.5"/><link name="a"/><link name="b"/>'
...        '<joint name="j" type="revolute"><parent link="a"/><child link="b"/>'
...        '<origin xyz="${2*l} 0 0"/><limit lower="-1" upper="1" effort="1" velocity="1"/></joint></robot>')
>>> with tempfile.TemporaryDirectory() as d:
...     p = pathlib.Path(d) / "r.urdf.xacro"
...     _ = p.write_text(src)
...     '<origin xyz="1.0 0 0"/>' in expand_xacro(p)
True
"""

from __future__ import annotations

import os
from collections.abc import Mapping
from pathlib import Path

from ..errors import ModelError

__all__ = ["expand_xacro", "is_xacro_path", "XACRO_HINT"]

XACRO_HINT = "expanding xacro needs xacrodoc: pip install 'linkwork[xacro]'"


def is_xacro_path(path) -> bool:
    """Whether a path names a xacro file (``.xacro``, e.g. ``robot.urdf.xacro``)."""
    return isinstance(path, (str, os.PathLike)) and Path(path).suffix.lower() == ".xacro"


def _args(args) -> dict:
    if args is None or args is True:
        return {}
    if not isinstance(args, Mapping):
        raise ModelError(f"xacro arguments must map names to values, got {type(args).__name__}")
    out = {}
    for k, v in args.items():
        if not isinstance(k, str) or not k or isinstance(v, bool) or not isinstance(v, (str, int, float)):
            raise ModelError(f"xacro argument {k!r}={v!r}: expected a name and a string or number")
        out[k] = str(v)
    return out


def expand_xacro(path, args=None) -> str:
    """The URDF text of the xacro file ``path`` with the ``<xacro:arg>`` values ``args`` (name -> value).

    A ModelError names the file when it cannot be read or expanded (xacro's own message, one line);
    an ImportError names the ``xacro`` extra when xacrodoc is missing.
    """
    subargs = _args(args)
    try:
        from xacrodoc import XacroDoc
    except ImportError as e:
        raise ImportError(XACRO_HINT) from e
    p = Path(path)
    if not p.is_file():
        raise ModelError(f"cannot read xacro file {str(p)!r}: no such file")
    try:
        return XacroDoc.from_file(p, subargs=subargs).to_urdf_string()
    except Exception as e:  # noqa: BLE001 - xacro raises XacroException, XML, OS and evaluation errors
        why = " ".join(str(e).split()) or type(e).__name__
        raise ModelError(f"{p}: xacro could not expand the file: {why[:300]}") from None
