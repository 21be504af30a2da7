"""Exception hierarchy. Every error a user can cause derives from :class:`OmplSocialError`.

The CLI catches :class:`OmplSocialError` and prints its message on one line with exit
status 2; anything else is a bug.
"""

from __future__ import annotations

__all__ = ["OmplSocialError", "ScenarioError", "PlanningError", "DataError"]


class OmplSocialError(Exception):
    """Base class of every error caused by the user's input or environment."""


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
