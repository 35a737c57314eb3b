"""LEFTOVER until the merge: orchestrator.sweep.store imports Failure from here (now in
orchestrator.errors). Remove this file at the merge."""

from orchestrator.errors import Failure, RunFailedError

__all__ = ["Failure", "RunFailedError"]
