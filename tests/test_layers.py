"""The house's floors, checked: every ``import`` of ``src/linkwork`` (module-level, function-level,
``if TYPE_CHECKING:`` and ``importlib.import_module("linkwork...")`` alike) is read with :mod:`ast`,
never executed, and compared with :data:`FLOOR_OF`.

Rules (docs/architecture.md, /work/shared/DESIGN.md):
- a module imports only modules on its own floor or below (:data:`FLOORS`, lowest first);
- no import circle among modules, even inside one floor and even through function-level imports;
- no private name (``_x``, dunders excepted) imported from another linkwork module, neither by
  ``from m import _x`` nor as an attribute ``m._x`` of an imported module (make it public, or move it);
- test modules share code only through ``tests/helpers.py``, never by importing each other;
- and the test kernel cache is the checkout's own (``.pytest-kernels/``, see tests/helpers.py).

Each test prints the complete list of violations, one per line, as ``file:line  what``.
"""

from __future__ import annotations

import ast
import os
from dataclasses import dataclass
from pathlib import Path

import pytest
from helpers import KERNEL_CACHE, generated_code_imports, kernel_cache_dir

ROOT = Path(__file__).resolve().parents[1]
SRC = ROOT / "src" / "linkwork"
TESTS = ROOT / "tests"

#: The floors, lowest first.  A module may import modules of its own floor and of the floors below.
FLOORS = ("ground", "model", "kinematics", "engines", "loops", "io", "app")

#: Where each module or package of ``src/linkwork`` lives.  A key is a dotted name relative to
#: ``linkwork`` and covers that module, or that package's ``__init__`` and every module below it;
#: the longest matching key wins (so ``"engines.x": "..."`` could override ``"engines"``).
#: ``""`` is the package ``linkwork/__init__.py`` itself: the app floor (it re-exports everything, so
#: ``from linkwork import Model`` inside the library is an arrow up to the top floor).
#: A module matched by no key fails :func:`test_every_module_has_a_floor`: give a new module its floor here.
#: Names not (yet) in the tree are the design's planned rooms (poe, ets, frames, engines/, view).
FLOOR_OF = {
    # ground: errors and elementwise backends, rotations and rigid transforms
    "errors": "ground", "backend": "ground", "printers": "ground", "numba_cache": "ground", "progress": "ground", "so3": "ground", "se3": "ground",
    # model: the joint room, the frozen Model and its builders, reduction (merge_fixed)
    "joints": "model", "model": "model", "dh": "model", "reduction": "model", "poe": "model", "ets": "model",
    # kinematics: the one body step and everything that is the step run on a model
    "kinematics": "kinematics", "points": "kinematics", "jacobians": "kinematics",  "poe_jacobians": "kinematics", "platform": "kinematics",
    "symbolic": "kinematics", "framemotion": "kinematics", "frames": "kinematics",
    # engines: batch driver, SymPy -> code printers, the numpy / generic / generated engines
    "engines": "engines", "jacobian_family": "engines", "fast": "engines", "compiled": "engines", "codegen": "engines", "homotopy": "engines",
    # loops: mechanisms, closure, solver, motion, singularities, mobility
    "loops": "loops", "mobility": "loops",
    # io: files in and out, bridges to other libraries, the shipped mechanisms, testing helpers
    "io": "io", "interop": "io", "mechanisms": "io", "testing": "io",
    # app: the top floor, the only code that imports pictures and tables
    "cli": "app", "report": "app", "demo": "app", "plot": "app", "sweep": "app", "view": "app", "viewer": "app",
    "display": "app", "notebook": "app", "__main__": "app", "": "app",
}


# ---------------------------------------------------------------------------------------------
# the walker (pure functions of a source tree, so the self-test below can run them on a toy tree)

@dataclass(frozen=True)
class Import:
    """One imported name: ``importer`` (dotted module) takes ``name`` from module ``target``.

    ``name`` is None for ``import a.b`` and for a submodule taken whole (``from . import so3``);
    ``where`` is "module", "function" or "type-checking"."""

    file: Path
    line: int
    importer: str
    target: str
    name: str | None
    where: str

    def at(self, root: Path) -> str:
        return f"{self.file.relative_to(root)}:{self.line}"


def module_names(src: Path, package: str = "linkwork") -> dict[str, Path]:
    """Dotted module name -> file, for every ``*.py`` under ``src`` (a package ``__init__`` is named
    by its package)."""
    out = {}
    for f in sorted(src.rglob("*.py")):
        if "__pycache__" in f.parts:
            continue
        parts = list(f.relative_to(src).with_suffix("").parts)
        if parts[-1] == "__init__":
            parts.pop()
        out[".".join([package, *parts])] = f
    return out


