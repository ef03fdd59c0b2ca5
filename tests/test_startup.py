"""Start-up: ``import linkwork``, numeric work and ``linkwork --help`` load neither SymPy nor Numba nor Matplotlib.

Each check runs a fresh interpreter (``sys.executable``), so what the test process has imported does not
count.  What is guarded is the *module set* (``sympy``/``numba``/``matplotlib`` in ``sys.modules``), never the
seconds: times depend on the machine and are only reported (``-s`` shows them).  Measured on the shared
2-core development machine, best of 3 (perf_counter around the import in the subprocess):

=======================  ==========  ============
                          before      after
=======================  ==========  ============
``import linkwork``       1.2-2.0 s   0.31-0.35 s
``linkwork --help``       1.2-2.3 s   0.59-0.89 s
=======================  ==========  ============

(load average 4-5 on the 2 cores while measured; ``import numpy`` alone took 0.14-0.23 s there.  Of
``--help``'s time about 0.3 s is the CLI's own modules — every command's module is imported to build the
parser — on top of ``import linkwork``.)  The public API is unchanged: ``lw.symbolic``,
``lw.homotopy``, ``lw.sweep`` … are imported on first access (``linkwork.__getattr__``), and symbolic input
still gives SymPy results — the backend recognises SymPy objects without importing SymPy.
"""

from __future__ import annotations

import json
import subprocess
import sys

import pytest

HEAVY = ("sympy", "numba", "matplotlib")
HANG_GUARD_S = 300          # a generous guard against a hang, never a timing assertion


def fresh(code: str) -> dict:
    """Run ``code`` in a fresh interpreter; it prints one JSON object as its last line."""
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, timeout=HANG_GUARD_S,
                         check=True)
    return json.loads(out.stdout.strip().splitlines()[-1])


LOADED = "json.dumps({m: m in sys.modules for m in %r})" % (HEAVY,)


def test_import_loads_no_heavy_module():
    got = fresh(f"import sys, json, time\nt = time.perf_counter()\nimport linkwork\n"
                f"print(json.dumps(dict(loaded={LOADED[len('json.dumps('):-1]}, s=time.perf_counter() - t)))")
    assert got["loaded"] == {m: False for m in HEAVY}, got


@pytest.mark.slow
def test_numeric_kinematics_loads_neither_sympy_nor_matplotlib():
    code = f"""
import sys, json
import numpy as np
import linkwork as lw
m = lw.mechanisms.ur5()
q = np.random.default_rng(0).uniform(-3, 3, (20, m.nq))
kin = lw.kinematics(m, q, np.ones_like(q), np.zeros_like(q))
ref = [lw.kinematics(m, qi).p_WB for qi in q[:3]]
sol = lw.solve(lw.mechanisms.four_bar(4.0, 1.0, 3.0, 3.5), {{"theta2": 0.4}})
loaded = {LOADED[len('json.dumps('):-1]}
from numba.core import caching                        # loaded after linkwork: the cache class is still ours
from linkwork import numba_cache
print(json.dumps(dict(loaded=loaded, shape=list(kin.a_WB_B.shape), same=bool(np.allclose(np.stack(ref), kin.p_WB[:3])),
                      residual=float(sol.residual), ours=caching.IndexDataCacheFile is numba_cache.AuthenticatedCacheFile)))
"""
    got = fresh(code)
    assert not got["loaded"]["sympy"] and not got["loaded"]["matplotlib"], got
    assert got["shape"] == [20, 7, 3] and got["same"] and got["residual"] < 1e-10
    assert got["ours"]


@pytest.mark.slow
def test_symbolic_input_still_gives_sympy_results():
    """The backend sees SymPy symbols without having imported SymPy itself; the result equals the slides'
    closed form of the planar 2R/3R tip: x = l1 c1 + l2 c12 + l3 c123."""
    code = f"""
import sys, json
import linkwork as lw
before = {LOADED[len('json.dumps('):-1]}
m = lw.mechanisms.planar_3r()
q, qd, qdd = lw.symbolic.joint_symbols(m)
kin = lw.kinematics(m, q)
import sympy as sp
l1, l2, l3 = sp.symbols("l1:4", positive=True)
t1, t2, t3 = q
want = l1 * sp.cos(t1) + l2 * sp.cos(t1 + t2) + l3 * sp.cos(t1 + t2 + t3)
got = kin.p_WB[-1][0]
print(json.dumps(dict(before=before, dtype=str(kin.p_WB.dtype), zero=bool(sp.simplify(sp.expand_trig(got - want)) == 0))))
"""
    got = fresh(code)
    assert got["before"]["sympy"] is False
    assert got["dtype"] == "object" and got["zero"], got


def test_help_loads_no_heavy_module():
    code = f"""
import sys, json, io, contextlib
from linkwork.cli import main
buf = io.StringIO()
with contextlib.redirect_stdout(buf):
    try:
        main(["--help"])
    except SystemExit:
        pass
print(json.dumps(dict(loaded={LOADED[len('json.dumps('):-1]}, help="usage" in buf.getvalue())))
"""
    got = fresh(code)
    assert got["help"] and got["loaded"] == {m: False for m in HEAVY}, got


def test_public_names_resolve():
    """Every name of ``linkwork.__all__`` resolves (lazily) to the object its module defines."""
    import importlib

    import linkwork as lw
    for name in lw.__all__:
        obj = getattr(lw, name)
        assert obj is not None, name
    assert lw.kinematics is importlib.import_module("linkwork.engines").kinematics
    assert callable(lw.mobility) and callable(lw.sweep)           # functions, not their same-named modules
    assert lw.symbolic.joint_symbols is importlib.import_module("linkwork.symbolic").joint_symbols
    assert set(lw.__all__) <= set(dir(lw))
    assert lw.homotopy.__name__ == "linkwork.homotopy" and lw.report.__name__ == "linkwork.report"
    with pytest.raises(AttributeError):
        lw.no_such_name
    with pytest.raises(AttributeError):
        lw._private


@pytest.mark.slow
def test_report_times(capsys):
    """Best of 3 of ``import linkwork`` and ``linkwork --help`` in fresh interpreters (reported, not asserted)."""
    imp = min(fresh("import time, json\nt = time.perf_counter()\nimport linkwork\n"
                    "print(json.dumps(time.perf_counter() - t))") for _ in range(3))
    helps = []
    for _ in range(3):
        code = ("import time, json, io, contextlib\nt = time.perf_counter()\nfrom linkwork.cli import main\n"
                "with contextlib.redirect_stdout(io.StringIO()):\n    try:\n        main(['--help'])\n"
                "    except SystemExit:\n        pass\nprint(json.dumps(time.perf_counter() - t))")
        helps.append(fresh(code))
    with capsys.disabled():
        print(f"\nstart-up (best of 3): import linkwork {imp:.3f} s, linkwork --help {min(helps):.3f} s")
    assert imp > 0 and min(helps) > 0
