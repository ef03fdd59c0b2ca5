"""Where a key of a mechanism file is: line numbers for TOML keys, and the file's error type.

``tomllib`` gives values but no positions, so :func:`key_lines` scans the text
once for table headers and ``key =`` lines; every reader error then names the
file, the line and the key path (:class:`MechanismFileError`).

>>> key_lines('[mechanism]\\nname = "x"\\n[[joint]]\\nname = "j"\\n')[("joint", 1, "name")]
4
>>> path_str(("joint", 2, "child_xyz")), path_str(("home", "a b"))
('joint[2].child_xyz', 'home."a b"')
"""

from __future__ import annotations

import re
import tomllib

from ...errors import ModelError

__all__ = ["MechanismFileError", "key_lines", "split_key", "path_str", "BARE_KEY"]

#: a bare TOML key (written without quotes)
BARE_KEY = re.compile(r"[A-Za-z0-9_-]+")


class MechanismFileError(ModelError):
    """A mechanism file is malformed; ``file``, ``line`` (or None), ``key`` (or None) and ``problem``
    are also attributes.  ``str(e)`` is ``"<file>: line N: <key path>: <problem>"``.

    >>> str(MechanismFileError("arm.toml", "missing required key 'child'", "joint[2]", 11))
    "arm.toml: line 11: joint[2]: missing required key 'child'"
    """

    __module__ = "linkwork.io.mechfile"      # its public home (tracebacks and pickles name it there)

    def __init__(self, file: str, problem: str, key: str | None = None, line: int | None = None):
        self.file, self.problem, self.key, self.line = file, problem, key, line
        parts = [file] + ([f"line {line}"] if line else []) + ([key] if key else []) + [problem]
        super().__init__(": ".join(parts))

    def __reduce__(self):
        return type(self), (self.file, self.problem, self.key, self.line)


def _quoted(text: str, pos: int, n: int):
    """The quoted key starting at ``text[pos]`` (a quote): (its value, the index after it) or (None, pos)."""
    q = text[pos]
    end = pos + 1
    buf = []
    while end < n and text[end] != q:
        if q == '"' and text[end] == "\\" and end + 1 < n:
            buf.append(text[end:end + 2])
            end += 2
            continue
        buf.append(text[end])
        end += 1
    if end >= n:
        return None, pos
    raw = "".join(buf)
    if q == '"':
        try:
            raw = tomllib.loads(f"k = \"{raw}\"")["k"]
        except tomllib.TOMLDecodeError:
            pass
    return raw, end + 1


def split_key(text: str, pos: int):
    """Parse a (dotted) TOML key starting at ``pos``; returns (parts, end) or (None, pos).

    >>> split_key('a."b.c" = 1', 0)
    (['a', 'b.c'], 8)
    """
    parts = []
    n = len(text)
    while True:
        while pos < n and text[pos] in " \t":
            pos += 1
        if pos < n and text[pos] in "\"'":
            raw, end = _quoted(text, pos, n)
            if raw is None:
                return None, pos
            parts.append(raw)
            pos = end
        else:
            m = BARE_KEY.match(text, pos)
            if not m:
                return None, pos
            parts.append(m.group())
            pos = m.end()
        while pos < n and text[pos] in " \t":
            pos += 1
        if pos < n and text[pos] == ".":
            pos += 1
            continue
        return parts, pos


def _skip_values(line: str, i: int, state: list) -> None:
    """Track strings and brackets through ``line[i:]``; ``state`` = [bracket depth, open \"\"\"-delimiter]."""
    n = len(line)
    while i < n:
        if state[1] is not None:
            j = line.find(state[1], i)
            if j < 0:
                return
            i = j + 3
            state[1] = None
            continue
        c = line[i]
        if c == "#":
            return
        if line.startswith('"""', i) or line.startswith("'''", i):
            state[1] = line[i:i + 3]
            i += 3
            continue
        if c in "\"'":
            j = i + 1
            while j < n and line[j] != c:
                j += 2 if (c == '"' and line[j] == "\\") else 1
            i = j + 1
            continue
        if c in "[{":
            state[0] += 1
        elif c in "]}":
            state[0] = max(0, state[0] - 1)
        i += 1


def key_lines(text: str) -> dict:
    """Map key paths to the line (1-based) where they are defined, by scanning the text.

    Table headers (``[mechanism]``, the k-th ``[[joint]]`` -> ("joint", k)) and
    ``key =`` lines are located here.  Brackets and strings spanning several lines
    (multi-line arrays, \"\"\"strings\"\"\") are tracked so that their continuation lines
    are not mistaken for keys or headers.
    """
    out: dict = {}
    counts: dict = {}
    table: tuple = ()
    state = [0, None]                      # bracket depth, open multi-line string delimiter
    for lineno, line in enumerate(text.splitlines(), start=1):
        i = 0
        if state == [0, None]:
            s = line.lstrip()
            off = len(line) - len(s)
            if s.startswith("["):
                array = s.startswith("[[")
                parts, _ = split_key(line, off + (2 if array else 1))
                if parts is not None:
                    table = tuple(parts)
                    if array:
                        counts[table] = counts.get(table, 0) + 1
                        out.setdefault(table + (counts[table],), lineno)
                    out.setdefault(table, lineno)
                    if array:
                        table = table + (counts[table],)
                continue
            parts, end = split_key(line, off)
            if parts is not None and end < len(line) and line[end] == "=":
                out.setdefault(table + tuple(parts), lineno)
                i = end + 1
            elif not s or s.startswith("#"):
                continue
        _skip_values(line, i, state)
    return out


def path_str(path: tuple) -> str:
    """A key path as the reader's messages write it: ``joint[2].xyz``, quoting keys that are not bare."""
    out = ""
    for p in path:
        if isinstance(p, int):
            out += f"[{p}]"
        else:
            q = p if BARE_KEY.fullmatch(p) else '"' + p.replace("\\", "\\\\").replace('"', '\\"') + '"'
            out += q if not out else "." + q
    return out
