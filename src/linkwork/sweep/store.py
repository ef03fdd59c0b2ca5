"""Where a sweep's numbers go: the :class:`SweepResult`, and an ``out_dir`` of ``.npy`` files with a manifest.

With ``out_dir=``, each field is one ``.npy`` file, preallocated (:func:`preallocate`)
and filled chunk by chunk (:func:`write_chunk`), described by ``manifest.json``
(:func:`manifest`; written with ``"complete": false`` first and ``true`` at the
end); :func:`load_sweep` memory-maps them back.  The format is docs/sweep.md's.

>>> manifest_text({"format": FORMAT, "n": 3, "chunks": [{"index": 0, "start": 0, "stop": 3}]}).splitlines()[2]
' "n": 3,'
"""

from __future__ import annotations

import json
import math
import os
import warnings
from dataclasses import dataclass, field
from pathlib import Path
from typing import Mapping

import numpy as np

from ..errors import InputError
from ..report import package_version
from .fields import file_names

__all__ = ["SweepResult", "load_sweep", "remove_sweep", "MANIFEST", "FORMAT", "FORMAT_VERSION", "preallocate", "write_chunk",
           "manifest", "manifest_text", "write_json"]

#: the name of the manifest in an ``out_dir``, and its format tag
MANIFEST = "manifest.json"
FORMAT = "linkwork.sweep"
FORMAT_VERSION = 1


@dataclass(frozen=True, eq=False)
class SweepResult:
    """The outputs of a :func:`~linkwork.sweep`, one array (N, …) per field, in the input order.

    ``fields`` maps each output name to an array — gathered in memory, or, when the
    sweep was written to ``out_dir``, a read-only memory map of ``out_dir/<file>.npy``
    (nothing is loaded until indexed).  ``res["p_WB"]`` is ``res.fields["p_WB"]``.
    ``units`` and ``descriptions`` per field; ``input_names`` are the columns of the
    inputs (a tree's coordinates, a mechanism's actuated joints), ``q_names`` the
    columns of ``q``/``qd``/``qdd``, ``bodies`` the bodies along the body axis of the
    kinematics fields (``p_WB`` …).  ``n_failed``: samples that did not assemble (closed
    loops; their outputs are NaN).  ``chunks``: (start, stop) of every chunk.
    ``elapsed``: seconds the sweep took (cluster start-up included for ``"local"``).
    """

    fields: Mapping[str, np.ndarray]
    n: int
    input_names: tuple
    q_names: tuple
    bodies: tuple
    units: Mapping[str, str]
    descriptions: Mapping[str, str]
    chunks: tuple
    n_failed: int = 0
    out_dir: Path | None = None
    manifest: dict = field(default_factory=dict)
    elapsed: float = 0.0

    def __getitem__(self, name: str) -> np.ndarray:
        try:
            return self.fields[name]
        except KeyError:
            raise InputError(f"no output {name!r} in this sweep; it has {list(self.fields)}") from None

    def __contains__(self, name) -> bool:
        return name in self.fields

    def keys(self):
        return self.fields.keys()

    @property
    def throughput(self) -> float:
        """Samples per second (``n / elapsed``)."""
        return self.n / self.elapsed if self.elapsed > 0 else math.inf

    @classmethod
    def load(cls, out_dir) -> "SweepResult":
        """The sweep written to ``out_dir`` (its arrays memory-mapped, read-only)."""
        return load_sweep(out_dir)

    def __repr__(self) -> str:
        where = f", out_dir={str(self.out_dir)!r}" if self.out_dir is not None else ""
        return f"SweepResult(n={self.n}, fields={list(self.fields)}{where})"


def load_sweep(out_dir) -> SweepResult:
    """Read a sweep written with ``out_dir=``: the manifest, and each field's ``.npy`` memory-mapped."""
    d = Path(out_dir)
    try:
        man = json.loads((d / MANIFEST).read_text(encoding="utf-8"))
    except FileNotFoundError:
        raise InputError(f"{d}: no {MANIFEST} here; not the out_dir of a linkwork sweep") from None
    except (OSError, ValueError) as e:                       # unreadable, not UTF-8, not JSON
        raise InputError(f"{d / MANIFEST}: cannot be read as a sweep manifest ({type(e).__name__})") from None
    if not isinstance(man, dict):
        raise InputError(f"{d / MANIFEST}: not a {FORMAT} manifest (not a JSON object)")
    try:
        return _from_manifest(d, man)
    except InputError:
        raise
    except (KeyError, TypeError, ValueError, OSError) as e:
        raise InputError(f"{d / MANIFEST}: an incomplete or damaged sweep manifest ({type(e).__name__}: {e})"[:300]) \
            from None


