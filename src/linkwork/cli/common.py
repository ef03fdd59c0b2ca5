"""What every subcommand shares: reading values from the command line, shared options, printing.

Values are numbers or expressions of the mechanism files' grammar (``pi/4``,
``sqrt(2)/2``); a leading ``-`` of a value such as ``-pi/4`` travels past argparse
as :data:`MINUS` (:func:`protect_values`).  Errors are :class:`~linkwork.errors.InputError`
(one line on stderr, exit status 2, see :func:`linkwork.cli.main`).

>>> values(["theta1=pi/2", "theta2=-1"], ["theta1", "theta2"], {}, "--q")
{'theta1': 1.5707963267948966, 'theta2': -1.0}
"""

from __future__ import annotations

import argparse
import contextlib
import csv
import errno
import math
import os
import re
import sys
import tempfile
from pathlib import Path
from typing import Callable, Mapping, Sequence

from ..errors import InputError, LinkworkError, did_you_mean
from ..joints import ANGULAR
from ..io.expressions import decimal, evaluate, nonfinite_word
from ..report import supports_unicode, to_json

__all__ = ["PROG", "EXIT_ERROR", "MINUS", "UsageError", "Parser", "number", "float_arg", "int_arg", "values",
           "print_text", "use_unicode", "dedupe", "one_line", "emit", "add_output_options", "add_loop_options", "check_suffix",
           "read_csv", "parse_range", "protect_values", "OutputFile", "NO_SPACE"]

PROG = "linkwork"
EXIT_ERROR = 2
MINUS = "\u2212"        # a leading '-' of a value such as -pi/4 is carried as '−' past argparse


class UsageError(Exception):
    """A command-line usage error found by argparse."""


class Parser(argparse.ArgumentParser):
    """argparse that raises instead of printing usage and exiting, so errors stay one line."""

    def error(self, message):
        raise UsageError(message)


# ---------------------------------------------------------------------- values
def number(text: str, what: str) -> float:
    """A value from the command line: a number or an expression of the files' grammar (pi/4, sqrt(2)/2)."""
    t = text.strip()
    if t.startswith(MINUS):
        t = "-" + t[1:]
    try:
        v = decimal(t)
    except ValueError:
        pass
    else:
        if not math.isfinite(v):
            raise InputError(f"{what}: {text!r} is not a finite number")
        return v
    try:
        return evaluate(t, {})
    except Exception as e:
        why = str(e).split(";")[0]
        raise InputError(f"{what}: cannot read {text.replace(MINUS, '-')!r} as a number or an expression "
                         f"such as pi/4 or sqrt(2)/2 ({why})") from None


def float_arg(text: str) -> float:
    """argparse type: a decimal number (ASCII digits only: not "1_0" or "１"), accepting the '−' that carries
    a leading minus; nan and inf are read (the command then says the value is not finite)."""
    t = text.replace(MINUS, "-", 1) if text.startswith(MINUS) else text
    if nonfinite_word(t):
        return float(t)                   # read, so that the command can say which value is not finite
    return decimal(t)


float_arg.__name__ = "float"          # argparse names the type in its message: "invalid float value: 'x'"

_WHOLE = re.compile(r"[+-]?[0-9]+", re.ASCII)


def int_arg(text: str) -> int:
    """argparse type: a whole number in ASCII digits — Python's int() would also read "1_0" (10), "١" and "１".

    >>> int_arg("12"), int_arg("-3")
    (12, -3)
    """
    t = text.replace(MINUS, "-", 1) if text.startswith(MINUS) else text
    if not _WHOLE.fullmatch(t.strip()):
        raise ValueError(f"not a whole number: {text!r}")
    return int(t)


int_arg.__name__ = "int"              # "invalid int value: 'x'"


