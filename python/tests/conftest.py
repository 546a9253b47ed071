import os
import pathlib

import pytest

SOURCE = pathlib.Path(os.environ.get("HMT_SOURCE_DIR", pathlib.Path(__file__).resolve().parents[2]))
SHARED = pathlib.Path(os.environ.get("HMT_SHARED_DATA_DIR", SOURCE.parent / "shared" / "data"))


@pytest.fixture
def problems():
    return SOURCE / "problems"


@pytest.fixture
def maps():
    d = SHARED / "efficiency-maps"
    if not d.is_dir():
        pytest.skip(f"the public efficiency maps are not at {d} (CI has them)")
    return d
