import pytest

TINY = ["--task", "hurdle", "--stages", "2", "--max-height", "0.1", "--iterations", "2", "--popsize", "4",
        "--workers", "1"]


@pytest.fixture(scope="session")
def tiny_run(tmp_path_factory):
    """A tiny curricular + vanilla run (2 stages, 2 generations of 4): about 5 s."""
    from bench.cli import main

    out = tmp_path_factory.mktemp("cto") / "run"
    assert main(["cto", *TINY, "--out", str(out)]) == 0
    return out
