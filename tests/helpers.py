"""Derivative oracles shared by the tests: complex step and central differences
along the trajectory q(t) = q + q̇ t + ½ q̈ t², q̇(t) = q̇ + q̈ t.

Complex step: for an analytic f, f(x + i h ẋ) = f(x) + i h f'(x)ẋ + O(h²), so
Im f / h is the derivative with no subtractive cancellation; with h = 1e-20 the
O(h²) term is ~1e-40 and the result is exact to rounding (~1e-15 relative).

Central difference: (f(h) − f(−h)) / 2h has truncation error h² |f'''| / 6 and
rounding error ≈ ε |f| / h.  With h = 1e-5, |f|, |f'''| ≲ 10²: truncation
≲ 2e-9, rounding ≲ 2e-12 — so 1e-7 is a tolerance with margin that still
catches any wrong term (those are O(1)).
"""

from __future__ import annotations

import hashlib
import importlib.metadata
import re
from pathlib import Path

import numpy as np

H_CS = 1e-20
H_FD = 1e-5
TOL_CS = 1e-11
TOL_FD = 1e-7


def along(q, qd, qdd, t):
    """State at time t (t may be complex) on the quadratic joint trajectory."""
    return q + qd * t + 0.5 * qdd * t * t, qd + qdd * t, qdd


def complex_step(f, q, qd, qdd, h=H_CS):
    """d/dt f(state(t)) at t = 0 by complex step; f takes (q, qd, qdd)."""
    qs = along(q.astype(complex), qd.astype(complex), qdd.astype(complex), 1j * h)
    return np.imag(f(*qs)) / h


def central(f, q, qd, qdd, h=H_FD):
    """d/dt f(state(t)) at t = 0 by a central difference."""
    return (f(*along(q, qd, qdd, h)) - f(*along(q, qd, qdd, -h))) / (2 * h)


def erd_robots_dir() -> Path:
    """The robots/ folder of the installed ``example-robot-data`` (part of the test extra: a missing
    package is an error, not a skip)."""
    dist = importlib.metadata.distribution("example-robot-data")
    marker = "example-robot-data/robots/"
    for f in dist.files or []:
        s = str(f).replace("\\", "/")
        if marker in s:
            return Path(dist.locate_file(s[: s.index(marker) + len(marker)]))
    raise AssertionError("example-robot-data is installed but has no robots/ folder")


# ---------------------------------------------------------------- docs' console examples (docs/cli.md, docs/tutorial.md)
def doc_blocks(text):
    """(files to write {name: text}, [(command, expected lines)]) of a page's examples (docs/cli.md, docs/tutorial.md)."""
    files, examples = {}, []
    lines = text.split("\n")
    pending, i = None, 0
    while i < len(lines):
        m = re.match(r"<!-- file: (\S+) -->", lines[i])
        if m:
            pending = m.group(1)
        if lines[i].startswith("```"):
            kind = lines[i][3:]
            j = i + 1
            while lines[j] != "```":
                j += 1
            body = lines[i + 1:j]
            if pending and kind:
                files[pending] = "\n".join(body) + "\n"
                pending = None
            if kind == "console":
                for line in body:
                    if line.startswith("$ "):
                        examples.append((line[2:], []))
                    else:
                        examples[-1][1].append(line)
            i = j
        i += 1
    return files, examples


CONSOLE_NUMBER = re.compile(r"-?\d+\.\d+(?:e[-+]?\d+)?|-?\d+e[-+]?\d+")


def same_line(want: str, got: str) -> bool:
    """Equal text; numbers equal to the shown decimals (and any two below 1e-9: solver residuals)."""
    if CONSOLE_NUMBER.sub("#", want) != CONSOLE_NUMBER.sub("#", got):
        return False
    for a, b in zip(CONSOLE_NUMBER.findall(want), CONSOLE_NUMBER.findall(got)):
        x, y = float(a), float(b)
        decimals = len(a.split(".")[1].split("e")[0]) if "." in a and "e" not in a else 12
        if not (abs(x - y) <= 1.01 * 10.0 ** -decimals + 1e-12 or (abs(x) < 1e-9 and abs(y) < 1e-9)):
            return False
    return True


def console_matches(want: list, got: list) -> bool:
    """The printed lines match the lines a page shows (`...` stands for any run of lines)."""
    if not want:
        return not got
    if want[0] == "...":
        return any(console_matches(want[1:], got[k:]) for k in range(len(got) + 1))
    return bool(got) and same_line(want[0], got[0]) and console_matches(want[1:], got[1:])


# ----------------------------------------------------------------------------- the test kernel cache
#: Generated kernels (linkwork's "generated" engine) and Numba's compilations of them are kept between
#: test runs in ``<checkout>/.pytest-kernels/`` (ignored by git; tests/conftest.py points
#: LINKWORK_CACHE_DIR there for the session only, never at the user's ~/.cache).
KERNEL_CACHE = ".pytest-kernels"

#: Generated kernel text may import helpers from linkwork (``from linkwork.engines.sincos import ...``),
#: and Numba's cache does not notice when such a callee in another file changes.  The generators write
#: that line as a string literal: every linkwork module named so is found, and the cache lives in a
#: subfolder named by the hash of their sources, so editing one of them starts a fresh cache while
#: every other edit keeps it.
GENERATED_IMPORT = re.compile(r"""["'](?:from|import)[ \t]+(linkwork(?:\.\w+)*)""")


def generated_code_imports(root: Path) -> list[Path]:
    """The source files of the linkwork modules that generated kernel text imports (``root`` the checkout)."""
    src = root / "src"
    names = set()
    for f in (src / "linkwork").rglob("*.py"):
        names.update(GENERATED_IMPORT.findall(f.read_text(encoding="utf-8", errors="replace")))
    files = set()
    for name in names:
        base = src.joinpath(*name.split("."))
        files.update(f for f in (base.with_suffix(".py"), base / "__init__.py") if f.is_file())
    return sorted(files)


def kernel_cache_dir(root: Path) -> Path:
    """``<root>/.pytest-kernels/<hash of the modules generated kernels import>``, created if missing."""
    h = hashlib.sha256()
    for f in generated_code_imports(root):
        h.update(f.relative_to(root).as_posix().encode() + b"\0" + f.read_bytes() + b"\0")
    d = root / KERNEL_CACHE / h.hexdigest()[:16]
    d.mkdir(parents=True, exist_ok=True)
    return d
