"""Files a command reads: regular files of bounded size, UTF-8, or one line saying why not.

Every reader of the project (scenario YAML, ``params_file``, labelled CSV, recorded crowds,
the bridge's replay files) goes through :func:`read_text`, so a path that is a folder, a
FIFO (reading it would wait for a writer forever), a device such as ``/dev/zero`` (endless)
or a file too large to be an input is refused before anything is read, and a file that is
not UTF-8 text is named. The counterpart for outputs is :mod:`ompl_social.outputs`.

Examples
--------
>>> import tempfile, pathlib
>>> d = pathlib.Path(tempfile.mkdtemp())
>>> (d / "a.csv").write_bytes(b"\\xef\\xbb\\xbfframe,x\\n")   # a spreadsheet's byte-order mark
11
>>> read_text(d / "a.csv", ValueError)
'frame,x\\n'
>>> read_text(d, ValueError)
Traceback (most recent call last):
...
ValueError: is a folder, not a file
"""

from __future__ import annotations

import errno
import os
import stat
from collections.abc import Callable
from pathlib import Path

__all__ = ["read_text", "check_regular", "MAX_INPUT_BYTES"]

#: Largest input file read (bytes): 256 MiB, ten times the largest recording of the
#: ETH / UCY / TrajNet++ sets; a scenario file is a few kB.
MAX_INPUT_BYTES = 256 * 2**20

_KIND = ((stat.S_ISFIFO, "a named pipe (FIFO)"), (stat.S_ISCHR, "a character device"),
         (stat.S_ISBLK, "a block device"), (stat.S_ISSOCK, "a socket"))


def _refusal(st: os.stat_result, max_bytes: int) -> str | None:
    """Why a file of status ``st`` is not read (None: it is read)."""
    if stat.S_ISDIR(st.st_mode):
        return "is a folder, not a file"
    if not stat.S_ISREG(st.st_mode):
        kind = next((name for test, name in _KIND if test(st.st_mode)), "not a regular file")
        return f"is {kind}, not a regular file"
    if st.st_size > max_bytes:
        return (f"is {st.st_size / 2**20:.0f} MiB; at most {max_bytes / 2**20:.0f} MiB is "
                "read")
    return None


def check_regular(path: str | os.PathLike[str], fail: Callable[[str], Exception], *,
                  max_bytes: int = MAX_INPUT_BYTES) -> Path:
    """``path`` if it is a regular file of at most ``max_bytes``, else ``fail(reason)``:
    for readers of binary formats (MCAP, tlog) that open the file themselves."""
    p = Path(path)
    try:
        why = _refusal(p.stat(), max_bytes)
    except OSError as exc:
        raise fail(_os_reason(exc)) from None
    if why:
        raise fail(why)
    return p


def _os_reason(exc: OSError) -> str:
    """The refusal phrase of an OSError raised while opening or reading an input."""
    if isinstance(exc, FileNotFoundError):
        return "file not found"
    if isinstance(exc, NotADirectoryError):
        return "file not found (a part of the path is a file, not a folder)"
    if isinstance(exc, IsADirectoryError):
        return "is a folder, not a file"
    if exc.errno == errno.ELOOP:
        return "cannot read (a symbolic link loop)"
    return f"cannot read ({exc.strerror or exc})"


def read_text(path: str | os.PathLike[str], fail: Callable[[str], Exception], *,
              max_bytes: int = MAX_INPUT_BYTES) -> str:
    """The UTF-8 text of the regular file ``path`` (a leading byte-order mark dropped).

    Every refusal raises ``fail(reason)``: ``reason`` is a short phrase without the path
    ("file not found", "is a folder, not a file", "not UTF-8 text (byte 3)", ...), which
    the caller places in its own located message. The file is opened without blocking and
    checked again once open, so a FIFO swapped in after the first check does not hang.
    """
    p = Path(path)
    try:
        why = _refusal(p.stat(), max_bytes)
        if why:
            raise fail(why)
        fd = os.open(p, os.O_RDONLY | getattr(os, "O_NONBLOCK", 0) | getattr(os, "O_CLOEXEC", 0))
        with os.fdopen(fd, "rb") as fh:
            why = _refusal(os.fstat(fh.fileno()), max_bytes)
            if why:
                raise fail(why)
            data = fh.read(max_bytes + 1)
    except OSError as exc:
        raise fail(_os_reason(exc)) from None
    if len(data) > max_bytes:
        raise fail(f"is larger than {max_bytes / 2**20:.0f} MiB, the most that is read")
    try:
        return data.decode("utf-8-sig")
    except UnicodeDecodeError as exc:
        raise fail(f"not UTF-8 text (byte {exc.start})") from None
