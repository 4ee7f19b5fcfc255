"""The exceptions lifedrive raises.

Every error of the Rust crates arrives as one of these, carrying the Rust message (which names
the file and line, the field, the stage or the index, and what is wrong). Each class is also the
matching built-in exception, so ``except ValueError`` and ``except FileNotFoundError`` work.
"""

__all__ = [
    "LifedriveError",
    "InputError",
    "ParseError",
    "ModelError",
    "MissingFileError",
    "LifedriveIOError",
]


class LifedriveError(Exception):
    """The base of every lifedrive exception."""


class InputError(LifedriveError, ValueError):
    """Bad input: a value, an array's shape, a setting (a ``ValueError``)."""


class ParseError(InputError):
    """A file whose content is wrong; the message names the file, line and field."""


class ModelError(InputError):
    """A model (a Python callback of ``lifedrive.dp``) failed or returned NaN."""


class MissingFileError(LifedriveError, FileNotFoundError):
    """A file that does not exist (a ``FileNotFoundError``)."""


class LifedriveIOError(LifedriveError, OSError):
    """Another operating-system error reading or writing a file (an ``OSError``)."""
