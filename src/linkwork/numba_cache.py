"""Numba's on-disk cache, for linkwork's kernels only, authenticated: a file we did not write is not loaded.

Numba caches a compiled function as pickles (``.nbi`` index, ``.nbc`` data) beside its source and loads them
with ``pickle.loads`` — so a file planted in the cache directory would run code in the next process, and
one corrupted file (truncated, garbage) made every later process fail (``UnpicklingError``, ``EOFError``).
:func:`install` replaces Numba's cache-file class by :class:`AuthenticatedCacheFile`, which, for cache files
under linkwork's own directories (the package, and :func:`linkwork.engines.generated_source.cache_dir`):

    on save:  the file's bytes B are written as Numba does, then ``<file>.hmac`` = HMAC-SHA256(key, name ‖ B);
    on load:  B is read and its HMAC compared (``hmac.compare_digest``) *before* anything is unpickled; a
              missing tag (a file we never signed) is a quiet cache miss; a wrong or unreadable tag, or bytes
              that do not unpickle, a miss with one warning line — Numba then compiles again and overwrites
              the entry.

Numba itself is not imported here (it costs about 0.5 s of start-up): :func:`install` swaps the class at once
if Numba is loaded, and otherwise puts an import hook on ``numba.core.caching`` that swaps it the moment Numba
loads — before any kernel can be decorated.  The class is made then (:func:`__getattr__`), from
:class:`AuthenticatedMixin` and Numba's class.

The key is 32 random bytes in ``~/.config/linkwork/cache.key`` (``$LINKWORK_KEY_FILE``), made on first use with
mode 0600, outside every cache directory; where it cannot be read or made, a per-process key is used (nothing
on disk is then trusted: every process compiles).  Cache files of other libraries are left to Numba.

>>> tag(b"k" * 32, "f.nbi", b"data") == tag(b"k" * 32, "f.nbi", b"data"), tag(b"k" * 32, "f.nbi", b"datb")[:8] != ""
(True, True)
"""

from __future__ import annotations

import hashlib
import hmac
import importlib.abc
import importlib.machinery
import os
import pickle
import secrets
import sys
import warnings
from pathlib import Path

__all__ = ["install", "tag", "cache_key", "AuthenticatedCacheFile", "AuthenticatedMixin", "TRUSTED_ROOTS",
           "DEPENDENCIES", "dependency_stamp"]

#: directories whose Numba cache files are authenticated (the package; the kernel cache is added by install)
TRUSTED_ROOTS: list = [str(Path(__file__).resolve().parent)]

_KEY: list = []
_WARNED: set = set()
_CLASS: list = []          # the AuthenticatedCacheFile class, made once Numba is loaded

def tag(key: bytes, name: str, data: bytes) -> str:
    """HMAC-SHA256 (hex) of a cache file's name and bytes."""
    return hmac.new(key, name.encode() + b"\0" + data, hashlib.sha256).hexdigest()


def cache_key() -> bytes:
    """The per-user key (see the module), made once; a per-process key where none can be kept."""
    if _KEY:
        return _KEY[0]
    path = Path(os.environ.get("LINKWORK_KEY_FILE") or Path.home() / ".config" / "linkwork" / "cache.key")
    key = None
    try:
        if not path.exists():
            path.parent.mkdir(parents=True, exist_ok=True, mode=0o700)
            fd = os.open(path, os.O_WRONLY | os.O_CREAT | os.O_EXCL, 0o600)
            with os.fdopen(fd, "wb") as f:
                f.write(secrets.token_bytes(32))
        st = path.stat()
        if st.st_mode & 0o077 == 0 and (not hasattr(os, "getuid") or st.st_uid == os.getuid()):
            key = path.read_bytes()
    except OSError:
        key = None
    if not key or len(key) < 32:
        key = secrets.token_bytes(32)
    _KEY.append(key)
    return key


def _ours(path: str) -> bool:
    p = os.path.realpath(path)
    return any(p == r or p.startswith(r + os.sep) for r in TRUSTED_ROOTS)


def _miss(path: str, why: str) -> None:
    if path not in _WARNED:
        _WARNED.add(path)
        warnings.warn(f"linkwork: ignored the compiled-kernel cache file {os.path.basename(path)} ({why}); "
                      "compiling again", stacklevel=4)


#: kernels that compile in functions of other modules (inlined): (folder, module) → those modules' files, relative
#: to the package.  Numba stamps a cache with the kernel's own source file only, so an edit of elimination.py
#: alone left the tracker's cached kernels running the old elimination; their stamp now holds these files' hashes.
DEPENDENCIES = {("homotopy", "compiled"): ("homotopy/elimination.py", "homotopy/borrow.py"),
                ("homotopy", "newton"): ("homotopy/compiled.py", "homotopy/elimination.py", "homotopy/borrow.py"),
                ("engines", "_generic_kernel"): ("engines/sincos.py",)}
#: the package folder the DEPENDENCIES paths are relative to
PACKAGE = Path(__file__).resolve().parent


def dependency_stamp(cache_path: str, filename_base: str) -> tuple:
    """SHA-256 digests of the files a kernel inlines (DEPENDENCIES: its cache folder, ``<module>/__pycache__``
    or the same path under ``NUMBA_CACHE_DIR``, and the module of its file name), () for other kernels."""
    parts = Path(cache_path).parts
    parts = parts[:-1] if parts and parts[-1] == "__pycache__" else parts
    if len(parts) < 2 or parts[-2] != "linkwork":
        return ()
    files = DEPENDENCIES.get((parts[-1], filename_base.split(".", 1)[0]), ())
    out = []
    for f in files:
        try:
            out.append((f, hashlib.sha256((PACKAGE / f).read_bytes()).hexdigest()))
        except OSError:
            out.append((f, None))
    return tuple(out)


