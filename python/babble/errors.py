"""What a call to babbled can end in, besides an answer."""


class BabbleError(Exception):
    """Base of every babble error; ``reason`` is the daemon's (or our) text."""

    def __init__(self, reason):
        super().__init__(reason)
        self.reason = reason


class Rejected(BabbleError):
    """The daemon refused the input (NaN, wrong dimension, outside the
    workspace or the joint limits, unknown branch, …); ``reason`` says why.
    Nothing was changed."""


class Unavailable(BabbleError):
    """Not available in the daemon's configuration (e.g. the OARBF is not
    enabled), or not now."""


class Busy(Unavailable):
    """The daemon's query load is beyond capacity: try again."""


class NoDaemon(BabbleError):
    """No babbled answers on the prefix, or its services cannot be opened."""


class Timeout(BabbleError):
    """The daemon did not answer in time (it may be busy or stalled)."""
