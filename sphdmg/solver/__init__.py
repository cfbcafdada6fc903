"""The step and the run: state, backend, stages, time-step policy, energy ledger
(docs/architecture.md §2)."""

from .backend import Backend, backend_for
from .run import RestartError, Result, format_profile, format_summary, run
from .simulation import RunError, Simulation

__all__ = ["Backend", "backend_for", "RestartError", "Result", "RunError", "Simulation", "format_profile",
           "format_summary", "run"]