def _existing(name: str, modules) -> str:
    """The longest prefix of the dotted ``name`` that is a module of the tree."""
    parts = name.split(".")
    while parts and ".".join(parts) not in modules:
        parts.pop()
    return ".".join(parts)


def _is_type_checking(test: ast.expr) -> bool:
    return (isinstance(test, ast.Name) and test.id == "TYPE_CHECKING") or (
        isinstance(test, ast.Attribute) and test.attr == "TYPE_CHECKING")


class _Walker(ast.NodeVisitor):
    """Collects the imports of one module, remembering whether each sits in a function or under
    ``if TYPE_CHECKING:``, and which local names are bound to linkwork modules."""

    def __init__(self, modname: str, file: Path, is_package: bool, modules, package: str):
        self.modname, self.file, self.modules, self.package = modname, file, modules, package
        self.here = modname if is_package else modname.rpartition(".")[0]
        self.depth, self.type_checking = 0, 0
        self.imports: list[Import] = []
        self.module_aliases: dict[str, str] = {}     # local name -> linkwork module it is bound to

    def _where(self) -> str:
        return "type-checking" if self.type_checking else "function" if self.depth else "module"

    def _add(self, node, target, name):
        self.imports.append(Import(self.file, node.lineno, self.modname, target, name, self._where()))

    def _func(self, node):
        self.depth += 1
        self.generic_visit(node)
        self.depth -= 1

    visit_FunctionDef = visit_AsyncFunctionDef = visit_Lambda = _func

    def visit_If(self, node):
        if _is_type_checking(node.test):
            self.type_checking += 1
            for child in node.body:
                self.visit(child)
            self.type_checking -= 1
            for child in node.orelse:
                self.visit(child)
        else:
            self.generic_visit(node)

    def visit_Import(self, node):
        for alias in node.names:
            if alias.name.split(".")[0] != self.package:
                continue
            target = _existing(alias.name, self.modules)
            self._add(node, target, None)
            if alias.asname:
                self.module_aliases[alias.asname] = target
            else:
                self.module_aliases[self.package] = self.package

    def _absolute(self, module: str | None, level: int) -> str:
        if level == 0:
            return module or ""
        base = self.here.split(".")
        base = base[: len(base) - (level - 1)]
        return ".".join(base + ([module] if module else []))

    def visit_ImportFrom(self, node):
        base = self._absolute(node.module, node.level)
        if base.split(".")[0] != self.package:
            return
        for alias in node.names:
            sub = f"{base}.{alias.name}"
            if sub in self.modules:                   # a submodule taken whole: from . import so3
                self._add(node, sub, None)
                self.module_aliases[alias.asname or alias.name] = sub
            else:
                self._add(node, _existing(base, self.modules), None if alias.name == "*" else alias.name)

    def visit_Call(self, node):
        """``importlib.import_module("linkwork.x")`` / ``__import__("linkwork.x")`` with a literal name."""
        f = node.func
        fname = f.attr if isinstance(f, ast.Attribute) else f.id if isinstance(f, ast.Name) else None
        if fname in ("import_module", "__import__") and node.args and isinstance(node.args[0], ast.Constant) \
                and isinstance(node.args[0].value, str):
            text = node.args[0].value
            level = len(text) - len(text.lstrip("."))
            name = self._absolute(text.lstrip(".") or None, level) if level else text
            if name.split(".")[0] == self.package:
                self._add(node, _existing(name, self.modules), None)
        self.generic_visit(node)


#: Files the walker could not parse (file -> why): their imports are unknown, which fails a test too.
UNPARSABLE: dict[Path, str] = {}


def walk(src: Path, package: str = "linkwork"):
    """(modules, imports, attributes): every linkwork import of every module under ``src``, and every
    attribute read ``alias.x`` where ``alias`` is bound to a linkwork module (``x`` the first name past
    the submodules: ``linkwork.fast._k.y`` is read as ``_k`` of ``linkwork.fast``)."""
    modules = module_names(src, package)
    imports, attributes = [], []
    for modname, f in modules.items():
        try:
            tree = ast.parse(f.read_text(encoding="utf-8"), filename=str(f))
        except SyntaxError as e:                      # reported by test_every_module_has_a_floor
            UNPARSABLE[f] = f"{e.msg} (line {e.lineno})"
            continue
        w = _Walker(modname, f, f.name == "__init__.py", modules, package)
        w.visit(tree)
        imports += w.imports
        for node in ast.walk(tree):
            # m._x, or linkwork.a.b._x: follow submodules along the attribute chain, then look at the name
            if not isinstance(node, ast.Attribute):
                continue
            chain, base = [], node
            while isinstance(base, ast.Attribute):
                chain.append(base.attr)
                base = base.value
            if not (isinstance(base, ast.Name) and base.id in w.module_aliases):
                continue
            mod, chain = w.module_aliases[base.id], chain[::-1]
            while chain and f"{mod}.{chain[0]}" in modules:
                mod = f"{mod}.{chain.pop(0)}"
            if len(chain) == 1:                       # each chain once: at its first name past the modules
                attributes.append(Import(f, node.lineno, modname, mod, chain[0], "attribute"))
    return modules, imports, attributes