def _pairs(tokens, names, what: str) -> dict:
    out: dict = {}
    for t in tokens:
        n, _, v = t.partition("=")
        n = n.strip()
        if n not in names:
            raise InputError(f"{what}: unknown name {n!r}{did_you_mean(n, names)}; the names are "
                             f"{', '.join(names) or '(none)'}")
        if n in out:
            raise InputError(f"{what}: {n!r} is given twice")
        out[n] = number(v, f"{what} {n}")
    return out


def values(tokens, names: Sequence[str], kinds: Mapping[str, str], what: str, deg: bool = False,
           partial: bool = False) -> dict:
    """``name=value`` pairs or bare values in the order of ``names`` -> {name: value in SI units}.

    With ``deg`` the values of revolute (R) names are degrees (and converted to rad).
    ``partial``: names may be left out (the caller supplies a default)."""
    if not tokens:
        return {}
    tokens = list(tokens)
    pairs = [t for t in tokens if "=" in t]
    if pairs and len(pairs) != len(tokens):
        raise InputError(f"{what}: give either name=value pairs or bare values in the order "
                         f"{', '.join(names)}, not a mix")
    if pairs:
        out = _pairs(tokens, names, what)
    else:
        if len(tokens) != len(names):
            raise InputError(f"{what}: expected {len(names)} values ({', '.join(names)}), got {len(tokens)}"
                             + ("; or name=value pairs for some of them" if partial else ""))
        out = {n: number(t, f"{what} {n}") for n, t in zip(names, tokens)}
    if not partial:
        missing = [n for n in names if n not in out]
        if missing:
            raise InputError(f"{what}: missing {', '.join(missing)} (give all of {', '.join(names)})")
    if deg:
        out = {n: (math.radians(v) if kinds.get(n) in ANGULAR else v) for n, v in out.items()}
    return out


def parse_range(tok: str, names, kinds, deg: bool):
    """``NAME=START:STOP:STEPS`` -> (name, start, stop, steps) in SI units."""
    n, eq, spec = tok.partition("=")
    n = n.strip()
    parts = spec.split(":")
    if not eq or len(parts) != 3:
        raise InputError(f"--range {tok!r}: expected NAME=START:STOP:STEPS")
    if n not in names:
        raise InputError(f"--range: unknown name {n!r}{did_you_mean(n, names)}; the inputs are {', '.join(names)}")
    a, b = number(parts[0], f"--range {n} start"), number(parts[1], f"--range {n} stop")
    try:
        k = int_arg(parts[2])
    except ValueError:
        raise InputError(f"--range {n}: STEPS must be a whole number, got {parts[2]!r}") from None
    if k < 1:
        raise InputError(f"--range {n}: STEPS must be at least 1, got {k}")
    if deg and kinds.get(n) in ANGULAR:
        a, b = math.radians(a), math.radians(b)
    return n, a, b, k


_VALUE_RE = re.compile(r"^-(\d|\.\d|pi\b|\(|[a-z]+\()")


def protect_values(argv: list) -> list:
    """Let values such as ``-pi/4`` or ``-1e-3`` through argparse (which reads them as options)."""
    out = []
    for t in argv:
        if t.startswith("-") and not t.startswith("--") and t[:2] not in ("-h", "-o") and _VALUE_RE.match(t) \
                and not re.match(r"^-\d+$|^-\d*\.\d+$", t):
            t = MINUS + t[1:]
        out.append(t)
    return out


# ---------------------------------------------------------------------- files
def check_suffix(path: str, allowed: Sequence[str], flag: str) -> None:
    """An InputError unless ``path`` ends in one of ``allowed`` and its folder exists."""
    suf = Path(path).suffix.lower().lstrip(".")
    if suf not in allowed:
        raise InputError(f"{flag} {path!r}: the file name must end in {' or '.join('.' + a for a in allowed)}")
    parent = Path(path).parent
    if not parent.is_dir():
        raise InputError(f"{flag} {path!r}: the folder {str(parent)!r} does not exist")


#: errno values of a full file system: no space, a quota, a file-size limit
NO_SPACE = (errno.ENOSPC, getattr(errno, "EDQUOT", errno.ENOSPC), errno.EFBIG)


