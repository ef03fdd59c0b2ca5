"""Where a sweep's numbers go: the :class:`SweepResult`, and an ``out_dir`` of ``.npy`` files with a manifest.

With ``out_dir=``, each field is one ``.npy`` file, preallocated with real blocks
(:func:`preallocate`) and filled chunk by chunk with ordinary file writes (:func:`write_chunk`;
never a memory map, so a full disk is an error here, not a SIGBUS), described by
``manifest.json`` (:func:`manifest`; written with ``"complete": false`` first and ``true`` at
the end); each chunk written is appended to the journal :data:`JOURNAL` (:func:`record_chunk`,
:func:`written_chunks`: what a resumed sweep skips); :func:`load_sweep` memory-maps them back.
Everything the journal and the manifest say is durable first: a chunk's rows are fsynced in every file
before its journal line is written, the line is fsynced before the chunk is reported, and the manifest
is fsynced, renamed into place and its directory fsynced (:func:`write_json`, :func:`sync_dir`).
The format is docs/sweep.md's.

>>> manifest_text({"format": FORMAT, "n": 3, "chunks": [{"index": 0, "start": 0, "stop": 3}]}).splitlines()[2]
' "n": 3,'
"""

from __future__ import annotations

import errno
import json
import math
import os
import shutil
import warnings
from dataclasses import dataclass, field
from pathlib import Path
from typing import Mapping

import numpy as np

from ..errors import InputError
from ..report import package_version
from .fields import file_names

__all__ = ["SweepResult", "load_sweep", "remove_sweep", "MANIFEST", "JOURNAL", "FORMAT", "FORMAT_VERSION",
           "preallocate", "write_chunk", "write_rows", "record_chunk", "written_chunks", "field_bytes", "no_space",
           "manifest", "manifest_text", "write_json", "sync_dir"]

#: the name of the manifest in an ``out_dir``, and its format tag
MANIFEST = "manifest.json"
#: the journal of the chunks written so far (one JSON line per chunk), beside the manifest until the sweep ends
JOURNAL = "chunks-written.jsonl"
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
    ``missing``: None, or — for an unfinished sweep read with ``load_sweep(d, partial=True)`` — a
    boolean (N,) marking the samples of chunks not written (NaN in every float field).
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
    missing: np.ndarray | None = None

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
    def load(cls, out_dir, partial: bool = False) -> "SweepResult":
        """The sweep written to ``out_dir`` (its arrays memory-mapped, read-only; :func:`load_sweep`)."""
        return load_sweep(out_dir, partial)

    def __repr__(self) -> str:
        from ..notebook import sweep_repr          # one line: n, the fields' shapes, failures, out_dir
        return sweep_repr(self)

    def _repr_html_(self) -> str:
        from ..notebook import sweep_html          # Jupyter: a table of the fields (name, shape, unit, …)
        return sweep_html(self)


def load_sweep(out_dir, partial: bool = False) -> SweepResult:
    """Read a sweep written with ``out_dir=``: the manifest, and each field's ``.npy`` memory-mapped.

    A sweep that did not finish (``complete: false``) is refused — its unwritten rows are not results —
    unless ``partial=True``: then the fields are read into memory with the samples of the chunks not
    written (per the journal, :data:`JOURNAL`) set to NaN (float fields; others keep 0), marked in
    ``missing``, and ``n_failed`` counts the written chunks' failures only."""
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
        return _from_manifest(d, man, partial)
    except InputError:
        raise
    except (KeyError, TypeError, ValueError, OSError) as e:
        raise InputError(f"{d / MANIFEST}: an incomplete or damaged sweep manifest ({type(e).__name__}: {e})"[:300]) \
            from None


def _partial_fields(d: Path, man: dict, fields: dict, chunks: tuple):
    """(fields in memory with unwritten rows NaN, the missing mask, the written chunks' n_failed)."""
    done = written_chunks(d, chunks)
    missing = np.ones(int(man["n"]), dtype=bool)
    for i in done:
        missing[chunks[i][0]:chunks[i][1]] = False
    out = {}
    for k, v in fields.items():
        a = np.array(v)
        if np.issubdtype(a.dtype, np.floating):
            a[missing] = np.nan
        out[k] = a
    warnings.warn(f"{d}: the sweep written here did not finish: {len(done)} of {len(chunks)} chunks written; "
                  f"{int(missing.sum())} samples are missing (NaN, `missing`)", stacklevel=4)
    return out, missing, sum(done.values())


