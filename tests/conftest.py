import sys
from pathlib import Path

sys.path.insert(0, str(Path(__file__).parent))

import pytest  # noqa: E402


@pytest.fixture(autouse=True, scope="session")
def _compiled_kernels_cache(tmp_path_factory):
    """Generated kernels (linkwork.compiled) go to a temporary directory, not the user's ~/.cache."""
    mp = pytest.MonkeyPatch()
    mp.setenv("LINKWORK_CACHE_DIR", str(tmp_path_factory.mktemp("lw-compiled")))
    yield
    mp.undo()
