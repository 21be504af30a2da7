"""Exception hierarchy and exit statuses. Every error a user can cause derives from
:class:`OmplSocialError`.

The CLI prints an error's message on one line: a :class:`TaskFailed` (the command ran, its
task failed) with exit status 1, every other :class:`OmplSocialError` (bad input) with exit
status 2; anything else is a bug. :class:`ExitStatus` is the table of every status a
command returns (README.md, "Exit status").
"""

from __future__ import annotations

from enum import IntEnum

__all__ = ["ExitStatus", "OmplSocialError", "TaskFailed", "ScenarioError", "PlanningError",
           "DataError"]


class ExitStatus(IntEnum):
    """The exit status of every ``ompl-social`` command."""

    #: The command did what was asked.
    DONE = 0
    #: The command ran but its task failed (no path; a cruise that failed; a bridge run
    #: stopped by a fault or an e-stop).
    FAILED = 1
    #: Bad input or usage: one line names the file or option and what is accepted; nothing
    #: was written.
    BAD_INPUT = 2
    #: ``bridge``: the run stopped but the heartbeat never confirmed HOLD.
    HOLD_UNCONFIRMED = 3
    #: Interrupted by Ctrl-C (SIGINT).
    INTERRUPTED = 130
    #: ``bridge``: stopped by SIGTERM.
    TERMINATED = 143


class OmplSocialError(Exception):
    """Base class of every error caused by the user's input or environment."""


class TaskFailed(OmplSocialError):
    """The input was good and the command ran, but its task failed (exit status 1): e.g.
    ``plan`` found no path to the goal."""


class ScenarioError(OmplSocialError, ValueError):
    """A scenario file (or value) is malformed.

    Parameters
    ----------
    message : str
        What is wrong and what would be accepted.
    source : str, optional
        File name (or scenario name) the error was found in.
    field : str, optional
        Dotted path of the offending field, e.g. ``people[3].heading``.
    line : int, optional
        1-based line in the file, when the YAML parser gives it.
    """

    def __init__(
        self,
        message: str,
        *,
        source: str | None = None,
        field: str | None = None,
        line: int | None = None,
    ) -> None:
        self.detail = message
        self.source = source
        self.field = field
        self.line = line
        where = source or "<scenario>"
        if line is not None:
            where += f":{line}"
        if field:
            where += f": {field}"
        super().__init__(f"{where}: {message}")


class DataError(OmplSocialError, ValueError):
    """A data file (CSV of labelled frames, replay log) is malformed."""


class PlanningError(OmplSocialError):
    """A planning query cannot be answered (unknown planner, unreachable goal, ...)."""