def floor_of(modname: str, package: str = "linkwork", table=None) -> str | None:
    """The floor of a dotted module name by the longest matching key of ``table`` (:data:`FLOOR_OF`)."""
    table = FLOOR_OF if table is None else table
    parts = modname.split(".")[1:]
    if not parts:
        return table.get("")                           # the package's own __init__
    while parts:                                       # "" is not a fallback for unmapped modules
        key = ".".join(parts)
        if key in table:
            return table[key]
        parts.pop()
    return None


def _is_private(name: str | None) -> bool:
    return bool(name) and name.startswith("_") and not (name.startswith("__") and name.endswith("__"))


def layer_violations(imports, table=None, package="linkwork"):
    """Imports whose target sits on a higher floor than the importer."""
    out = []
    for imp in imports:
        fi, ft = floor_of(imp.importer, package, table), floor_of(imp.target, package, table)
        if fi is None or ft is None:
            continue                                   # reported by test_every_module_has_a_floor
        if FLOORS.index(ft) > FLOORS.index(fi):
            out.append((imp, fi, ft))
    return out


def import_circles(imports) -> list[list[str]]:
    """The strongly connected components (more than one module) of the import graph (Tarjan)."""
    graph: dict[str, set[str]] = {}
    for imp in imports:
        if imp.target != imp.importer:
            graph.setdefault(imp.importer, set()).add(imp.target)
            graph.setdefault(imp.target, set())
    index, low, stack, on, comps, counter = {}, {}, [], set(), [], [0]

    def strong(v):                                      # iterative, so deep graphs cannot overflow
        work = [(v, iter(sorted(graph[v])))]
        index[v] = low[v] = counter[0]
        counter[0] += 1
        stack.append(v)
        on.add(v)
        while work:
            u, it = work[-1]
            for w in it:
                if w not in index:
                    index[w] = low[w] = counter[0]
                    counter[0] += 1
                    stack.append(w)
                    on.add(w)
                    work.append((w, iter(sorted(graph[w]))))
                    break
                if w in on:
                    low[u] = min(low[u], index[w])
            else:
                work.pop()
                if work:
                    low[work[-1][0]] = min(low[work[-1][0]], low[u])
                if low[u] == index[u]:
                    comp = []
                    while True:
                        w = stack.pop()
                        on.discard(w)
                        comp.append(w)
                        if w == u:
                            break
                    if len(comp) > 1:
                        comps.append(sorted(comp))

    for v in sorted(graph):
        if v not in index:
            strong(v)
    return sorted(comps)


def private_violations(imports, attributes, modules):
    """``from m import _x`` or ``m._x`` across modules.  A private *submodule* (``pkg._impl``) may be
    imported by modules of its own package ``pkg``, not from outside it."""
    out = []
    for imp in [*imports, *attributes]:
        if imp.target == imp.importer:
            continue
        if _is_private(imp.name):
            out.append(imp)
            continue
        # a private module on the path of the target: linkwork.pkg._impl imported from outside pkg
        parts = imp.target.split(".")
        for i, p in enumerate(parts):
            if _is_private(p):
                pkg = ".".join(parts[:i])
                if not (imp.importer == pkg or imp.importer.startswith(pkg + ".")):
                    out.append(imp)
                break
    return out


def _fail_with(title: str, rows) -> None:
    """Fail listing every row once (in order), so the whole list of violations is in the report."""
    rows = list(dict.fromkeys(rows))
    if rows:
        pytest.fail(f"{title} ({len(rows)}):\n" + "\n".join("  " + r for r in rows), pytrace=False)


# ---------------------------------------------------------------------------------------------
# the tests

@pytest.fixture(scope="module")
def tree():
    return walk(SRC)


