"""Shared fixtures: MPI communicator, output folders, serial-only marker handling."""
import pytest
from mpi4py import MPI


def pytest_collection_modifyitems(config, items):
    # The default suite leaves out long runs unless asked for with -m slow.
    markexpr = config.getoption("-m") or ""
    if "slow" not in markexpr:
        skip_slow = pytest.mark.skip(reason="slow: run with -m slow")
        for item in items:
            if "slow" in item.keywords:
                item.add_marker(skip_slow)
    if MPI.COMM_WORLD.size > 1:
        skip_serial = pytest.mark.skip(reason="serial only")
        for item in items:
            if "serial" in item.keywords:
                item.add_marker(skip_serial)


@pytest.fixture
def comm():
    return MPI.COMM_WORLD


@pytest.fixture
def outdir(tmp_path_factory):
    """A folder shared by all ranks (rank 0 creates its name)."""
    name = None
    if MPI.COMM_WORLD.rank == 0:
        name = str(tmp_path_factory.mktemp("out"))
    return MPI.COMM_WORLD.bcast(name, root=0)
