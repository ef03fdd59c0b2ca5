"""Ready models of the lecture and of common robots.

Serial arms live in :mod:`linkwork.mechanisms.serial`, closed-loop mechanisms in
:mod:`linkwork.mechanisms.parallel`; every function returns a fresh model.  The
mechanism files shipped with linkwork (``files/*.toml``, read by name with
:func:`linkwork.io.load_mechanism`) are listed and generated from these builders by
:mod:`linkwork.mechanisms.catalogue` (imported by :mod:`linkwork.io`, not here: it
writes through the file format's writer, a floor-mate that this package does not need).
"""

from .parallel import *  # noqa: F401,F403
from .parallel import __all__ as _parallel_all
from .serial import *  # noqa: F401,F403
from .serial import __all__ as _serial_all

__all__ = list(_serial_all) + list(_parallel_all)
