"""A small, safe arithmetic grammar for parameters in mechanism files.

Text from a user's file is *parsed* by the recursive-descent parser below and
evaluated over floats — never passed to ``eval``, ``exec`` or ``sympify``.

Grammar (``^`` is power and binds tighter than unary minus, right-associative)::

    expr   := term  (("+" | "-") term)*
    term   := unary (("*" | "/") unary)*
    unary  := ("+" | "-") unary | power
    power  := atom ("^" unary)?
    atom   := NUMBER | NAME | FUNC "(" expr ")" | "(" expr ")"

Names are ``pi`` and the other parameters of the file; functions are
``sqrt sin cos tan asin acos atan exp log abs``.  Anything else — attribute
access, ``__import__``, strings, commas — is a syntax error naming the position.

>>> evaluate("a*sqrt(3)/2", {"a": 2.0})
1.7320508075688772
>>> resolve({"b": "2*a", "a": "pi/2"})["b"]
3.141592653589793
"""

from __future__ import annotations

import math
import re
from typing import Callable, Mapping

from ..errors import ModelError

__all__ = ["ExpressionError", "evaluate", "resolve", "FUNCTIONS", "DECIMAL", "decimal", "nonfinite_word"]

FUNCTIONS: dict[str, Callable[[float], float]] = {
    "sqrt": math.sqrt, "sin": math.sin, "cos": math.cos, "tan": math.tan, "asin": math.asin,
    "acos": math.acos, "atan": math.atan, "exp": math.exp, "log": math.log, "abs": abs,
}
CONSTANTS = {"pi": math.pi}
_TOKEN = re.compile(r"[ \t]*(?:(?P<num>(?:[0-9]+\.?[0-9]*|\.[0-9]+)(?:[eE][+-]?[0-9]+)?)"
                    r"|(?P<name>[A-Za-z][A-Za-z0-9_]*)|(?P<op>[-+*/^()]))", re.ASCII)
#: a decimal literal, ASCII only: no "1_0", no Arabic-Indic or full-width digits, no inf or nan
DECIMAL = re.compile(r"[+-]?(?:[0-9]+(?:\.[0-9]*)?|\.[0-9]+)(?:[eE][+-]?[0-9]+)?", re.ASCII)


def nonfinite_word(text: str) -> bool:
    """Whether ``text`` spells nan or an infinity (``"nan"``, ``"-inf"``, ``"Infinity"``): not a number to
    the grammar, but worth telling apart from garbage ("not finite" rather than "not a number").

    >>> nonfinite_word(" -Inf"), nonfinite_word("1e400")
    (True, False)
    """
    return text.strip().strip("+-").lower() in ("nan", "inf", "infinity")


def decimal(text: str) -> float:
    """The value of a decimal literal (``DECIMAL``, blanks around it allowed); ValueError otherwise — where
    Python's ``float`` would also take ``"1_0"`` (10.0), ``"١٢"`` or ``"１２"`` (12.0) and ``"inf"``.

    >>> decimal(" -1.5e-3 "), decimal(".5")
    (-0.0015, 0.5)
    >>> decimal("1_0")
    Traceback (most recent call last):
    ...
    ValueError: not a decimal number: '1_0'
    """
    t = text.strip(" \t\r\n") if isinstance(text, str) else text
    if not isinstance(t, str) or not DECIMAL.fullmatch(t):
        raise ValueError(f"not a decimal number: {text!r}"[:200])
    return float(t)
_MAX_LEN = 1000
#: the deepest nesting of parentheses, function calls, signs and powers an expression may have
MAX_DEPTH = 64
#: the longest chain of parameters defined in terms of one another
MAX_CHAIN = 64


class ExpressionError(ModelError):
    """A parameter expression is malformed, uses a forbidden name, or cannot be evaluated."""


