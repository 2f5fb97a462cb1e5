"""The one error the take format raises."""


class TakeError(ValueError):
    """A file that is not a take puppet can read, or a take that cannot be written;
    str() is one line: the file, the line number when there is one, and what is wrong."""
