"""The mechanism files shipped with linkwork: their list, the name -> file look-up, and their generator.

Each file of ``linkwork/mechanisms/files`` is written by :func:`write_shipped_mechanisms`
from one of this package's Python builders (:func:`shipped_builders` says which call,
with which numbers); ``tests/test_mechfile.py`` checks that the files are exactly what
the generator writes.  :func:`shipped_mechanisms` is what
:func:`~linkwork.io.load_mechanism` (and so the command line) consults for a bare name
such as ``three_rps``.

>>> sorted(shipped_mechanisms())[:3]
['delta_robot', 'four_bar', 'panda']
>>> shipped_mechanisms()["four_bar"].name
'four_bar.toml'
>>> shipped_builders()["four_bar"][0]
'four_bar(ground=4.0, crank=1.0, coupler=3.0, rocker=3.5)'
"""

from __future__ import annotations

from pathlib import Path

import numpy as np

from . import parallel, serial


def mechanism_from_model(model, name: str):
    """:func:`linkwork.io.mechfile.mechanism_from_model` (imported when a builder runs: ``linkwork.io``
    re-exports this module, so a module-level import would be a circle when this module loads first)."""
    from ..io.mechfile.convert import mechanism_from_model as convert
    return convert(model, name=name)

__all__ = ["SHIPPED_DIR", "SHIPPED_NAMES", "shipped_mechanisms", "shipped_builders",
           "shipped_mechanism_texts", "write_shipped_mechanisms"]

#: the directory of the shipped files (package data)
SHIPPED_DIR = Path(__file__).resolve().parent / "files"

# The Stewart–Gough example geometry (the one the tests use): base points at 0°, 10°, 120°, 130°,
# 240°, 250° on the unit circle, platform points at −20°, 40°, 100°, 160°, 220°, 280° on radius 0.6.
_SG_BASE_DEG = (0, 10, 120, 130, 240, 250)
_SG_PLAT_DEG = (-20, 40, 100, 160, 220, 280)
_RPR_BASE = ((0.0, 0.0), (2.0, 0.0), (0.5, 1.8))
_RPR_PLAT = ((-0.3, -0.2), (0.3, -0.2), (0.0, 0.3))
_SERIAL_ARMS = ("puma560", "stanford_arm", "scara", "ur5", "panda")


def _circle(deg, r) -> np.ndarray:
    """Points at angles ``deg`` (degrees) on the circle of radius ``r`` in the plane z = 0, shape (n, 3)."""
    a = np.deg2rad(deg)
    return r * np.stack([np.cos(a), np.sin(a), 0 * a], 1)


def shipped_builders() -> dict:
    """Name -> (the Python call, as text, and a function returning its Mechanism) of every shipped file.

    Serial arms are tree models, shipped through
    :func:`~linkwork.io.mechfile.mechanism_from_model`.
    """
    P = parallel
    out = {"planar_3r": ("mechanism_from_model(planar_3r(1.0, 1.0, 1.0)): the lecture's planar 3R with unit "
                         "link lengths (l1 = l2 = l3 = 1 m)",
                         lambda: mechanism_from_model(serial.planar_3r(1.0, 1.0, 1.0), name="planar_3r"))}
    for n in _SERIAL_ARMS:
        out[n] = (f"mechanism_from_model({n}())", lambda n=n: mechanism_from_model(getattr(serial, n)(), name=n))
    out.update({
        "four_bar": ("four_bar(ground=4.0, crank=1.0, coupler=3.0, rocker=3.5)",
                     lambda: P.four_bar(ground=4.0, crank=1.0, coupler=3.0, rocker=3.5)),
        "slider_crank": ("slider_crank(crank=1.0, rod=3.0)", lambda: P.slider_crank(1.0, 3.0)),
        "three_rps": ("three_rps(a=0.7, b=1.0): the lecture's numbers", lambda: P.three_rps(0.7, 1.0)),
        "three_rps_ss": ("three_rps_ss(a=0.7, b=1.0): the lecture's numbers", lambda: P.three_rps_ss(0.7, 1.0)),
        "stewart_gough": ("stewart_gough(base, platform): base points at 0, 10, 120, 130, 240, 250 degrees on "
                          "the unit circle,\nplatform points at -20, 40, 100, 160, 220, 280 degrees on radius 0.6 "
                          "(z = 0); home height 1",
                          lambda: P.stewart_gough(_circle(_SG_BASE_DEG, 1.0), _circle(_SG_PLAT_DEG, 0.6))),
        "stewart_gough_ss": ("stewart_gough_ss(base, platform): the stewart_gough geometry, legs as driven "
                             "distances l1..l6",
                             lambda: P.stewart_gough_ss(_circle(_SG_BASE_DEG, 1.0), _circle(_SG_PLAT_DEG, 0.6))),
        "planar_3rpr": (f"planar_3rpr(base={[list(p) for p in _RPR_BASE]}, platform={[list(p) for p in _RPR_PLAT]})",
                        lambda: P.planar_3rpr(np.array(_RPR_BASE), np.array(_RPR_PLAT))),
        "delta_robot": ("delta_robot(base_radius=0.2, platform_radius=0.05, upper=0.3, lower=0.6)",
                        lambda: P.delta_robot(0.2, 0.05, 0.3, 0.6)),
    })
    return out


#: the names of the shipped files, in the generator's order
SHIPPED_NAMES = tuple(shipped_builders())


def shipped_mechanisms() -> dict:
    """Name -> path of every mechanism file shipped with the library (``linkwork/mechanisms/files``)."""
    return {p.stem: p for p in sorted(SHIPPED_DIR.glob("*.toml")) if not p.stem.startswith("_")}


def shipped_mechanism_texts() -> dict:
    """Name -> the text each shipped file must have, generated from the Python builders by the writer."""
    out = {}
    for name, (call, build) in shipped_builders().items():
        header = (f"{name}: generated from linkwork.mechanisms.{call}\n"
                  "by linkwork.io.mechfile.write_shipped_mechanisms() — edit the Python builder, not this file.\n"
                  "Lengths in metres, angles in radians; the format is described in docs/file-format.md.")
        from ..io.mechfile.writer import dump_mechanism
        out[name] = dump_mechanism(build(), header)
    return out


def write_shipped_mechanisms(directory=None) -> dict:
    """(Re)write every shipped mechanism file into ``directory`` (default: the package's); name -> path."""
    d = Path(directory) if directory is not None else SHIPPED_DIR
    d.mkdir(parents=True, exist_ok=True)
    out = {}
    for name, text in shipped_mechanism_texts().items():
        p = d / f"{name}.toml"
        p.write_text(text, encoding="utf-8")
        out[name] = p
    return out
