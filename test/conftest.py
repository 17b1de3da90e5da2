"""Shared fixtures. Everything here is small: the suite must stay fast on 2 cores."""
import os

os.environ.setdefault("MUJOCO_GL", "egl")

import pytest  # noqa: E402
import torch  # noqa: E402


@pytest.fixture(autouse=True)
def one_torch_thread():
    # Test models are tiny: a second thread only adds contention (measured 30x slower on the
    # 2-core box while a trainer ran). Restore afterwards.
    before = torch.get_num_threads()
    torch.set_num_threads(1)
    yield
    torch.set_num_threads(before)
