"""HandtrackError and the status check every wrapper uses."""

from . import _ffi


class HandtrackError(Exception):
    """A libhandtrack call returned a non-zero ht_status.

    ``status`` is the code (e.g. -1), ``name`` its symbol
    ("HT_ERR_INVALID_ARG") and ``message`` the detail: the tracker's
    ht_tracker_last_error() text or the err buffer of a free function.
    """

    def __init__(self, status, message, function=None):
        self.status = int(status)
        self.name = status_name(status)
        self.message = message or status_string(status)
        self.function = function
        # the library's own text often starts with the function's name already
        prefix = "%s: " % function if function else ""
        body = self.message[len(prefix):] if prefix and self.message.startswith(prefix) else \
            self.message
        super().__init__("%s%s: %s" % (prefix, self.name, body))


class InvalidArgumentError(HandtrackError, ValueError):
    """HT_ERR_INVALID_ARG: also a ValueError."""


class NoHandError(HandtrackError):
    """HT_ERR_NO_HAND: segmentation kept no pixel; the pose is unchanged."""


_CLASSES = {_ffi.HT_ERR_INVALID_ARG: InvalidArgumentError, _ffi.HT_ERR_NO_HAND: NoHandError}


def status_name(status):
    """"HT_ERR_INVALID_ARG" for -1; the library's table, never None."""
    return _ffi.text(_ffi.lib.ht_status_name(int(status)))


def status_string(status):
    """"invalid argument" for -1."""
    return _ffi.text(_ffi.lib.ht_status_string(int(status)))


def error(status, message, function=None):
    return _CLASSES.get(int(status), HandtrackError)(status, message, function)


def check(status, err=None, function=None):
    """Raises for a non-zero status; err is the call's err buffer (or a str)."""
    if status == _ffi.HT_OK:
        return
    if err is None:
        msg = ""
    elif isinstance(err, str):
        msg = err
    else:
        msg = _ffi.text(err.value)
    raise error(status, msg, function)