class OutputFile:
    """An output file claimed before the computation and written whole or not at all.

    ``OutputFile(path, flag)`` checks at once that ``path`` can be written, by creating a temporary file
    beside it (``.NAME.XXXXXX.SUFFIX``): a missing or unwritable folder, or a folder where the file should
    be, is an InputError before anything is computed.  ``write(writer)`` calls ``writer(tmp)`` and renames
    ``tmp`` over ``path`` (atomic, with the mode a new file gets): a full disk or any other write error
    removes the temporary file and is one InputError saying ``path`` was not written (an older file there
    is left as it was — never a truncated file passed off as complete).  Used as a context manager, an
    exception before ``write`` removes the temporary file.

    >>> import os, tempfile
    >>> d = tempfile.mkdtemp()
    >>> with OutputFile(os.path.join(d, "a.csv"), "-o") as out:
    ...     out.write(lambda p: Path(p).write_text("abc"))
    3
    >>> os.listdir(d)
    ['a.csv']
    >>> OutputFile(os.path.join(d, "no", "b.csv"), "-o")       # doctest: +ELLIPSIS
    Traceback (most recent call last):
    ...
    linkwork.errors.InputError: -o ...: cannot write there: No such file or directory
    """

    def __init__(self, path, flag: str):
        self.path, self.flag = os.path.realpath(os.fspath(path)), flag
        self.shown = os.fspath(path)
        if os.path.isdir(self.path):
            raise InputError(f"{flag} {self.shown!r} is a folder, not a file")
        folder, name = os.path.split(self.path)
        try:
            fd, self.tmp = tempfile.mkstemp(prefix=f".{name}.", suffix=Path(name).suffix, dir=folder)
        except OSError as e:
            raise InputError(f"{flag} {self.shown!r}: cannot write there: {e.strerror or e}") from None
        os.close(fd)

    def __enter__(self) -> "OutputFile":
        return self

    def __exit__(self, *exc) -> None:
        self.discard()

    def discard(self) -> None:
        """Remove the temporary file (nothing is left of an output not written)."""
        if self.tmp is not None:
            with contextlib.suppress(OSError):
                os.unlink(self.tmp)
            self.tmp = None

    def write(self, writer: Callable[[str], object]):
        """``writer(tmp)``, then the rename over the target; returns what ``writer`` returned."""
        try:
            result = writer(self.tmp)
            umask = os.umask(0)
            os.umask(umask)
            os.chmod(self.tmp, 0o666 & ~umask)
            os.replace(self.tmp, self.path)
        except OSError as e:
            self.discard()
            why = "the disk is full (or a quota or file-size limit was reached)" if e.errno in NO_SPACE \
                else (e.strerror or str(e))
            raise InputError(f"{self.flag} {self.shown!r}: not written: {why}; no partial file was left "
                             "(free some space or choose another place, and run again)") from None
        self.tmp = None
        return result


def _csv_rows(path: str, names: Sequence[str], allow_t: bool):
    try:
        with open(path, newline="", encoding="utf-8") as f:
            rows = [r for r in csv.reader(f) if r and any(c.strip() for c in r)]
    except UnicodeDecodeError as e:
        raise InputError(f"{path}: not a UTF-8 text CSV file (byte {e.start} cannot be read)") from None
    except csv.Error as e:
        raise InputError(f"{path}: not a CSV file ({e})") from None
    if len(rows) < 2:
        raise InputError(f"{path}: needs a header row and at least one row of values")
    header = [h.strip() for h in rows[0]]
    known = list(names) + (["t"] if allow_t else [])
    bad = [h for h in header if h not in known]
    if bad:
        raise InputError(f"{path}: unknown column(s) {', '.join(bad)}; the columns are {', '.join(names)}"
                         + (" and optionally t" if allow_t else ""))
    missing = [n for n in names if n not in header]
    if missing:
        raise InputError(f"{path}: missing column(s) {', '.join(missing)}")
    return header, rows[1:]


