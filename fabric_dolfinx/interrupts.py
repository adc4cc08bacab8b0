"""SIGINT and SIGTERM that end a run cleanly, at the same point on every MPI rank.

:func:`install` replaces the two signals' handlers by one that only notes the signal; the
solvers call :func:`check` at their step boundaries (collective on their communicator: the
ranks agree, so every rank raises :class:`Interrupted` at the same step and can close its files
together). A second signal while the first is pending ends the process at once. Without
:func:`install` (the library used from a script of one's own), :func:`check` does nothing and
costs nothing.
"""
from __future__ import annotations

import os
import signal

_SIGNALS = (signal.SIGINT, signal.SIGTERM)
_state = {"installed": False, "pending": 0, "previous": {}}


class Interrupted(Exception):
    """A run was interrupted by a signal; ``signum`` the signal, ``exit_code`` 128 + signum
    (130 for SIGINT, 143 for SIGTERM)."""

    def __init__(self, signum: int, where: str = ""):
        self.signum = int(signum)
        name = signal.Signals(self.signum).name
        super().__init__(f"interrupted by {name}" + (f" {where}" if where else ""))

    @property
    def exit_code(self) -> int:
        return 128 + self.signum


def _note(signum, frame):
    if _state["pending"]:                    # a second signal: stop now
        os._exit(128 + signum)
    _state["pending"] = signum


def install():
    """Note SIGINT/SIGTERM instead of acting on them (call in the main thread)."""
    if _state["installed"]:
        return
    for s in _SIGNALS:
        _state["previous"][s] = signal.signal(s, _note)
    _state["installed"], _state["pending"] = True, 0


def uninstall():
    """The handlers as they were before :func:`install`; a pending signal is forgotten."""
    if not _state["installed"]:
        return
    for s, h in _state["previous"].items():
        signal.signal(s, h)
    _state.update(installed=False, pending=0, previous={})


def pending() -> int:
    """The signal noted on this process (0: none)."""
    return _state["pending"]


def active() -> bool:
    """True while :func:`install` is in force (the collective checks are then made)."""
    return _state["installed"]


def check(comm=None, where: str = ""):
    """Raise :class:`Interrupted` on every rank of ``comm`` when any rank has noted a signal
    (collective on ``comm`` while installed; nothing at all otherwise)."""
    if not _state["installed"]:
        return
    sig = _state["pending"]
    if comm is not None and comm.size > 1:
        from mpi4py import MPI
        sig = comm.allreduce(sig, op=MPI.MAX)
    if sig:
        raise Interrupted(sig, where)
