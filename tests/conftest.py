import pytest


@pytest.fixture(autouse=True, scope="module")
def one_torch_thread():
    """Every test module runs torch on one thread: small tensors on a shared 2-core machine run
    fastest (and steadiest) that way, and index_add with several threads is ~100x slower there."""
    try:
        import torch
    except ImportError:
        yield
        return
    previous = torch.get_num_threads()
    torch.set_num_threads(1)
    yield
    torch.set_num_threads(previous)