class AuthenticatedMixin:
    """The methods of :data:`AuthenticatedCacheFile` (Numba's IndexDataCacheFile with an HMAC tag beside
    every file under TRUSTED_ROOTS, see the module, and a stamp that includes the files a kernel inlines:
    :func:`dependency_stamp`); the class itself is made when Numba is loaded."""

    def __init__(self, cache_path, filename_base, source_stamp):
        extra = dependency_stamp(cache_path, filename_base) if _ours(cache_path) else ()
        super().__init__(cache_path, filename_base, (source_stamp, extra) if extra else source_stamp)

    def _read(self, path: str):
        """The file's bytes if its tag is right, else None (after a warning)."""
        try:
            with open(path, "rb") as f:
                data = f.read()
        except FileNotFoundError:
            raise
        except OSError as e:
            _miss(path, type(e).__name__)
            return None
        try:
            want = Path(path + ".hmac").read_text(encoding="ascii").strip()
        except FileNotFoundError:
            return None                 # never signed (another version wrote it, or someone planted it): a quiet miss
        except (OSError, UnicodeDecodeError):
            _miss(path, "unreadable authentication tag")
            return None
        if not hmac.compare_digest(want, tag(cache_key(), os.path.basename(path), data)):
            _miss(path, "authentication tag does not match")
            return None
        return data

    def _sign(self, path: str) -> None:
        try:
            data = Path(path).read_bytes()
            tmp = f"{path}.hmac.tmp.{secrets.token_hex(8)}"
            Path(tmp).write_text(tag(cache_key(), os.path.basename(path), data), encoding="ascii")
            os.replace(tmp, path + ".hmac")
        except OSError:
            pass

    def _load_index(self):
        if not _ours(self._index_path):
            return super()._load_index()
        try:
            data = self._read(self._index_path)
        except FileNotFoundError:
            return {}
        if data is None:
            return {}
        try:
            version, rest = _split_pickle(data)
            if version != self._version:
                return {}
            stamp, overloads = pickle.loads(rest)
        except Exception as e:                                   # authenticated but unreadable: a miss
            _miss(self._index_path, type(e).__name__)
            return {}
        return overloads if stamp == self._source_stamp else {}

    def _save_index(self, overloads):
        super()._save_index(overloads)
        if _ours(self._index_path):
            self._sign(self._index_path)

    def _load_data(self, name):
        path = self._data_path(name)
        if not _ours(path):
            return super()._load_data(name)
        data = self._read(path)
        if data is None:
            raise OSError("unauthenticated cache data")           # Numba's load() treats OSError as a miss
        try:
            return pickle.loads(data)
        except Exception as e:
            _miss(path, type(e).__name__)
            raise OSError("unreadable cache data") from None

    def _save_data(self, name, data):
        super()._save_data(name, data)
        path = self._data_path(name)
        if _ours(path):
            self._sign(path)


def _make_class(caching):
    """The class :data:`AuthenticatedCacheFile` on Numba's ``caching`` module (made once)."""
    if not _CLASS:
        _CLASS.append(type("AuthenticatedCacheFile", (AuthenticatedMixin, caching.IndexDataCacheFile),
                           {"__doc__": AuthenticatedMixin.__doc__, "__module__": __name__}))
    return _CLASS[0]


def _split_pickle(data: bytes):
    """(the first pickled object, the bytes after it) of ``data``, as Numba's index file holds them."""
    import io
    f = io.BytesIO(data)
    first = pickle.load(f)
    return first, f.read()


class _PatchOnImport(importlib.abc.MetaPathFinder):
    """Loads ``numba.core.caching`` as usual, then swaps its IndexDataCacheFile for ours: Numba is not
    imported by ``import linkwork`` (it costs about 0.5 s), yet no kernel is ever cached without the tag."""

    def find_spec(self, fullname, path=None, target=None):
        if fullname != "numba.core.caching":
            return None
        spec = importlib.machinery.PathFinder.find_spec(fullname, path)
        if spec is not None and spec.loader is not None:
            spec.loader = _PatchingLoader(spec.loader)
        return spec


class _PatchingLoader(importlib.abc.Loader):
    def __init__(self, inner):
        self.inner = inner

    def create_module(self, spec):
        return self.inner.create_module(spec)

    def exec_module(self, module):
        self.inner.exec_module(module)
        _patch(module)

    def __getattr__(self, name):                   # get_source, is_package, ...: the wrapped loader's
        return getattr(self.inner, name)


def _patch(caching) -> None:
    if not (_CLASS and caching.IndexDataCacheFile is _CLASS[0]):
        caching.IndexDataCacheFile = _make_class(caching)


def install(extra_root=None) -> None:
    """Use :class:`AuthenticatedCacheFile` for every Numba cache made from now on; ``extra_root``: one more
    directory whose cache files are ours (the kernel cache directory).  Numba is not imported here: if it is
    not loaded yet, the swap happens when it is (an import hook on ``numba.core.caching``)."""
    if extra_root is not None:
        r = os.path.realpath(str(extra_root))
        if r not in TRUSTED_ROOTS:
            TRUSTED_ROOTS.append(r)
    caching = sys.modules.get("numba.core.caching")
    if caching is not None:
        _patch(caching)
    elif not any(isinstance(f, _PatchOnImport) for f in sys.meta_path):
        sys.meta_path.insert(0, _PatchOnImport())


def __getattr__(name):
    if name == "AuthenticatedCacheFile":          # made on first use: it subclasses a Numba class
        from numba.core import caching
        return _make_class(caching)
    raise AttributeError(f"module {__name__!r} has no attribute {name!r}")
