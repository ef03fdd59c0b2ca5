import os
import sys
from pathlib import Path

sys.path.insert(0, str(Path(__file__).parent))

from helpers import kernel_cache_dir  # noqa: E402

ROOT = Path(__file__).resolve().parents[1]
_saved_env: dict[str, str | None] = {}


def pytest_configure(config):
    """Generated kernels go to the checkout's own cache, ``<checkout>/.pytest-kernels/<hash>/``
    (helpers.kernel_cache_dir), kept from one run to the next so that only the first run of a checkout
    compiles them; never the user's ~/.cache.  Set before collection, so kernels built while importing
    test modules, in subprocesses and on Dask workers go there too; for this session only."""
    _saved_env["LINKWORK_CACHE_DIR"] = os.environ.get("LINKWORK_CACHE_DIR")
    os.environ["LINKWORK_CACHE_DIR"] = str(kernel_cache_dir(ROOT))


def pytest_unconfigure(config):
    old = _saved_env.pop("LINKWORK_CACHE_DIR", None)
    if old is None:
        os.environ.pop("LINKWORK_CACHE_DIR", None)
    else:
        os.environ["LINKWORK_CACHE_DIR"] = old