def test_every_module_has_a_floor(tree):
    modules, _, _ = tree
    _fail_with("modules whose imports cannot be read (they do not parse)",
               [f"{f.relative_to(ROOT)}: {why}" for f, why in UNPARSABLE.items() if f.is_relative_to(SRC)])
    missing = [m for m in modules if floor_of(m) is None]
    _fail_with("modules with no floor (add them to FLOOR_OF in tests/test_layers.py)", missing)
    assert set(FLOOR_OF.values()) <= set(FLOORS)


def test_imports_follow_the_floors(tree):
    """No arrow from a floor to a higher one (function-level and TYPE_CHECKING imports included)."""
    _, imports, _ = tree
    bad = layer_violations(imports)
    rows = [f"{imp.at(ROOT)}  {imp.importer} [{fi}] -> {imp.target} [{ft}]"
            + (f" (.{imp.name})" if imp.name else "") + (f"  ({imp.where}-level)" if imp.where != "module" else "")
            for imp, fi, ft in bad]
    _fail_with(f"imports against the floors {' < '.join(FLOORS)}", rows)


def shortest_cycle(comp, imports) -> list[Import]:
    """One shortest circle inside the strongly connected ``comp``: the imports along it, in order."""
    members = set(comp)
    edges: dict[str, dict[str, Import]] = {}
    for imp in imports:
        if imp.importer in members and imp.target in members and imp.importer != imp.target:
            edges.setdefault(imp.importer, {}).setdefault(imp.target, imp)
    best: list[Import] = []
    for start in sorted(comp):                         # breadth first from each member back to itself
        back: dict[str, Import | None] = {start: None}  # member -> the import that first reached it
        frontier, closing = [start], None
        while frontier and closing is None:
            nxt = []
            for u in frontier:
                for v, imp in sorted(edges.get(u, {}).items()):
                    if v == start:
                        closing = imp
                        break
                    if v not in back:
                        back[v] = imp
                        nxt.append(v)
                if closing is not None:
                    break
            frontier = nxt
        if closing is None:
            continue
        path, w = [closing], closing.importer
        while back[w] is not None:
            path.append(back[w])
            w = back[w].importer
        if not best or len(path) < len(best):
            best = path[::-1]
    return best


def test_no_import_circles(tree):
    """No circle among modules, not even inside one floor and not through function-level imports.
    Each circle is shown by its members and one shortest round trip through them."""
    _, imports, _ = tree
    rows = []
    for comp in import_circles(imports):
        rows.append("circle among {" + ", ".join(comp) + "}, e.g.")
        rows += [f"    {imp.at(ROOT)}  {imp.importer} -> {imp.target}"
                 + (f"  ({imp.where}-level)" if imp.where != "module" else "") for imp in shortest_cycle(comp, imports)]
    _fail_with("import circles", rows)


def test_no_private_names_across_modules(tree):
    """No ``from m import _x`` and no ``m._x`` of another linkwork module (make it public, or move it)."""
    modules, imports, attrs = tree
    bad = private_violations(imports, attrs, modules)
    rows = [f"{imp.at(ROOT)}  {imp.importer} takes {imp.target}" + (f".{imp.name}" if imp.name else "")
            + (f"  ({imp.where})" if imp.where != "module" else "") for imp in bad]
    _fail_with("private names imported across modules", rows)


def test_test_modules_share_helpers_only_through_helpers_py():
    """A test module imports shared code from tests/helpers.py only, never from another test module."""
    local = {f.stem for f in TESTS.glob("*.py")}
    rows = []
    for f in sorted(TESTS.rglob("*.py")):
        if "__pycache__" in f.parts or "data" in f.relative_to(TESTS).parts:
            continue
        for node in ast.walk(ast.parse(f.read_text(encoding="utf-8"), filename=str(f))):
            if isinstance(node, ast.Import):
                names = [a.name for a in node.names]
            elif isinstance(node, ast.ImportFrom):
                names = ["." * node.level + (node.module or "")]
            else:
                continue
            for n in names:
                top = n.removeprefix("tests.").split(".")[0]
                is_local = n.startswith(".") or n.split(".")[0] == "tests" or top in local
                if is_local and top != "helpers":
                    rows.append(f"{f.relative_to(ROOT)}:{node.lineno}  imports {n}")
    _fail_with("test modules importing from other test modules (move the shared code to tests/helpers.py)", rows)


