"""Property-based fuzzing of every reader and the API boundary (issue 13, "the campaign itself in the project").

Targets: the mechanism-file reader (random TOML structures, wrong types, huge and deep values, random bytes),
the expression grammar (random strings; random token sequences checked against Python's own arithmetic), the
URDF reader (random trees around a valid one: missing and extra attributes, bad numbers, cycles, duplicate
names, random bytes), the command line (random argv lists) and the API boundary (``lw.kinematics``,
``lw.solve``, ``lw.assembly_modes`` with random shapes, dtypes and values).

The invariant everywhere: a call returns a good result (finite numbers) or raises one of the library's own
exceptions (:mod:`linkwork.errors`; MemoryError aside); the command line exits 0 or 2, and on 2 prints one
``linkwork: error: …`` line, never a traceback or "internal error".

Each target runs twice: with a small fixed budget in the normal suite (the whole file in well under 20 s), and
with a large one behind the ``fuzz`` marker (also ``slow``)::

    LINKWORK_FUZZ_EXAMPLES=3000 pytest -m fuzz tests/test_fuzz.py --hypothesis-show-statistics

Both are derandomized and use no example database, so CI sees the same inputs every run.
"""

from __future__ import annotations

import ast
import contextlib
import io
import math
import os
import re
import tempfile
import warnings

import numpy as np
import pytest
from hypothesis import HealthCheck, event, example, given, settings
from hypothesis import strategies as st

import linkwork as lw
from linkwork.cli import main
from linkwork.errors import LinkworkError
from linkwork.io import expressions as ex
from linkwork.io.mechfile import MechanismFileError, load_mechanism, parse_mechanism, shipped_mechanism_texts

LONG_EXAMPLES = int(os.environ.get("LINKWORK_FUZZ_EXAMPLES", "300"))
_COMMON = dict(deadline=None, derandomize=True, database=None, print_blob=True,
               suppress_health_check=[HealthCheck.too_slow, HealthCheck.filter_too_much, HealthCheck.data_too_large])


def fuzz_pair(n_fast: int, **strategies):
    """Two tests of one property: ``n_fast`` examples in the normal suite, LONG_EXAMPLES behind ``-m fuzz``."""
    def wrap(check):
        fast = settings(max_examples=n_fast, **_COMMON)(given(**strategies)(check))
        long = pytest.mark.slow(pytest.mark.fuzz(settings(max_examples=LONG_EXAMPLES, **_COMMON)(
            given(**strategies)(check))))
        return fast, long
    return wrap


def ours(fn, *args, **kwargs):
    """``fn(*args, **kwargs)``, or None if it raised a linkwork error; anything else propagates (a failure)."""
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        try:
            out = fn(*args, **kwargs)
        except (LinkworkError, MemoryError) as e:
            event(f"{getattr(fn, '__name__', 'call')}: {type(e).__name__}")     # --hypothesis-show-statistics
            return None
    event(f"{getattr(fn, '__name__', 'call')}: returned")
    return out


# =============================================================================== values shared by the targets
HUGE = [1e308, -1e308, 1e200, 1e-320, 2**63, -(2**63) + 1, 2**64, 10**400]
NUMBER_TEXTS = ["0", "1", "-1", "0.5", ".5", "1.", "1e3", "1E-3", "+2", "-0", "1e400", "-1e400", "1e-400",
                "nan", "NaN", "inf", "-inf", "Infinity", "1_0", "١", "１", "0x10", "1e", "--1", "", " ", "1 2",
                "1,5", "1.0.0", "pi", "abc", "1e200", "\x00", "é"]
weird_text = st.one_of(st.sampled_from(NUMBER_TEXTS), st.text(max_size=12),
                       st.text(alphabet="0123456789.eE+- ", max_size=10))
toml_scalar = st.one_of(st.integers(-(2**63), 2**63 - 1), st.floats(allow_nan=True, allow_infinity=True),
                        st.booleans(), weird_text, st.sampled_from(["R", "P", "S", "U", "fixed", "ground",
                                                                    "theta2", "crank", "a*2", "-a"]))


# =============================================================================== (a) mechanism files
def toml_key(k: str) -> str:
    return k if k and all(c.isalnum() and c.isascii() or c in "_-" for c in k) else toml_str(k)


def toml_str(s: str) -> str:
    out = ['"']
    for c in s:
        if c in '"\\':
            out.append("\\" + c)
        elif ord(c) < 0x20 or ord(c) == 0x7F or 0xD800 <= ord(c) <= 0xDFFF:
            out.append(f"\\u{ord(c):04x}" if ord(c) < 0xD800 or ord(c) > 0xDFFF else "?")
        else:
            out.append(c)
    return "".join(out) + '"'


def toml_value(v) -> str:
    """TOML text of a value: inline tables and arrays (so any structure is one line)."""
    if isinstance(v, bool):
        return "true" if v else "false"
    if isinstance(v, int):
        return str(v)
    if isinstance(v, float):
        return "nan" if math.isnan(v) else ("inf" if v > 0 else "-inf") if math.isinf(v) else repr(v)
    if isinstance(v, str):
        return toml_str(v)
    if isinstance(v, list):
        return "[" + ", ".join(toml_value(x) for x in v) + "]"
    return "{" + ", ".join(f"{toml_key(k)} = {toml_value(x)}" for k, x in v.items()) + "}"