def _from_manifest(d: Path, man: dict, partial: bool = False) -> SweepResult:
    """The SweepResult a (format-checked) manifest describes."""
    if man.get("format") != FORMAT:
        raise InputError(f"{d / MANIFEST}: not a {FORMAT} manifest (format {man.get('format')!r})")
    chunks = tuple((c["start"], c["stop"]) for c in man["chunks"])
    complete = man.get("complete", False) is True
    if not complete and not partial:
        k = len(written_chunks(d, chunks))
        raise InputError(f"{d}: the sweep written here did not finish ({k} of {len(chunks)} chunks written); "
                         "finish it with sweep(..., out_dir=, resume=True) (linkwork sweep … --resume), or read "
                         "what was written with load_sweep(dir, partial=True)")
    fields = {k: np.load(d / f["file"], mmap_mode="r") for k, f in man["fields"].items()}
    missing, n_failed = None, man.get("n_failed", 0)
    if not complete:
        fields, missing, n_failed = _partial_fields(d, man, fields, chunks)
    return SweepResult(fields, man["n"], tuple(man["input_names"]), tuple(man["q_names"]), tuple(man["bodies"]),
                       {k: f["unit"] for k, f in man["fields"].items()},
                       {k: f["description"] for k, f in man["fields"].items()},
                       chunks, n_failed, d, man, man.get("elapsed_s", 0.0), missing)


def remove_sweep(d: Path) -> list:
    """Delete the sweep written in ``d`` — the ``.npy`` files its manifest names (plain file names in ``d``
    only: nothing outside it, nothing the manifest did not write), the journal and the manifest — and return the names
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
    for name in (JOURNAL, MANIFEST):
        if (d / name).exists():
            (d / name).unlink()
            removed.append(name)
    return removed


#: errno values that mean "the file system cannot hold the output"
NO_SPACE = (errno.ENOSPC, getattr(errno, "EDQUOT", errno.ENOSPC), errno.EFBIG)


def field_bytes(fields, n: int) -> int:
    """The bytes of the fields' data for n samples (the ``.npy`` headers aside)."""
    return sum(n * math.prod(f.shape) * np.dtype(f.dtype).itemsize for f in fields)


def no_space(d: Path, what: str, need: int) -> InputError:
    """The one error of a full disk (or quota, or file-size limit) under ``d``."""
    try:
        free = f"{shutil.disk_usage(d).free:,} bytes free"
    except OSError:
        free = "free space unknown"
    return InputError(f"out_dir {str(d)!r}: not enough space for {what}: it needs {need:,} bytes ({free}); "
                      "free some space (or choose another out_dir) and resume with resume=True (--resume)")


def sync_dir(d: Path) -> None:
    """``os.fsync`` of the directory ``d``, so that a name created, renamed or removed in it survives a power
    loss (file systems that cannot sync a directory are left as they are)."""
    try:
        fd = os.open(d, os.O_RDONLY | getattr(os, "O_DIRECTORY", 0))
    except OSError:
        return
    try:
        os.fsync(fd)
    except OSError as e:
        if e.errno not in (errno.EINVAL, errno.ENOTSUP, errno.EBADF):
            raise
    finally:
        os.close(fd)


def _allocate(fh, size: int) -> None:
    """Give the open file ``size`` bytes of real blocks (os.posix_fallocate), so a full disk shows here,
    as ENOSPC, and never later as SIGBUS; where the file system cannot, the file is only extended (the
    chunks are then written with file writes, whose ENOSPC is caught as well)."""
    fh.flush()
    if hasattr(os, "posix_fallocate"):
        try:
            os.posix_fallocate(fh.fileno(), 0, size)
            return
        except OSError as e:
            if e.errno in NO_SPACE:
                raise
    fh.truncate(size)


def preallocate(d: Path, fields, n: int) -> None:
    """Create ``d`` and one zero-filled ``.npy`` file (n, …) per field, its blocks allocated.

    Free space is checked first, then each file gets its blocks (:func:`_allocate`); a full disk is
    one :class:`~linkwork.errors.InputError` naming ``d`` and the bytes needed, and the files made so
    far are removed."""
    d.mkdir(parents=True, exist_ok=True)
    files = file_names(fields)
    need = field_bytes(fields, n)
    try:
        if shutil.disk_usage(d).free < need:
            raise no_space(d, f"the sweep's {len(fields)} output files", need)
    except OSError:
        pass
    made = []
    try:
        for f in fields:
            path = d / files[f.name]
            dt = np.dtype(f.dtype)
            with open(path, "wb") as fh:
                made.append(path)
                np.lib.format.write_array_header_1_0(fh, {"descr": np.lib.format.dtype_to_descr(dt),
                                                          "fortran_order": False, "shape": (n, *f.shape)})
                _allocate(fh, fh.tell() + n * math.prod(f.shape) * dt.itemsize)
                os.fsync(fh.fileno())
        sync_dir(d)
    except OSError as e:
        for path in made:
            path.unlink(missing_ok=True)
        if e.errno in NO_SPACE:
            raise no_space(d, f"the sweep's {len(fields)} output files", need) from None
        raise


