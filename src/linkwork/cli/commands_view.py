"""The command ``view``: an interactive 3-D viewer in the browser (:mod:`linkwork.viewer`, docs/viewer.md).

``linkwork view ur5 --port 8080`` loads the model, serves the page (viser, the ``view`` extra)
and prints its URL; it runs until Ctrl-C (exit status 130, after the server is stopped) or, with
``--duration S``, for S seconds (exit 0: for scripts and tests).  ``--open`` also opens the page
in the default browser.  Without viser: one error line naming ``pip install "linkwork[view]"``,
exit 2, before anything is loaded.

>>> import argparse
>>> p = argparse.ArgumentParser(); configure_view(p)
>>> a = p.parse_args(["three_rps", "--port", "0"]); (a.file, a.port, a.open)
('three_rps', 0, False)
"""

from __future__ import annotations

import argparse
import time

from pathlib import Path

from .common import int_arg, print_text
from .loaded import load

__all__ = ["configure_view", "run_view"]


def configure_view(p: argparse.ArgumentParser) -> None:
    p.add_argument("file", help="a .toml, .urdf, .xacro or MJCF .xml file, or a shipped file's name (ur5, three_rps, …)")
    p.add_argument("--port", type=int_arg, default=8080, help="the port to serve on (default 8080; 0: a free one)")
    p.add_argument("--host", default="127.0.0.1", help="the address to serve on (default 127.0.0.1: this machine "
                                                       "only; 0.0.0.0 for every interface)")
    g = p.add_mutually_exclusive_group()
    g.add_argument("--open", action="store_true", help="open the page in the default browser")
    g.add_argument("--no-browser", action="store_true", help="do not open a browser (the default; for headless use)")
    p.add_argument("--duration", type=float, metavar="S", help="stop after S seconds (default: run until Ctrl-C)")


def run_view(args: argparse.Namespace) -> int:
    from ..viewer import Viewer, ViewerState, require_viser

    require_viser()                                   # the extra is checked before anything is loaded
    ctx = load(args.file)                             # as every command reads it (--lock, --mimic, --xacro, …)
    urdf = args.file if Path(args.file).suffix.lower() == ".urdf" else None
    state = ViewerState(ctx.mech if ctx.closed else ctx.tree, name=ctx.name, urdf=urdf)
    viewer = Viewer(state, host=args.host, port=args.port)
    try:
        st = viewer.state
        what = "closed loops, sliders = actuated joints" if st.closed else "a tree, one slider per joint"
        print_text(f"viewing {st.name} ({what}) at {viewer.url}  (Ctrl-C stops)\n")
        if args.open:
            import webbrowser

            webbrowser.open(viewer.url)
        end = None if args.duration is None else time.monotonic() + max(args.duration, 0.0)
        while end is None or time.monotonic() < end:
            time.sleep(0.2 if end is None else max(min(0.2, end - time.monotonic()), 0.0))
    finally:
        viewer.stop()
    return 0