def toml_doc(d: dict) -> str:
    """A document: top-level tables as [table] sections, arrays of tables as [[table]] sections."""
    lines = []
    for k, v in d.items():
        if isinstance(v, dict):
            lines.append(f"[{toml_key(k)}]")
            lines += [f"{toml_key(kk)} = {toml_value(vv)}" for kk, vv in v.items()]
        elif isinstance(v, list) and v and all(isinstance(t, dict) for t in v):
            for t in v:
                lines.append(f"[[{toml_key(k)}]]")
                lines += [f"{toml_key(kk)} = {toml_value(vv)}" for kk, vv in t.items()]
        else:
            lines.insert(0, f"{toml_key(k)} = {toml_value(v)}")
    return "\n".join(lines) + "\n"


def _shipped_dicts():
    import tomllib
    texts = shipped_mechanism_texts()
    return {n: tomllib.loads(texts[n]) for n in ("four_bar", "slider_crank", "planar_3r", "three_rps")}


SHIPPED = _shipped_dicts()
KEYS = ["name", "type", "parent", "child", "xyz", "child_xyz", "rpy", "R", "child_R", "axis", "axes", "limits",
        "body", "points", "distance", "actuated", "cut", "output", "output_coords", "virtual", "x_point",
        "x_sense", "mechanism", "joint", "point", "home", "parameters", "constraint", "point_frame", "bogus"]
toml_values = st.recursive(toml_scalar, lambda kids: st.one_of(
    st.lists(kids, max_size=4), st.dictionaries(st.sampled_from(KEYS) | st.text(max_size=5), kids, max_size=4)),
    max_leaves=12)


@st.composite
def mutated_mechanism(draw):
    """A shipped mechanism's table structure with a few keys replaced, removed or added."""
    import copy
    d = copy.deepcopy(SHIPPED[draw(st.sampled_from(sorted(SHIPPED)))])
    for _ in range(draw(st.integers(1, 4))):
        paths = []

        def walk(node, path):
            if isinstance(node, dict):
                for k, v in node.items():
                    paths.append((node, k))
                    walk(v, path + (k,))
            elif isinstance(node, list):
                for i, v in enumerate(node):
                    paths.append((node, i))
                    walk(v, path + (i,))
        walk(d, ())
        if not paths:
            break
        parent, key = draw(st.sampled_from(paths))
        action = draw(st.sampled_from(["replace", "delete", "add", "dup"]))
        if action == "replace":
            parent[key] = draw(toml_values)
        elif action == "delete" and isinstance(parent, dict):
            del parent[key]
        elif action == "add" and isinstance(parent, dict):
            parent[draw(st.sampled_from(KEYS))] = draw(toml_values)
        elif action == "dup" and isinstance(parent, list):
            parent.append(copy.deepcopy(parent[key]))
    return toml_doc(d)


@st.composite
def damaged_text(draw):
    """A shipped file's text with bytes flipped, cut, or pasted."""
    text = draw(st.sampled_from(sorted(shipped_mechanism_texts().values()))).encode()
    return damage(draw, text, 6, 40, st.binary(max_size=8) | st.sampled_from(
        [b"[", b"]]", b'"', b"=", b"\n[[joint]]\n", b" = [" * 3, b"\\u0000", b"\xff"]))


def damage(draw, data: bytes, rounds: int, longest_cut: int, pastes) -> bytes:
    """``data`` with up to ``rounds`` bytes flipped, runs of up to ``longest_cut`` bytes cut, or ``pastes``
    inserted, at drawn places."""
    b = bytearray(data)
    for _ in range(draw(st.integers(1, rounds))):
        i = draw(st.integers(0, len(b)))
        op = draw(st.sampled_from(["flip", "cut", "paste"]))
        if op == "flip" and i < len(b):
            b[i] = draw(st.integers(0, 255))
        elif op == "cut":
            del b[i:i + draw(st.integers(1, longest_cut))]
        else:
            b[i:i] = draw(pastes)
    return bytes(b)


def check_mechanism(source) -> None:
    m = ours(parse_mechanism, source, "fuzz.toml")
    if m is not None:                       # it read: its home must be finite and it must compile
        for v in m.home.values():
            assert np.all(np.isfinite(v))


mechanism_inputs = st.one_of(mutated_mechanism(), damaged_text(), st.binary(max_size=200),
                             st.text(max_size=200), toml_values.map(lambda v: f"x = {toml_value(v)}\n"),
                             st.integers(1, 2000).map(lambda n: "a = " + "[" * n + "]" * n),
                             st.integers(1, 2000).map(lambda n: "a = " + "{b = " * n + "1" + "}" * n),
                             st.integers(1, 2000).map(lambda n: "[mechanism]\nname = " + toml_str("x" * n * 50)))


@example(b"\xff\xfe[mechanism]")
@example("a = " + "[" * 1000 + "]" * 1000)
@example('[parameters]\na = 1e308\nb = "a*a"\n')
@example("[parameters]\n" + "\n".join(f'p{i} = "p{i + 1} + 1"' for i in range(500)) + "\np500 = 1\n")
def check_mechanism_files(source):
    check_mechanism(source)


test_mechanism_files, test_mechanism_files_long = fuzz_pair(60, source=mechanism_inputs)(check_mechanism_files)


def test_load_mechanism_paths(tmp_path):
    """load_mechanism on odd paths and sources: only MechanismFileError."""
    (tmp_path / "d.toml").mkdir()
    (tmp_path / "bin.toml").write_bytes(b"\x00\xff" * 10)
    (tmp_path / "x.urdf").write_text("<robot")
    for src in [tmp_path / "d.toml", tmp_path / "bin.toml", tmp_path / "x.urdf", tmp_path / "none.toml",
                "a\0b.toml", "", "nope", 3, None, b"four_bar", tmp_path / "x.json", "\ud800"]:
        with pytest.raises(LinkworkError):
            load_mechanism(src)