def _data_offset(fh, path: Path):
    """(offset of the data, shape, dtype) of an open ``.npy`` file."""
    version = np.lib.format.read_magic(fh)
    read = np.lib.format.read_array_header_1_0 if version == (1, 0) else np.lib.format.read_array_header_2_0
    shape, fortran, dtype = read(fh)
    if fortran:
        raise InputError(f"{path}: not a file this sweep wrote (Fortran order)")
    return fh.tell(), shape, dtype


def write_rows(path: Path, lo: int, v) -> None:
    """Write rows lo, lo + 1, … of the ``.npy`` file ``path`` with ordinary file writes (no memory map:
    a full disk is an OSError here, not a SIGBUS), then ``os.fsync`` them: they are on the disk before the
    journal line that says so (:func:`record_chunk`)."""
    with open(path, "r+b", buffering=0) as fh:
        offset, shape, dtype = _data_offset(fh, path)
        a = np.ascontiguousarray(v, dtype=dtype)
        if a.shape[1:] != tuple(shape[1:]) or lo + a.shape[0] > shape[0]:
            raise InputError(f"{path}: rows {lo}..{lo + a.shape[0]} of shape {a.shape[1:]} do not fit {shape}")
        buf = memoryview(a).cast("B")
        fh.seek(offset + lo * math.prod(shape[1:]) * dtype.itemsize)
        while buf:
            k = fh.write(buf)
            if not k:
                raise OSError(errno.ENOSPC, "short write", str(path))
            buf = buf[k:]
        os.fsync(fh.fileno())


def write_chunk(d: Path, fields, lo: int, hi: int, values: Mapping) -> None:
    """Write samples [lo, hi) of each field's values into its ``.npy`` file in ``d`` (:func:`write_rows`);
    a full disk is one InputError naming ``d`` and the bytes."""
    files = file_names(fields)
    for k, v in values.items():
        try:
            write_rows(d / files[k], lo, v)
        except OSError as e:
            if e.errno in NO_SPACE:
                raise no_space(d, f"samples {lo}..{hi} of {k!r}", int(np.asarray(v).nbytes)) from None
            raise


# ----------------------------------------------------------------------------- the journal of written chunks
def record_chunk(d: Path, index: int, lo: int, hi: int, n_failed: int) -> None:
    """Append one line {"index", "start", "stop", "n_failed"} to ``d``/:data:`JOURNAL` — after the
    chunk's rows are in every file (and fsynced there, :func:`write_rows`), so a chunk listed there is
    written; the line is fsynced before this returns (the chunk is reported written after), and the
    directory too when the journal is new."""
    line = json.dumps({"index": int(index), "start": int(lo), "stop": int(hi), "n_failed": int(n_failed)}) + "\n"
    try:
        new = not (d / JOURNAL).exists()
        fd = os.open(d / JOURNAL, os.O_WRONLY | os.O_APPEND | os.O_CREAT, 0o644)
        try:
            data = line.encode("ascii")
            if os.write(fd, data) != len(data):
                raise OSError(errno.ENOSPC, "short write", str(d / JOURNAL))
            os.fsync(fd)
        finally:
            os.close(fd)
        if new:
            sync_dir(d)
    except OSError as e:
        if e.errno in NO_SPACE:
            raise no_space(d, f"the record of chunk {index}", len(line)) from None
        raise


def written_chunks(d: Path, chunks) -> dict:
    """{index: n_failed} of the chunks the journal lists (lines that do not parse, or name a chunk that is
    not ``chunks[index]``, are ignored: a line torn by a kill is not a chunk written)."""
    try:
        text = (d / JOURNAL).read_text(encoding="ascii", errors="replace")
    except FileNotFoundError:
        return {}
    done = {}
    for line in text.splitlines():
        try:
            r = json.loads(line)
            i = int(r["index"])
            if 0 <= i < len(chunks) and tuple(chunks[i]) == (int(r["start"]), int(r["stop"])):
                done[i] = int(r["n_failed"])
        except (ValueError, KeyError, TypeError):
            continue
    return done


def manifest(plan, complete: bool, n_failed: int, where: str, elapsed: float, fingerprint: str | None = None) -> dict:
    """The manifest of a :class:`~linkwork.sweep.plan.Plan`'s ``out_dir`` (docs/sweep.md); ``fingerprint``:
    the digest of the system, inputs and options that a resumed sweep must match."""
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
        "n_failed": n_failed, "scheduler": where, "elapsed_s": round(elapsed, 6), "fingerprint": fingerprint,
        **({} if complete else {"journal": JOURNAL}),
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
    """Write ``doc`` (:func:`manifest_text`) to ``path`` atomically and durably: a temporary file, fsynced,
    renamed over ``path``, then the directory fsynced (the new name survives a power loss)."""
    tmp = path.with_suffix(".json.tmp")
    with open(tmp, "w", encoding="utf-8") as f:
        f.write(manifest_text(doc))
        f.flush()
        os.fsync(f.fileno())
    os.replace(tmp, path)
    sync_dir(path.parent)
