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


@pytest.fixture(scope="session")
def simulated_scans():
    """``simulated_scans(frames, beams, columns)``: the scans of a small simulated drive (seed 7),
    each drive simulated once per session; the capture and bag writers' tests share it."""
    from staticmap.simulation import SimulationConfig, simulate
    from staticmap.simulation.config import SensorConfig

    made: dict[tuple[int, int, int], list] = {}

    def scans(frames: int, beams: int, columns: int) -> list:
        key = (frames, beams, columns)
        if key not in made:
            config = SimulationConfig(
                frames=frames, seed=7, sensor=SensorConfig(beams=beams, columns=columns)
            )
            made[key] = list(simulate(config))
        return made[key]

    return scans


@pytest.fixture(scope="session")
def simulated_sequence(tmp_path_factory):
    """``simulated_sequence(frames)``: a 32-beam drive written by ``staticmap simulate``, once per
    frame count and session (the poses CLI tests share it)."""
    from typer.testing import CliRunner

    from staticmap.cli import app

    made: dict[int, object] = {}

    def sequence(frames: int):
        if frames not in made:
            out = tmp_path_factory.mktemp("sim") / "seq"
            result = CliRunner().invoke(
                app,
                [
                    "simulate",
                    str(out),
                    "--frames",
                    str(frames),
                    "--beams",
                    "32",
                    "--columns",
                    "512",
                ],
            )
            assert result.exit_code == 0, result.output
            made[frames] = out
        return made[frames]

    return sequence
