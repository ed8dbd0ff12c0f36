import pytest


@pytest.fixture(autouse=True, scope="module")
def one_torch_thread(request):
    """Network tests run on one torch thread: small tensors on a shared 2-core machine run
    fastest (and steadiest) that way."""
    if not request.module.__name__.startswith("test_mambamos"):
        yield
        return
    import torch

    previous = torch.get_num_threads()
    torch.set_num_threads(1)
    yield
    torch.set_num_threads(previous)