def _from_manifest(d: Path, man: dict) -> SweepResult:
    """The SweepResult a (format-checked) manifest describes."""
    if man.get("format") != FORMAT:
        raise InputError(f"{d / MANIFEST}: not a {FORMAT} manifest (format {man.get('format')!r})")
    if not man.get("complete", False):
        warnings.warn(f"{d}: the sweep written here did not finish (manifest says complete: false); "
                      "samples of chunks not written are zero", stacklevel=3)
    fields = {k: np.load(d / f["file"], mmap_mode="r") for k, f in man["fields"].items()}
    return SweepResult(fields, man["n"], tuple(man["input_names"]), tuple(man["q_names"]), tuple(man["bodies"]),
                       {k: f["unit"] for k, f in man["fields"].items()},
                       {k: f["description"] for k, f in man["fields"].items()},
                       tuple((c["start"], c["stop"]) for c in man["chunks"]), man.get("n_failed", 0), d, man,
                       man.get("elapsed_s", 0.0))


def remove_sweep(d: Path) -> list:
    """Delete the sweep written in ``d`` — the ``.npy`` files its manifest names (plain file names in ``d``
    only: nothing outside it, nothing the manifest did not write) and the manifest — and return the names
    removed.  A manifest that cannot be read is removed alone (its files are unknown)."""
    man_path = d / MANIFEST
    try:
        man = json.loads(man_path.read_text(encoding="utf-8"))
        files = [f.get("file") for f in man.get("fields", {}).values()] if isinstance(man, dict) else []
    except (OSError, ValueError, AttributeError):
        files = []
    removed = []
    for name in files:
        if isinstance(name, str) and name.endswith(".npy") and Path(name).name == name and (d / name).is_file():
            (d / name).unlink()
            removed.append(name)
    if man_path.exists():
        man_path.unlink()
        removed.append(MANIFEST)
    return removed


def preallocate(d: Path, fields, n: int) -> None:
    """Create ``d`` and one zero-filled ``.npy`` file (n, …) per field."""
    d.mkdir(parents=True, exist_ok=True)
    files = file_names(fields)
    for f in fields:
        np.lib.format.open_memmap(d / files[f.name], mode="w+", dtype=np.dtype(f.dtype), shape=(n, *f.shape)).flush()


def write_chunk(d: Path, fields, lo: int, hi: int, values: Mapping) -> None:
    """Write samples [lo, hi) of each field's values into its ``.npy`` file in ``d``."""
    files = file_names(fields)
    for k, v in values.items():
        mm = np.lib.format.open_memmap(d / files[k], mode="r+")
        mm[lo:hi] = v
        mm.flush()
        del mm


def manifest(plan, complete: bool, n_failed: int, where: str, elapsed: float) -> dict:
    """The manifest of a :class:`~linkwork.sweep.plan.Plan`'s ``out_dir`` (docs/sweep.md)."""
    task = plan.task
    files = file_names(task.fields)
    n = plan.n
    return {
        "format": FORMAT, "version": FORMAT_VERSION, "linkwork_version": package_version(), "complete": complete,
        "system": {"name": getattr(plan.system, "name", None), "kind": "closed_loop" if task.kind == "loop"
                   else "tree"},
        "n": n, "chunk": plan.chunk, "input_names": list(task.input_names), "inputs": plan.inputs_doc,
        "q_names": list(plan.tree.q_names), "bodies": list(plan.body_names),
        "rates": ["none", "qd", "qd, qdd"][task.rate_order], "engine": task.engine,
        "fields": {f.name: {"file": files[f.name], "shape": [n, *f.shape], "dtype": f.dtype, "unit": f.unit,
                            "description": f.description,
                            **({"column_units": list(f.column_units)} if f.column_units else {})}
                   for f in task.fields},
        "chunks": [{"index": i, "start": lo, "stop": hi} for i, (lo, hi) in enumerate(plan.chunks)],
        "n_failed": n_failed, "scheduler": where, "elapsed_s": round(elapsed, 6),
    }


def manifest_text(doc: dict) -> str:
    """The manifest as JSON: one top-level key per line, one field or chunk per line."""
    lines = []
    for k, v in doc.items():
        if k in ("fields", "chunks") and v:
            items = [f"  {json.dumps(name)}: {json.dumps(x)}" for name, x in v.items()] if k == "fields" \
                else [f"  {json.dumps(x)}" for x in v]
            o, c = ("{", "}") if k == "fields" else ("[", "]")
            lines.append(f" {json.dumps(k)}: {o}\n" + ",\n".join(items) + f"\n {c}")
        else:
            lines.append(f" {json.dumps(k)}: {json.dumps(v)}")
    return "{\n" + ",\n".join(lines) + "\n}\n"


def write_json(path: Path, doc: dict) -> None:
    """Write ``doc`` (:func:`manifest_text`) to ``path`` atomically (a temporary file, then renamed)."""
    tmp = path.with_suffix(".json.tmp")
    tmp.write_text(manifest_text(doc), encoding="utf-8")
    os.replace(tmp, path)