# =============================================================================== (b) the expression grammar
TOKENS = ["1", "2", "3.5", ".5", "2.", "1e2", "1e-3", "7E1", "0", "1e400", "a", "b", "x1", "pi", "+", "-", "*",
          "/", "^", "(", ")", "sqrt(", "sin(", "cos(", "tan(", "asin(", "acos(", "atan(", "exp(", "log(", "abs(",
          " "]
NAMES = {"a": 2.5, "b": -0.75, "x1": 1e-3}


class _NotGrammar(Exception):
    """The text uses Python syntax the grammar does not have."""


def python_value(text: str) -> float:
    """Python's own arithmetic on the same text (``^`` read as ``**``), over floats: the oracle.

    Raises _NotGrammar where Python reads something outside the grammar, and ArithmeticError/ValueError
    where Python's float arithmetic fails."""
    try:
        # Python reads "01" as a syntax error but "01.5" and "00" as numbers; the grammar reads all three
        tree = ast.parse(re.sub(r"(?<![\w.])0+(?=[0-9])", "", text.strip(" ").replace("^", "**")), mode="eval")
    except (SyntaxError, ValueError, RecursionError, MemoryError):
        raise _NotGrammar() from None

    def ev(node):
        if isinstance(node, ast.Constant) and type(node.value) in (int, float):
            return float(node.value)
        if isinstance(node, ast.Name) and node.id in NAMES:
            return NAMES[node.id]
        if isinstance(node, ast.Name) and node.id == "pi":
            return math.pi
        if isinstance(node, ast.UnaryOp) and isinstance(node.op, (ast.UAdd, ast.USub)):
            v = ev(node.operand)
            return -v if isinstance(node.op, ast.USub) else +v
        if isinstance(node, ast.BinOp) and type(node.op) in (ast.Add, ast.Sub, ast.Mult, ast.Div, ast.Pow):
            a, b = ev(node.left), ev(node.right)
            out = {ast.Add: lambda: a + b, ast.Sub: lambda: a - b, ast.Mult: lambda: a * b,
                   ast.Div: lambda: a / b, ast.Pow: lambda: a**b}[type(node.op)]()
            if isinstance(out, complex):
                raise ValueError("complex")
            return out
        if (isinstance(node, ast.Call) and isinstance(node.func, ast.Name) and node.func.id in ex.FUNCTIONS
                and len(node.args) == 1 and not node.keywords):
            return float(ex.FUNCTIONS[node.func.id](ev(node.args[0])))
        raise _NotGrammar()

    return ev(tree.body)


def check_expression_tokens(tokens):
    """A token sequence: the grammar accepts it exactly when Python reads it as arithmetic, with the same
    value; it fails (ExpressionError) exactly where Python's float arithmetic fails or the value is not finite."""
    text = "".join(tokens)
    try:
        if "**" in text:                         # Python's power, not the grammar's
            raise _NotGrammar()
        want = python_value(text)
    except _NotGrammar:
        want = None
    except (ArithmeticError, ValueError):        # ZeroDivisionError, OverflowError, math domain, complex
        want = math.nan
    try:
        got = ex.evaluate(text, NAMES)
    except ex.ExpressionError as e:
        assert want is None or not math.isfinite(want), f"{text!r}: Python gives {want!r}, the grammar {e}"
        return
    assert want is not None, f"{text!r} is not arithmetic to Python, yet the grammar gives {got!r}"
    assert got == want, f"{text!r}: grammar {got!r}, Python {want!r}"


@example(["-", "2", "^", "2"])               # ^ binds tighter than unary minus, as in Python
@example(["2", "^", "-", "1"])
@example(["2", "^", "3", "^", "2"])          # right-associative
@example(["1", "/", "0"])
@example(["1e2", "^", "1e2", "^", "1e2"])
@example(["(", "-", "8", ")", "^", ".5"])
@example(["0", "1"])                          # "01" is 1 to the grammar (and to Python's float()), not to ast
@example(["1", "*", "*", "1"])
def check_expression_tokens_(tokens):
    check_expression_tokens(tokens)


test_expression_tokens, test_expression_tokens_long = fuzz_pair(
    400, tokens=st.lists(st.sampled_from(TOKENS), min_size=1, max_size=14))(check_expression_tokens_)


@example("(" * 200 + "1" + ")" * 200)
@example("-" * 999 + "1")
@example("10^400")
@example("1" * 2000)
@example("a.__class__")
def check_expression_text(text):
    ours(ex.evaluate, text, NAMES)


test_expression_text, test_expression_text_long = fuzz_pair(
    150, text=st.text(max_size=40) | st.text(alphabet="()+-*/^.eE0123456789 abpisqrt_", max_size=80))(
    check_expression_text)

param_values = st.one_of(st.sampled_from(["a", "b + 1", "c*2", "sqrt(a)", "a/b", "-c", "d", "a^b", "(", "pi"]),
                         st.floats(), st.integers(), st.sampled_from(HUGE), st.none(), st.booleans(),
                         st.lists(st.integers(), max_size=2), st.text(max_size=6))


@example({"a": 10**400})
@example({"a": -(10**400), "b": "a"})
@example({f"p{i}": f"p{i + 1} + 1" for i in range(150)} | {"p150": 1.0})
def check_resolve(params):
    out = ours(ex.resolve, params)
    if out is not None:
        assert set(out) == set(params) and all(math.isfinite(v) for v in out.values())