class _Parser:
    def __init__(self, text: str, lookup: Callable[[str], float]):
        if not isinstance(text, str):
            raise ExpressionError(f"expression must be text, got {type(text).__name__}")
        if len(text) > _MAX_LEN:
            raise ExpressionError(f"expression is longer than {_MAX_LEN} characters")
        self.text = text
        self.lookup = lookup
        self.tokens = self._tokenize(text)
        self.i = 0
        self.depth = 0

    def _tokenize(self, text):
        toks, pos = [], 0
        while pos < len(text):
            if text[pos:].strip() == "":
                break
            m = _TOKEN.match(text, pos)
            if not m or m.end() == pos:
                raise ExpressionError(f"unexpected character {text[pos:].lstrip()[:1]!r} at position "
                                      f"{len(text[:pos]) + (len(text[pos:]) - len(text[pos:].lstrip())) + 1} "
                                      f"in {text!r}")
            kind = m.lastgroup
            toks.append((kind, m.group(kind), m.start(kind)))
            pos = m.end()
        toks.append(("end", "", len(text)))
        return toks

    def peek(self):
        return self.tokens[self.i]

    def take(self, value=None):
        tok = self.tokens[self.i]
        if value is not None and tok[1] != value:
            where = "the end" if tok[0] == "end" else f"{tok[1]!r} at position {tok[2] + 1}"
            raise ExpressionError(f"expected {value!r} but found {where} in {self.text!r}")
        self.i += 1
        return tok

    def parse(self) -> float:
        val = self.expr()
        kind, tokv, pos = self.peek()
        if kind != "end":
            raise ExpressionError(f"unexpected {tokv!r} at position {pos + 1} in {self.text!r}")
        return val

    def expr(self):
        v = self.term()
        while self.peek()[1] in ("+", "-"):
            op = self.take()[1]
            r = self.term()
            v = v + r if op == "+" else v - r
        return v

    def term(self):
        v = self.unary()
        while self.peek()[1] in ("*", "/"):
            op = self.take()[1]
            r = self.unary()
            if op == "/" and r == 0:
                raise ExpressionError(f"division by zero in {self.text!r}")
            v = v * r if op == "*" else v / r
        return v

    def nest(self, parse):
        """parse() one level deeper: more than MAX_DEPTH nested parentheses, calls, signs or powers is an error
        (not Python's RecursionError)."""
        self.depth += 1
        if self.depth > MAX_DEPTH:
            raise ExpressionError(f"{self.text[:60]!r}{'…' if len(self.text) > 60 else ''} nests parentheses, "
                                  f"function calls, signs or powers more than {MAX_DEPTH} deep")
        try:
            return parse()
        finally:
            self.depth -= 1

    def unary(self):
        if self.peek()[1] in ("+", "-"):
            op = self.take()[1]
            v = self.nest(self.unary)
            return -v if op == "-" else v
        return self.power()

    def power(self):
        base = self.atom()
        if self.peek()[1] == "^":
            self.take()
            ex = self.nest(self.unary)
            try:
                out = base**ex
            except (OverflowError, ZeroDivisionError) as e:
                raise ExpressionError(f"cannot evaluate {self.text!r}: {e}") from None
            if isinstance(out, complex):
                raise ExpressionError(f"{self.text!r}: a negative number to a fractional power")
            return out
        return base

    def atom(self):
        kind, val, pos = self.take()
        if kind == "num":
            return float(val)
        if kind == "op" and val == "(":
            v = self.nest(self.expr)
            self.take(")")
            return v
        if kind == "name":
            if val in FUNCTIONS:
                self.take("(")
                arg = self.nest(self.expr)
                self.take(")")
                try:
                    return float(FUNCTIONS[val](arg))
                except (ValueError, OverflowError) as e:
                    raise ExpressionError(f"{val}({arg}) is not defined ({e}) in {self.text!r}") from None
            if val in CONSTANTS:
                return CONSTANTS[val]
            return self.lookup(val)
        where = "the end of the expression" if kind == "end" else f"{val!r} at position {pos + 1}"
        raise ExpressionError(f"expected a number, a name or '(' but found {where} in {self.text!r}")


def evaluate(text: str, names: Mapping[str, float] | None = None) -> float:
    """Evaluate ``text`` with the grammar above; ``names`` gives the parameters' values."""
    names = names or {}

    def lookup(n):
        if n in names:
            return float(names[n])
        raise ExpressionError(f"unknown name {n!r} in {text!r}; known are pi, {sorted(names)} and the "
                              f"functions {sorted(FUNCTIONS)}")

    out = _Parser(text, lookup).parse()
    if not math.isfinite(out):
        raise ExpressionError(f"{text!r} does not evaluate to a finite number")
    return out


def resolve(params: Mapping[str, object]) -> dict[str, float]:
    """Evaluate a parameter table whose values are numbers or expressions over each other.

    Order does not matter; a definition that refers to itself, directly or
    through others, is reported with the cycle.
    """
    for name in params:
        if not isinstance(name, str) or not re.fullmatch(r"[A-Za-z][A-Za-z0-9_]*", name):
            raise ExpressionError(f"parameter name {name!r} is not a plain identifier")
        if name in FUNCTIONS or name in CONSTANTS:
            raise ExpressionError(f"parameter name {name!r} is reserved")
    done: dict[str, float] = {}
    stack: list[str] = []

    def value(n: str) -> float:
        if n in done:
            return done[n]
        if n not in params:
            raise ExpressionError(f"unknown name {n!r} in parameter {stack[-1]!r}" if stack else f"unknown {n!r}")
        if n in stack:
            cycle = " -> ".join(stack[stack.index(n):] + [n])
            raise ExpressionError(f"parameter {n!r} is defined in terms of itself: {cycle}")
        if len(stack) >= MAX_CHAIN:
            raise ExpressionError(f"parameters refer to one another more than {MAX_CHAIN} deep "
                                  f"({stack[0]!r} -> {stack[1]!r} -> … -> {n!r})")
        raw = params[n]
        stack.append(n)
        try:
            if isinstance(raw, bool):
                raise ExpressionError(f"parameter {n!r} must be a number or an expression, got {raw!r}")
            if isinstance(raw, (int, float)):
                try:
                    v = float(raw)
                except OverflowError:          # an int beyond the float range (10**400)
                    digits = int(raw.bit_length() * 0.30103)
                    raise ExpressionError(f"parameter {n!r} (about 10^{digits}) is too large for a float") from None
                if not math.isfinite(v):
                    raise ExpressionError(f"parameter {n!r} is not finite")
            elif isinstance(raw, str):
                v = _Parser(raw, value).parse()
                if not math.isfinite(v):
                    raise ExpressionError(f"parameter {n!r} = {raw!r} does not evaluate to a finite number")
            else:
                raise ExpressionError(f"parameter {n!r} must be a number or an expression, got {raw!r}")
        finally:
            stack.pop()
        done[n] = v
        return v

    return {n: value(n) for n in params}
