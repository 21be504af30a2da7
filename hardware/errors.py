"""The bridge's exception: every user-caused failure of the hardware bridge raises it."""

from __future__ import annotations

from ompl_social.errors import OmplSocialError

__all__ = ["BridgeError"]


class BridgeError(OmplSocialError):
    """A bad connection string, a lost link, a missing vehicle or malformed pose input.

    The CLI prints the message on one line (``ompl-social: error: <message>``), so the
    message says what was wrong and what would be accepted.
    """