test_resolve, test_resolve_long = fuzz_pair(100, params=st.dictionaries(
    st.sampled_from(["a", "b", "c", "d", "sin", "pi", "_x", "1a", ""]) | st.integers(), param_values,
    max_size=5))(check_resolve)


def test_resolve_rejects_integers_too_large_for_a_float():
    """Found by the fuzzing: an integer parameter beyond the float range raised OverflowError."""
    with pytest.raises(ex.ExpressionError, match="'a'.*too large"):
        ex.resolve({"a": 10**400})


# =============================================================================== (c) the URDF reader
GOOD_NUMBERS = ["0 0 0", "1 0 0", "0 0 1", "0.1 -0.2 0.3", "1e-3 0 1E2"]
BAD_NUMBERS = ["1_0 0 0", "١ 0 0", "nan 0 0", "inf 0 0", "1 2", "1 2 3 4", "", "a b c", "1e400 0 0",
               "1e200 1e200 0", "1e-200 1e-200 0", "0 0 0", "0x1 0 0", "1,0,0"]
JOINT_TYPES = ["revolute", "continuous", "prismatic", "fixed", "floating", "planar", "weird", ""]


@st.composite
def urdf_tree(draw):
    """A random robot: links, joints with random parents (cycles, duplicates, dangling names possible),
    random attributes (missing, extra, bad numbers)."""
    n = draw(st.integers(1, 6))
    names = draw(st.lists(st.sampled_from(["a", "b", "c", "d", "e", "f", "ground", "", "a b", "<&>"]),
                          min_size=n, max_size=n, unique=draw(st.integers(0, 4)) > 0))
    ends = [(names[draw(st.integers(0, k))], names[k + 1]) for k in range(n - 1)]      # mostly a tree
    ends += [tuple(draw(st.sampled_from(names + ["zz"])) for _ in "pc") for _ in range(draw(st.integers(0, 2)) // 2)]
    parts = ['<robot name="r">'] if draw(st.booleans()) else [draw(st.sampled_from(["<robot>", "<robo>",
                                                                                    '<robot name="">']))]
    for nm in names:
        parts.append(f'<link name="{_xml(nm)}"/>' if draw(st.integers(0, 9)) else "<link/>")
    for k, (parent, child) in enumerate(ends):
        jname = f"j{k}" if draw(st.integers(0, 5)) else f"j{draw(st.integers(0, 4))}"
        attrs = {"name": jname, "type": draw(st.sampled_from(JOINT_TYPES[:4] * 3 + JOINT_TYPES))}
        attrs = {a: v for a, v in attrs.items() if draw(st.integers(0, 9))}
        body = []
        for tag, link in (("parent", parent), ("child", child)):
            if draw(st.integers(0, 12)):
                body.append(f'<{tag} link="{_xml(link if draw(st.integers(0, 9)) else "zz")}"/>')
        if draw(st.booleans()):
            o = {key: draw(st.sampled_from(GOOD_NUMBERS * 3 + BAD_NUMBERS)) for key in ("xyz", "rpy")
                 if draw(st.booleans())}
            body.append("<origin " + " ".join(f'{a}="{v}"' for a, v in o.items()) + "/>")
        if draw(st.booleans()):
            body.append(draw(st.sampled_from([f'<axis xyz="{draw(st.sampled_from(GOOD_NUMBERS * 3 + BAD_NUMBERS))}"/>',
                                              "<axis/>"])))
        if draw(st.booleans()):
            lim = {key: draw(st.sampled_from(["-1", "1", "0", "-1", "1", "2", "nan", "inf", "1_0", "x", "", "1e400",
                                              "-1e308"]))
                   for key in ("lower", "upper", "effort", "velocity") if draw(st.booleans())}
            body.append("<limit " + " ".join(f'{a}="{v}"' for a, v in lim.items()) + "/>")
        if draw(st.integers(0, 7)) == 0:
            body.append(draw(st.sampled_from(['<mimic joint="j0"/>', "<origin/>", "<axis xyz='0 0 1'/>",
                                              "<parent link='a'/>", "<inertial><mass value='x'/></inertial>"])))
        parts.append("<joint " + " ".join(f'{a}="{_xml(v)}"' for a, v in attrs.items()) + ">" + "".join(body)
                     + "</joint>")
    parts.append("</robot>")
    return "".join(parts)


def _xml(s: str) -> str:
    return s.replace("&", "&amp;").replace("<", "&lt;").replace('"', "&quot;")


VALID_URDF = ('<?xml version="1.0"?>\n<robot name="arm"><link name="base"/><link name="upper"/><link name="fore"/>'
              '<joint name="shoulder" type="revolute"><parent link="base"/><child link="upper"/>'
              '<axis xyz="0 0 1"/><limit lower="-1.5" upper="1.5" effort="1" velocity="1"/></joint>'
              '<joint name="elbow" type="continuous"><parent link="upper"/><child link="fore"/>'
              '<origin xyz="1 0 0" rpy="0 0.5 0"/><axis xyz="0 0 1"/></joint></robot>')


@st.composite
def damaged_urdf(draw):
    b = damage(draw, VALID_URDF.encode(), 5, 30, st.binary(max_size=6) | st.sampled_from(
        [b"<!DOCTYPE r [<!ENTITY e 'x'>]>", b"&e;", b"<link/>", b'<xacro:macro name="m"/>', b"\x00",
         b'<?xml version="1.0" encoding="klingon"?>', b"\xef\xbb\xbf", b"</robot>"]))
    return b if draw(st.booleans()) else b.decode("utf-8", "replace")


def check_urdf(doc):
    m = ours(lw.parse_urdf, doc)
    if m is not None:                       # it read: the forward kinematics at q = 0 is finite, axes unit
        kin = lw.kinematics(m, np.zeros(m.nq), engine="numpy")
        assert np.all(np.isfinite(kin.p_WB)) and np.all(np.isfinite(kin.R_WB))
        assert np.allclose(np.linalg.norm(np.asarray(m.axis, float)[np.asarray(m.joint_type) != "fixed"], axis=-1),
                           1.0)


@example('<robot name="r"><link name="a"/><link name="b"/><joint name="j" type="revolute"><parent link="a"/>'
         '<child link="b"/><axis xyz="1e200 1e200 0"/></joint></robot>')
@example('<robot name="r"><link name="a"/><link name="b"/><joint name="j" type="revolute"><parent link="a"/>'
         '<child link="b"/><axis xyz="1e-200 1e-200 0"/></joint></robot>')
@example(b'<?xml version="1.0" encoding="klingon"?><robot name="r"><link name="a"/></robot>')
@example('<robot name="r"><link name="a"/><link name="b"/><joint name="j" type="fixed"><parent link="a"/>'
         '<child link="b"/></joint><joint name="k" type="fixed"><parent link="b"/><child link="a"/></joint></robot>')
def check_urdf_(doc):
    check_urdf(doc)


@example('<robot><link name="ground"/></robot>', "ground", "error")
def check_urdf_options(doc, root, mimic):
    m = ours(lw.parse_urdf, doc, root=root, mimic=mimic)
    if m is not None:
        assert root is None or root == m.names[0] == "ground" or m.names[1] == root      # the root sits on ground
        assert np.all(np.isfinite(lw.kinematics(m, np.zeros(m.nq), engine="numpy").p_WB))


test_urdf_options, test_urdf_options_long = fuzz_pair(
    30, doc=urdf_tree(), root=st.sampled_from([None, "a", "b", "ground", "zz", ""]),
    mimic=st.sampled_from(["error", "independent", "x", None]))(check_urdf_options)

test_urdf, test_urdf_long = fuzz_pair(60, doc=st.one_of(urdf_tree(), damaged_urdf(), st.binary(max_size=100),
                                                         st.text(max_size=100)))(check_urdf_)


# =============================================================================== (d) the command line
CLI_TOKENS = ["analyze", "solve", "modes", "mobility", "ik", "nope", "four_bar", "planar_3r", "slider_crank",
              "scara", "no_such_robot", "x.toml", "--q", "--qd", "--qdd", "--set", "--guess", "--mode", "--deg",
              "--json", "--ascii", "--frame", "ground", "body", "world", "--body", "crank", "--point", "B",
              "--rates", "--accels", "--engine", "numpy", "generic", "--method", "multistart", "homotopy",
              "--starts", "--seed", "--distinct", "output", "--xyz", "--rpy", "--tol", "--max-iter", "--help",
              "--version", "--debug", "-h", "theta2=1", "theta2=pi/4", "theta2=-pi", "theta2=1_0", "theta2=",
              "theta2=x", "theta2=1e400", "theta2=nan", "theta=0.5", "theta1=0.1", "s=2", "=", "0", "1", "-1",
              "0.5", "-0.5", "1e9", "-1e9", "2", "3", "nan", "inf", "-inf", "1_0", "١", "pi/2", "-pi/4", "(",
              "10^400", "1e-300", "\x00", "", " ", "--", "-", "--nope", "-x", "é"]
SAFE_STARTS = {"--starts": "50", "--max-iter": "100"}          # keep random runs from becoming long computations


def run_cli(argv):
    out, err = io.StringIO(), io.StringIO()
    with tempfile.TemporaryDirectory() as d, contextlib.redirect_stdout(out), contextlib.redirect_stderr(err):
        here = os.getcwd()
        os.chdir(d)
        try:
            rc = main(argv)
        finally:
            os.chdir(here)
    return rc, out.getvalue(), err.getvalue()


def _tame(argv):
    """Big numbers after --starts or --max-iter make honest long runs, not bugs: cap them for the fuzz."""
    out = list(argv)
    for k, t in enumerate(out[:-1]):
        if t in SAFE_STARTS and out[k + 1].lstrip("-").replace(".", "").isdigit():
            try:
                if float(out[k + 1]) > float(SAFE_STARTS[t]):
                    out[k + 1] = SAFE_STARTS[t]
            except ValueError:
                pass
    return out


@example(["solve", "four_bar", "--set", "theta2=1_0"])
@example(["modes", "four_bar", "--set", "theta2=1", "--seed", "-1"])
@example(["ik", "planar_3r", "--xyz", "nan", "0", "0"])
@example(["analyze", "planar_3r", "--q", "1e400", "0", "0"])
@example(["modes", "four_bar", "--set", "theta2=1", "--starts", "0"])
def check_cli(argv):
    argv = _tame(argv)
    rc, out, err = run_cli(argv)
    assert rc in (0, 2), (argv, rc, err)
    assert "Traceback" not in err and "internal error" not in err, (argv, err)
    errors = [ln for ln in err.splitlines() if not ln.startswith("linkwork: warning: ")]
    if rc == 2:
        assert len(errors) == 1 and errors[0].startswith("linkwork: error: "), (argv, err)
    else:
        assert not errors, (argv, err)


test_cli, test_cli_long = fuzz_pair(60, argv=st.lists(st.sampled_from(CLI_TOKENS) | st.text(max_size=4),
                                                       max_size=8))(check_cli)

CLI_VALUES = st.sampled_from(["0", "1", "-1", "0.5", "-0.3", "pi/4", "-pi/2", "1e9", "1e-300", "1e308", "nan", "inf",
                              "-inf", "1_0", "١", "１", "x", "", "(", "10^400", "sqrt(-1)", "1/0", "2^0.5",
                              "-" * 70 + "1"]) | st.floats(-10, 10).map(repr)


@st.composite
def cli_commands(draw):
    """Well-formed command lines with random values: they reach the commands, not only the parser."""
    v = lambda: draw(CLI_VALUES)                                                        # noqa: E731
    flags = lambda *fs: [f for f in fs if draw(st.booleans())]                          # noqa: E731
    kind = draw(st.sampled_from(["analyze", "solve", "modes", "ik", "mobility"]))
    if kind == "analyze":
        argv = ["analyze", "planar_3r", "--q", v(), v(), v()]
        argv += ["--qd", v(), v(), v()] if draw(st.booleans()) else []
        argv += ["--qdd", v(), v(), v()] if draw(st.booleans()) else []
        argv += flags("--json", "--deg", "--ascii")
    elif kind == "solve":
        name = draw(st.sampled_from(["theta2", "theta"]))
        argv = ["solve", draw(st.sampled_from(["four_bar", "slider_crank"])), "--set", f"{name}={v()}"]
        argv += ["--rates", f"theta2={v()}"] if draw(st.booleans()) else []
        argv += ["--guess", f"phi3={v()}"] if draw(st.booleans()) else []
        if draw(st.booleans()):
            argv += ["--mode", draw(st.sampled_from(["0", "1", "2", "-1", "99", "x", "1_0", "１"]))]
        argv += flags("--json", "--deg", "--accels")
    elif kind == "modes":
        argv = ["modes", "four_bar", "--set", f"theta2={v()}"]
        argv += ["--method", draw(st.sampled_from(["multistart", "homotopy", "x"]))] if draw(st.booleans()) else []
        if draw(st.booleans()):
            argv += ["--starts", draw(st.sampled_from(["1", "5", "0", "-3", "x", "1.5", "1_0", "٥"]))]
        argv += ["--seed", draw(st.sampled_from(["0", "7", "-1", "x", "1e3", "１"]))] if draw(st.booleans()) else []
        argv += flags("--json", "--deg")
    elif kind == "ik":
        argv = ["ik", "planar_3r", "--xyz", v(), v(), v()]
        argv += ["--tol", v()] if draw(st.booleans()) else []
        argv += ["--max-iter", draw(st.sampled_from(["1", "50", "0", "-1", "x", "5_0"]))] if draw(st.booleans()) else []
        argv += flags("--json", "--all")
    else:
        argv = ["mobility", draw(st.sampled_from(["four_bar", "three_rps", "planar_3r", "nope"]))] + flags("--json")
    return argv


@example(["analyze", "planar_3r", "--q", "1e308", "1e308", "0", "--qd", "1e308", "0", "0"])
@example(["ik", "planar_3r", "--xyz", "1e308", "0", "0"])
@example(["modes", "four_bar", "--set", "theta2=1", "--starts", "1_0"])      # found: int() read it as 10
@example(["solve", "four_bar", "--set", "theta2=1", "--mode", "１"])
def check_cli_commands(argv):
    """As check_cli; and a value that is not an ASCII decimal (``1_0``, ``١``, ``１``) is always an error."""
    check_cli(argv)
    if any(t.partition("=")[2] in LENIENT or t in LENIENT for t in argv):
        assert run_cli(_tame(argv))[0] == 2, argv


LENIENT = {"1_0", "5_0", "١", "１", "٥"}


test_cli_commands, test_cli_commands_long = fuzz_pair(25, argv=cli_commands())(check_cli_commands)


# =============================================================================== (e) the API boundary
PLANAR_3R = lw.mechanisms.planar_3r(1.0, 0.7, 0.4)
FOUR_BAR = load_mechanism("four_bar")
SLIDER = load_mechanism("slider_crank")

DTYPES = [np.float64, np.float32, np.int64, np.int8, np.bool_, np.complex128, object, np.float16, "U3"]
SPECIAL = [0.0, 1.0, -1.0, 0.5, 1e-300, 1e100, -1e100, 1e300, np.nan, np.inf, -np.inf, 3.0]


@st.composite
def arrays(draw, n: int):
    """q-like values: arrays of random shapes and dtypes, lists, scalars, odd objects."""
    kind = draw(st.integers(0, 14))
    if kind == 0:
        return draw(st.sampled_from([None, "q", b"q", {"theta1": 1.0}, {}, [[1, 2], [3]], object(), 1.0, True]))
    shape = draw(st.sampled_from([(n,)] * 4 + [(2, n)] * 2 + [(0, n), (n - 1,), (n + 1,), (), (3, 1, n), (n, 1),
                                                                (1,)]))
    size = int(np.prod(shape))
    vals = draw(st.lists(st.sampled_from(SPECIAL) | st.floats(-10, 10) | st.floats(-4, 4), min_size=size,
                         max_size=size))
    dtype = draw(st.sampled_from([np.float64] * 6 + DTYPES))
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        try:
            a = np.array(vals, dtype=float).reshape(shape).astype(dtype)
        except (ValueError, OverflowError):
            a = np.array(vals, dtype=float).reshape(shape)
    if kind == 1:
        return a.tolist()
    if kind == 2 and a.ndim == 2:
        with warnings.catch_warnings():
            warnings.simplefilter("ignore")
            return np.asmatrix(a)
    if kind == 3:
        return np.ma.masked_array(a, mask=np.zeros(a.shape, bool) | (np.arange(size).reshape(shape) % 2 == 0))
    if kind == 4 and a.ndim:
        return a[..., ::-1] if a.shape[-1] else a         # a strided view
    return a


with warnings.catch_warnings():
    warnings.simplefilter("ignore")
    MATRIX = np.asmatrix(np.zeros((2, 3)))


def _finite_in(*xs) -> bool:
    """Whether every input is a plain real array with |x| ≤ 1e100 (then the outputs must be finite)."""
    for x in xs:
        if x is None:
            continue
        try:
            a = np.asarray(x)
        except Exception:
            return False
        if isinstance(x, np.ma.MaskedArray) or a.dtype.kind not in "fiub" or a.dtype == np.float16:
            return False
        if not np.all(np.abs(a.astype(float)) <= 1e100):
            return False
    return True


@example(q=MATRIX, qd=None, qdd=None, engine="numpy")
@example(q=np.ma.masked_array(np.zeros(3), [1, 0, 0]), qd=None, qdd=None, engine="auto")
def check_kinematics(q, qd, qdd, engine):
    kin = ours(lw.kinematics, PLANAR_3R, q, qd, qdd, engine=engine)
    if kin is not None and _finite_in(q, qd, qdd) and all(
            np.asarray(x).size and np.asarray(x).dtype.kind != "b" for x in (q, qd, qdd) if x is not None):
        for f in ("p_WB", "R_WB", "w_WB_B", "v_WB_B", "alpha_WB_B", "a_WB_B"):
            v = getattr(kin, f)
            assert v is None or np.all(np.isfinite(v)), (f, q, qd, qdd)


test_kinematics_api, test_kinematics_api_long = fuzz_pair(
    80, q=arrays(3), qd=st.none() | arrays(3), qdd=st.none() | arrays(3),
    engine=st.sampled_from(["numpy", "numpy", "auto", "generic", "bogus", None, 3]))(check_kinematics)

BAD_OPTIONS = [None, 0, -1, 1, 1.5, 60, True, np.nan, -1e-12, 1e-12, 1e300, "x", np.int64(5), np.float64(1e-10),
               [1]]
TOLS = st.sampled_from([1e-12] * 10 + [1e-9, 1e-6] * 2 + BAD_OPTIONS)
MAX_ITERS = st.sampled_from([60] * 10 + [3, 200] * 2 + BAD_OPTIONS)


GUESSES = [{"phi3": 0.1}, {"x": 1}, "g", {"phi3": "x"}, {"phi3": np.nan}, {"phi3": [1.0, 2.0], "theta4": [1, 2, 3]},
           {"phi3": None}, {"phi4": 0.3}, [0.1, "a", 0.2, 0.3], [[0.1, 0.2], [0.3]], object()]


@st.composite
def actuated_maps(draw):
    kind = draw(st.integers(0, 5))
    if kind == 0:
        return draw(st.sampled_from([None, [], "theta2", 1.0, {"theta2": "x"}, {"nope": 1.0}, {1: 1.0}]))
    mech = draw(st.sampled_from(["four_bar", "slider_crank"]))
    key = {"four_bar": "theta2", "slider_crank": "theta"}[mech]
    return {key: draw(arrays(2).map(_at_most_6) | st.sampled_from(SPECIAL) | weird_text)}


def _at_most_6(a):
    """A batch of at most 6 samples (a ragged list stays as it is: it must be refused)."""
    if isinstance(a, np.ndarray) and a.size > 6:
        return np.asarray(a).ravel()[:6]
    return a


@example(actuated={"theta2": [0.0, 0.0]}, guess="g", tol=1, max_iter=5, fast=False)       # found: ValueError
@example(actuated={"theta2": 1.0}, guess={"phi3": np.nan}, tol=1e-12, max_iter=60, fast=False)
@example(actuated={"theta2": 1.0}, guess=None, tol=np.nan, max_iter=60, fast=False)
@example(actuated={"theta2": 1.0}, guess=None, tol=1e-12, max_iter=1.5, fast=False)
@example(actuated={"theta2": "x"}, guess=None, tol=1e-12, max_iter=60, fast=False)
@example(actuated={"theta2": 0.0}, guess=None, tol=None, max_iter=None, fast=False)     # found: TypeError
def check_solve(actuated, guess, tol, max_iter, fast):
    mech = SLIDER if isinstance(actuated, dict) and "theta" in actuated else FOUR_BAR
    sol = ours(lw.solve, mech, actuated, guess, tol=tol, max_iter=max_iter, raise_on_failure=True, fast=fast)
    if sol is not None:
        assert np.all(np.isfinite(sol.q_tree)) and np.all(sol.converged), (actuated, tol, max_iter)
        assert np.all(np.isfinite(sol.residual))


test_solve_api, test_solve_api_long = fuzz_pair(
    60, actuated=actuated_maps(), guess=st.none() | arrays(4) | st.sampled_from(GUESSES),
    tol=TOLS, max_iter=MAX_ITERS, fast=st.sampled_from([False, False, None, "x"]))(check_solve)


@example(theta2=1.0, n_starts=0, seed=0, method=None, distinct="output")
@example(theta2=1.0, n_starts=None, seed=-1, method="multistart", distinct="output")
@example(theta2=0.0, n_starts=10**30, seed=0, method=None, distinct="output")     # found: NumPy's ValueError
@example(theta2=0.0, n_starts=None, seed=None, method=None, distinct="output")    # found: TypeError
def check_modes(theta2, n_starts, seed, method, distinct):
    out = ours(lw.assembly_modes, FOUR_BAR, {"theta2": theta2}, n_starts=n_starts, seed=seed, method=method,
               distinct=distinct)
    if out is not None:
        assert len(out) <= 2 or distinct == "configuration"     # a 4-bar has at most 2 output modes
        for s in out:
            assert np.all(np.isfinite(s.q_tree)) and np.all(s.converged)
        assert out.modes_report.complete in (True, False)


test_modes_api, test_modes_api_long = fuzz_pair(
    25, theta2=st.sampled_from(SPECIAL) | st.floats(-4, 4) | weird_text,
    n_starts=st.sampled_from([None] * 4 + [5, 20] * 2 + [0, -1, 1, 1.5, True, "x", 10**30]),
    seed=st.sampled_from([0] * 5 + [1, 2**70, -1, 1.5, None, "x"]),
    method=st.sampled_from([None] * 3 + ["multistart", "homotopy"] * 2 + ["nope", 3]),
    distinct=st.sampled_from(["output"] * 4 + ["configuration", "nope", None]))(check_modes)


# =============================================================================== bugs the fuzzing found
@pytest.mark.parametrize("engine", ["numpy", "generic"])
def test_matrix_and_masked_inputs(engine):
    """Found by the fuzzing: an np.matrix q raised numpy's ValueError on the numpy engine, and a masked q was
    read with its masked values zeroed on one engine and used as they are on the other."""
    q = np.array([[0.3, -0.2, 0.9], [1.0, 0.5, -0.4]])
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        got = lw.kinematics(PLANAR_3R, np.asmatrix(q), np.asmatrix(q), engine=engine)
    want = lw.kinematics(PLANAR_3R, q, q, engine="numpy")
    assert got.p_WB.shape == want.p_WB.shape and np.allclose(got.v_WB_B, want.v_WB_B, rtol=0, atol=1e-12)
    with pytest.raises(lw.InputError, match="masked array"):
        lw.kinematics(PLANAR_3R, np.ma.masked_array(q, q < 0), engine=engine)


def test_the_command_line_names_memory_errors():
    """MemoryError is the one Python exception the library lets through; the command line names it."""
    from linkwork.cli.common import one_line
    assert one_line(MemoryError()) == "out of memory; try smaller inputs"
    assert "internal error" not in one_line(MemoryError("cannot allocate 3.8 GiB"))
    assert "internal error" in one_line(KeyError("x"))


def test_solver_options_that_are_none_or_too_large():
    """Found by the fuzzing: tol=None or max_iter=None failed deep inside the solver (TypeError, or Numba's
    TypingError), seed=None inside the homotopy, n_starts=10**30 in NumPy ("Maximum allowed dimension")."""
    for kw in (dict(tol=None), dict(max_iter=None)):
        with pytest.raises(lw.InputError, match="must be"):
            lw.solve(FOUR_BAR, {"theta2": 0.0}, **kw)
    with pytest.raises(lw.InputError, match="seed must be an integer"):
        lw.assembly_modes(FOUR_BAR, {"theta2": 0.0}, seed=None)
    with pytest.raises(lw.InputError, match="n_starts must be at most"):
        lw.assembly_modes(FOUR_BAR, {"theta2": 0.0}, n_starts=10**30)
    assert len(lw.assembly_modes(FOUR_BAR, {"theta2": 0.0}, n_starts=None)) == 2       # None: the default


@pytest.mark.parametrize("argv", [["modes", "four_bar", "--set", "theta2=1", "--starts", "1_0"],
                                  ["modes", "four_bar", "--set", "theta2=1", "--seed", "١"],
                                  ["solve", "four_bar", "--set", "theta2=1", "--mode", "１"],
                                  ["ik", "planar_3r", "--xyz", "1", "1", "0", "--max-iter", "5_0"],
                                  ["sweep", "four_bar", "--range", "theta2=0:1:3", "--chunk", "１", "-o", "s.csv"]])
def test_command_line_integers_are_ascii_digits(argv):
    """Found by the fuzzing: --starts, --seed, --mode, --max-iter, --chunk, --workers and --range's STEPS were
    read by Python's int(), which takes "1_0" as 10 and Arabic-Indic or full-width digits."""
    rc, _, err = run_cli(argv)
    assert rc == 2 and "invalid int value" in err and len(err.strip().splitlines()) == 1


@pytest.mark.parametrize("guess", ["g", [0.1, "a", 0.2, 0.3], [[0.1, 0.2], [0.3]], {"phi3": "x"}, {"phi3": np.nan},
                                   {"phi3": [1.0, 2.0], "theta4": [1.0, 2.0, 3.0]}])
def test_guesses_that_are_not_numbers(guess):
    """Found by the fuzzing: a guess of text or a ragged list raised NumPy's ValueError, a NaN in a mapping
    guess went into the solver, mapping values whose shapes do not broadcast raised ValueError."""
    with pytest.raises(lw.InputError, match="guess"):
        lw.solve(FOUR_BAR, {"theta2": 1.0}, guess)
