"""Reading the files a user gives (consists, catalogues, tracks, records): every problem,
decoding included, is an :class:`~ltdmodel.errors.InputFileError` naming the file; and
the caches' two file operations (:func:`write_atomic`, :func:`evict_least_recent`)."""

import os
import tempfile
from pathlib import Path

from ltdmodel.errors import InputFileError


def read_text(path, what="file", name=None):
    """The UTF-8 text of ``path``.  ``what`` says what the file should be (for the
    messages: "consist file", "CSV record"); ``name`` is how the messages name it
    (default: the path as given).  A binary or otherwise non-UTF-8 file gives the line and
    byte of the first bad byte."""
    path = Path(path)
    name = str(path) if name is None else name
    if not path.is_file():
        raise InputFileError(name, f"no such {what}")
    try:
        data = path.read_bytes()
    except OSError as err:
        raise InputFileError(name, f"cannot be read ({err.strerror})") from None
    try:
        return data.decode("utf-8")
    except UnicodeDecodeError as err:
        line = data[:err.start].count(b"\n") + 1
        raise InputFileError(name, f"not UTF-8 text: byte {data[err.start]:#04x} at offset "
                                   f"{err.start} (a binary file?); a {what} is text",
                             line) from None


def write_atomic(path, data):
    """Write ``data`` (bytes) to ``path`` atomically: a concurrent run reads the old file,
    the new one or none, never a part; readable by all, as the libraries beside it."""
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    fd, tmp = tempfile.mkstemp(dir=path.parent, prefix=path.name + ".", suffix=".tmp")
    try:
        with os.fdopen(fd, "wb") as fh:
            fh.write(data)
        os.chmod(tmp, 0o644)  # mkstemp makes it private
        os.replace(tmp, path)
    finally:
        if os.path.exists(tmp):
            os.remove(tmp)


def evict_least_recent(folder, pattern, keep, suffixes=()):
    """Remove all but the ``keep`` most recently used (modified or touched) files of
    ``folder`` matching ``pattern``, each with its companions of the same name and
    ``suffixes``."""
    used = {}
    for p in Path(folder).glob(pattern):
        try:
            used[p] = p.stat().st_mtime_ns
        except OSError:  # removed meanwhile by another run
            pass
    for old in sorted(used, key=used.get, reverse=True)[keep:]:
        for path in (old, *(old.with_suffix(x) for x in suffixes)):
            path.unlink(missing_ok=True)
