"""The single error type of the fuzzy package."""


class FuzzySystemError(ValueError):
    """
    A fuzzy system (file or in-memory description) is invalid.

    The message is one line: ``<source>: <key path>: <what is allowed>``, so that a log line
    or a ROS parameter rejection shows the whole reason.
    """
