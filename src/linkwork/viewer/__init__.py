"""The interactive browser viewer (``linkwork view``, :func:`linkwork.view`): docs/viewer.md.

:mod:`~linkwork.viewer.state` holds the numbers (:class:`ViewerState`: slider values → pose, assembly
modes, status; no browser needed), :mod:`~linkwork.viewer.app` the viser wiring (:class:`Viewer`,
:func:`view`).  viser (the ``view`` extra) is imported only when a viewer starts.

>>> st = ViewerState("four_bar")
>>> st.closed, [s.name for s in st.sliders]
(True, ['theta2'])
"""

from .app import INSTALL_HINT, Viewer, require_viser, view
from .state import History, Slider, Trajectory, ViewerState, length_scale

__all__ = ["ViewerState", "Slider", "Trajectory", "History", "length_scale", "Viewer", "view", "require_viser",
           "INSTALL_HINT"]