def read_csv(path: str, names: Sequence[str], kinds: Mapping[str, str], deg: bool, allow_t: bool = True):
    """(columns {name: list of floats}, t or None) of a CSV with a header row of names."""
    header, rows = _csv_rows(path, names, allow_t)
    cols: dict = {h: [] for h in header}
    for k, r in enumerate(rows, start=2):
        if len(r) != len(header):
            raise InputError(f"{path}, line {k}: {len(r)} values for {len(header)} columns")
        for h, v in zip(header, r):
            try:
                x = decimal(v)
            except ValueError:
                raise InputError(f"{path}, line {k}, column {h}: {v!r} is not a number") from None
            if not math.isfinite(x):
                raise InputError(f"{path}, line {k}, column {h}: {v!r} is not a finite number")
            cols[h].append(math.radians(x) if deg and kinds.get(h) in ANGULAR else x)
    t = cols.pop("t", None)
    return cols, t


# ---------------------------------------------------------------------- options
def add_output_options(p: argparse.ArgumentParser, frame: bool = True) -> None:
    """--frame, --body, --point (with ``frame``), --json, --ascii."""
    if frame:
        p.add_argument("--frame", choices=("ground", "body"), default="ground",
                       help="express ω, v, α, a in the ground frame (default) or in each body's own frame")
        p.add_argument("--body", action="append", metavar="B",
                       help="report only this body or point frame (repeatable; default: all bodies, points, point frames)")
        p.add_argument("--point", action="append", metavar="P", help="report only this named point (repeatable)")
    p.add_argument("--json", action="store_true", help="print a JSON document (schema: docs/json.md) instead of tables")
    p.add_argument("--ascii", action="store_true", help="plain ASCII tables (default: Unicode if the terminal has it)")


def add_loop_options(p: argparse.ArgumentParser) -> None:
    """--set, --guess, --mode, --deg of the commands that solve closed loops."""
    p.add_argument("--set", nargs="+", metavar="NAME=VALUE", required=True,
                   help="actuated joint values (rad or m), name=value or in the actuated order")
    p.add_argument("--guess", nargs="+", metavar="NAME=VALUE",
                   help="starting values of passive coordinates (selects the assembly mode; default: the file's home)")
    p.add_argument("--mode", type=int_arg, metavar="K", help="solve for assembly mode K as numbered by 'linkwork modes'")
    p.add_argument("--deg", action="store_true", help="angles of revolute joints in degrees (rates in °/s, °/s²)")


# ---------------------------------------------------------------------- printing
def print_text(text: str) -> None:
    sys.stdout.write(text)
    sys.stdout.flush()


def use_unicode(args) -> bool:
    """Unicode output unless --ascii or the terminal cannot encode it."""
    return not getattr(args, "ascii", False) and supports_unicode(sys.stdout)


def dedupe(msgs) -> list:
    out = []
    for m in msgs:
        if m not in out:
            out.append(m)
    return out


def one_line(e: BaseException, warning: bool = False) -> str:
    """An error or warning as one line (an unexpected exception says so, and how to see its traceback)."""
    msg = " ".join(str(e).split()) or type(e).__name__
    if warning or isinstance(e, (LinkworkError, OSError, ImportError)):   # ImportError: a missing optional extra
        return msg
    if isinstance(e, MemoryError):                  # too large for this machine: say so, it is not a bug
        return "out of memory" + (f" ({msg})" if str(e) else "") + "; try smaller inputs"
    return f"internal error ({type(e).__name__}: {msg}); rerun with --debug for a traceback"


def emit(args, doc: dict, text: Callable[[dict, bool], str]) -> int:
    """Print a result document: as JSON with --json (its ``warnings``: those recorded so far), else as text."""
    recorded = getattr(args, "recorded_warnings", None) or []
    doc["warnings"] = dedupe(one_line(w.message, warning=True) for w in recorded)
    print_text(to_json(doc) if args.json else text(doc, use_unicode(args)))
    return 0
