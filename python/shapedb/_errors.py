"""The exceptions shapedb raises: one class per code of the C++ ``shapedb::Status``.

Every failure of the C++ library arrives as a :class:`Error` subclass whose ``code`` is the
Status code name ("NotFound", "InvalidArgument", ...) and whose ``message`` is the Status
message. Several also derive from the built-in exception a Python caller would expect, so
``except KeyError`` catches an unknown id and ``except ValueError`` a bad argument.
"""

import builtins

__all__ = [
    "Error",
    "NotFoundError",
    "CorruptionError",
    "InvalidArgumentError",
    "IOError",
    "AlreadyExistsError",
    "CancelledError",
    "FailedPreconditionError",
    "NotSupportedError",
    "InternalError",
    "UnauthenticatedError",
]


class Error(Exception):
    """Base class of every error shapedb raises for a non-OK ``shapedb::Status``.

    Attributes:
        code: the Status code name, e.g. "NotFound".
        message: the Status message, without the code.
    """

    #: The Status code name of the class (the base class has none of its own).
    status_code = None

    def __init__(self, message="", code=None):
        super().__init__(message)
        self.message = str(message)
        self.code = code if code is not None else self.status_code

    def __str__(self):
        return self.message

    def __repr__(self):
        return "%s(%r, code=%r)" % (type(self).__name__, self.message, self.code)

    def __reduce__(self):
        return (type(self), (self.message, self.code))


class NotFoundError(Error, KeyError):
    """The thing asked for does not exist (an unknown id or name, a missing database)."""

    status_code = "NotFound"

    # KeyError quotes its argument in str(); keep the plain message.
    __str__ = Error.__str__


class CorruptionError(Error):
    """Stored bytes are damaged or inconsistent.

    Raised by :meth:`shapedb.Database.check` with ``problems`` (a list of str) and
    ``report`` (the :class:`shapedb.CheckReport`) set.
    """

    status_code = "Corruption"


class InvalidArgumentError(Error, ValueError):
    """The caller's input is wrong: a bad mesh file, a bad option, an array of a wrong shape."""

    status_code = "InvalidArgument"


class IOError(Error, builtins.OSError):  # noqa: A001 - the Status code's own name
    """The operating system or RocksDB failed to read or write (an ``OSError`` too)."""

    status_code = "IOError"

    def __init__(self, message="", code=None):
        Error.__init__(self, message, code)

    __str__ = Error.__str__


class AlreadyExistsError(Error):
    """A unique name or path is taken (a mesh name, a database opened with error_if_exists)."""

    status_code = "AlreadyExists"


class CancelledError(Error):
    """A progress callback returned False (or raised), so the call stopped after whole units."""

    status_code = "Cancelled"


class FailedPreconditionError(Error, RuntimeError):
    """The database is not in a state that allows the operation: a query before the first
    build, a database locked by another writer, a closed database."""

    status_code = "FailedPrecondition"


class NotSupportedError(Error):
    """The operation is not supported here, e.g. a write on a database opened read_only."""

    status_code = "NotSupported"


class InternalError(Error, RuntimeError):
    """A bug in shapedb."""

    status_code = "Internal"


class UnauthenticatedError(Error, PermissionError):
    """A server refused a write for a missing or wrong token."""

    status_code = "Unauthenticated"


#: Status code name to exception class; registered with the compiled module.
BY_CODE = {
    cls.status_code: cls
    for cls in (
        NotFoundError,
        CorruptionError,
        InvalidArgumentError,
        IOError,
        AlreadyExistsError,
        CancelledError,
        FailedPreconditionError,
        NotSupportedError,
        InternalError,
        UnauthenticatedError,
    )
}
