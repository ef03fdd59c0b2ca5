"""The kernel caches are ours or not used (issue 13, item 2): Numba's cache files under linkwork's directories
carry an HMAC tag, checked before anything is unpickled; a planted or corrupted file is a cache miss, never run;
a cache directory others can write is not used."""

import os
import subprocess
import sys
import warnings
from pathlib import Path

import pytest

from linkwork.engines.generated_source import cache_dir
from linkwork.numba_cache import AuthenticatedCacheFile, tag

SCRIPT = """
import numpy as np, linkwork as lw
q = np.random.default_rng(0).uniform(-1, 1, (5000, 6))
print(repr(float(lw.kinematics(lw.mechanisms.puma560(), q, engine="generated").p_WB[7, -1, 0])))
"""


def _run(tmp_path):
    env = dict(os.environ, LINKWORK_CACHE_DIR=str(tmp_path / "cache"), LINKWORK_KEY_FILE=str(tmp_path / "key"))
    r = subprocess.run([sys.executable, "-c", SCRIPT], capture_output=True, text=True, env=env, timeout=600)
    assert r.returncode == 0, r.stderr
    return r.stdout.strip(), r.stderr


@pytest.mark.slow
def test_planted_and_corrupted_cache_files_are_never_loaded(tmp_path):
    first, _ = _run(tmp_path)
    pyc = tmp_path / "cache" / "__pycache__"
    nbc = sorted(pyc.glob("*.nbc"))
    assert nbc and all(Path(f"{f}.hmac").exists() for f in nbc + sorted(pyc.glob("*.nbi")))
    assert (tmp_path / "key").stat().st_mode & 0o077 == 0
    stamp = {f: f.stat().st_mtime_ns for f in nbc}
    again, err = _run(tmp_path)                                  # loaded from the cache: nothing rewritten
    assert again == first and "ignored" not in err
    assert {f: f.stat().st_mtime_ns for f in nbc} == stamp
    # a pickle that would create a file when loaded, put in place of the data file (the tag is now wrong)
    pwned = tmp_path / "pwned"

    class Evil:
        def __reduce__(self):
            return (open, (str(pwned), "w"))

    import pickle
    nbc[0].write_bytes(pickle.dumps(Evil()))
    again, err = _run(tmp_path)
    assert again == first and not pwned.exists() and "authentication tag does not match" in err
    # garbage in the index with no tag at all: a quiet miss, compiled again, the same numbers
    for f in pyc.glob("*.nbi"):
        f.write_bytes(b"garbage")
        Path(f"{f}.hmac").unlink()
    again, err = _run(tmp_path)
    assert again == first and "Traceback" not in err


def test_tags_bind_name_bytes_and_key(tmp_path):
    k = b"k" * 32
    assert tag(k, "a.nbi", b"x") != tag(k, "b.nbi", b"x") != tag(k, "a.nbi", b"y")
    assert tag(k, "a.nbi", b"x") != tag(b"j" * 32, "a.nbi", b"x")
    from numba.core import caching
    assert caching.IndexDataCacheFile is AuthenticatedCacheFile          # import linkwork installed it


def test_a_cache_directory_others_can_write_is_not_used(tmp_path, monkeypatch):
    d = tmp_path / "shared"
    d.mkdir()
    d.chmod(0o777)
    monkeypatch.setenv("LINKWORK_CACHE_DIR", str(d))
    with warnings.catch_warnings(record=True) as w:
        warnings.simplefilter("always")
        assert cache_dir() is None
    assert any("writable by others" in str(x.message) for x in w)
    d.chmod(0o700)
    assert cache_dir() == d


def test_a_kernel_cache_goes_stale_when_a_module_it_inlines_changes(tmp_path, monkeypatch):
    """The tracker's kernels compile in elimination.py's functions; Numba stamps a cache with compiled.py
    only, so an edit of elimination.py alone kept the old code.  Now the stamp holds the inlined files' hashes."""
    import hashlib
    from linkwork import numba_cache
    real = numba_cache.dependency_stamp(str(numba_cache.PACKAGE / "homotopy" / "__pycache__"),
                                        "compiled._track_kernel_py-571.py311")
    want = [(f, hashlib.sha256((numba_cache.PACKAGE / f).read_bytes()).hexdigest())
            for f in ("homotopy/elimination.py", "homotopy/borrow.py")]
    assert list(real) == want
    assert numba_cache.dependency_stamp(str(tmp_path / "x" / "linkwork" / "homotopy"), "newton._k-3.py311")[0][0] \
        == "homotopy/compiled.py"                                            # a NUMBA_CACHE_DIR layout
    assert numba_cache.dependency_stamp(str(numba_cache.PACKAGE / "homotopy" / "__pycache__"), "tracker.f-1") == ()
    pkg = tmp_path / "linkwork"
    (pkg / "homotopy" / "__pycache__").mkdir(parents=True)
    for f in ("elimination.py", "borrow.py"):
        (pkg / "homotopy" / f).write_text("# v1\n")
    monkeypatch.setattr(numba_cache, "PACKAGE", pkg)
    monkeypatch.setattr(numba_cache, "TRUSTED_ROOTS", [str(tmp_path)])

    def cache(base="compiled.k-1.py311"):
        return AuthenticatedCacheFile(cache_path=str(pkg / "homotopy" / "__pycache__"), filename_base=base,
                                      source_stamp=(1.0, 10))
    cache().save(("sig",), {"code": 1})
    cache("tracker.k-1.py311").save(("sig",), {"code": 2})
    assert cache().load(("sig",)) == {"code": 1} and cache("tracker.k-1.py311").load(("sig",)) == {"code": 2}
    (pkg / "homotopy" / "elimination.py").write_text("# v2\n")
    assert cache().load(("sig",)) is None                                    # stale: compiled again
    assert cache("tracker.k-1.py311").load(("sig",)) == {"code": 2}          # a kernel that inlines nothing else