def test_the_walker_sees_every_kind_of_import(tmp_path):
    """The checks above are only as good as the walker: on a toy package it must find module-level,
    function-level, TYPE_CHECKING and import_module imports, relative and absolute, the floors' arrows,
    the circle and the private names (as names, as attributes and as private submodules)."""
    pkg = tmp_path / "toy"
    (pkg / "sub").mkdir(parents=True)
    (pkg / "__init__.py").write_text("from .top import run\n")
    (pkg / "low.py").write_text(
        "from typing import TYPE_CHECKING\n"
        "if TYPE_CHECKING:\n    from .top import Thing\n"
        "def f():\n    from . import top\n    return top._hidden\n")
    (pkg / "top.py").write_text("import toy.low as L\nfrom .sub import _impl\n"
                                "def run():\n    import importlib\n    importlib.import_module('toy.sub.mid')\n"
                                "    return L.f, _impl\n")
    (pkg / "sub" / "__init__.py").write_text("")
    (pkg / "sub" / "_impl.py").write_text("_x = 1\ny = 2\n")
    (pkg / "sub" / "mid.py").write_text("from . import _impl\nfrom ._impl import y, _x\nfrom .. import low\n")
    modules, imports, attrs = walk(pkg, "toy")
    assert set(modules) == {"toy", "toy.low", "toy.top", "toy.sub", "toy.sub._impl", "toy.sub.mid"}
    got = {(i.importer, i.target, i.name, i.where) for i in imports}
    assert got == {
        ("toy", "toy.top", "run", "module"),
        ("toy.low", "toy.top", "Thing", "type-checking"),
        ("toy.low", "toy.top", None, "function"),
        ("toy.top", "toy.low", None, "module"),
        ("toy.top", "toy.sub._impl", None, "module"),
        ("toy.top", "toy.sub.mid", None, "function"),
        ("toy.sub.mid", "toy.sub._impl", None, "module"),
        ("toy.sub.mid", "toy.sub._impl", "y", "module"),
        ("toy.sub.mid", "toy.sub._impl", "_x", "module"),
        ("toy.sub.mid", "toy.low", None, "module"),
    }
    assert {(a.importer, a.target, a.name) for a in attrs} == {("toy.low", "toy.top", "_hidden"),
                                                               ("toy.top", "toy.low", "f")}
    table = {"low": "ground", "top": "model", "sub": "ground", "": "app"}
    assert [floor_of(m, "toy", table) for m in ("toy", "toy.sub._impl", "toy.nowhere")] == ["app", "ground", None]
    bad = sorted((i.importer, i.target, fi, ft) for i, fi, ft in layer_violations(imports, table, "toy"))
    assert bad == [("toy.low", "toy.top", "ground", "model")] * 2
    assert import_circles(imports) == [["toy.low", "toy.sub.mid", "toy.top"]]    # top -> mid -> low -> top
    assert [(i.importer, i.target) for i in shortest_cycle(["toy.low", "toy.sub.mid", "toy.top"], imports)] == [
        ("toy.low", "toy.top"), ("toy.top", "toy.low")]
    priv = sorted((i.importer, i.target, i.name) for i in private_violations(imports, attrs, modules))
    # a private submodule is the business of its own package only; a private name is nobody else's
    assert priv == [("toy.low", "toy.top", "_hidden"), ("toy.sub.mid", "toy.sub._impl", "_x"),
                    ("toy.top", "toy.sub._impl", None)]


def test_the_kernel_cache_is_the_checkouts_own(tmp_path):
    """tests/conftest.py points LINKWORK_CACHE_DIR at ``<checkout>/.pytest-kernels/<hash>`` for the session;
    the hash follows the sources of the modules that generated kernel text imports, and nothing else."""
    here = Path(os.environ["LINKWORK_CACHE_DIR"])
    assert here == kernel_cache_dir(ROOT) and here.parent == ROOT / KERNEL_CACHE and here.is_dir()
    (tmp_path / "src" / "linkwork" / "engines").mkdir(parents=True)
    gen = tmp_path / "src" / "linkwork" / "gen.py"
    gen.write_text('HEAD = ["import math", "from linkwork.engines.sc import f"]\n'
                   '"""\nfrom linkwork import not_generated_text\n"""\n')
    sc = tmp_path / "src" / "linkwork" / "engines" / "sc.py"
    sc.write_text("def f(x):\n    return x\n")
    assert generated_code_imports(tmp_path) == [sc]
    d = kernel_cache_dir(tmp_path)
    assert d.is_dir() and d.parent == tmp_path / KERNEL_CACHE
    gen.write_text(gen.read_text() + "# an edit of the generator: its text is in the kernel's own file name\n")
    assert kernel_cache_dir(tmp_path) == d
    sc.write_text("def f(x):\n    return -x\n")          # a callee the kernel file does not carry
    assert kernel_cache_dir(tmp_path) != d
