"""Writing files atomically: one writer for the model file, BVH files, manifests and sidecars.

``write_atomic`` writes the bytes to a new file ``.{name}.{random}.tmp`` in the target's own
folder (so the rename never crosses a file system), fsyncs it and renames it over the target
with :func:`os.replace`: a reader sees the old file or the new one, never a part of one. On
any failure (including ``KeyboardInterrupt``) the temporary file is removed and the old
target is left as it was.

Permissions are those of a plain ``open(path, "w")``: ``0o666 & ~umask``. The temporary file
is created with ``os.open(..., O_CREAT | O_EXCL, 0o666)``, so the kernel applies the
process's umask (and a folder's default ACL, if any) itself. The umask is never read: the
only portable way to read it, ``os.umask(0)`` then ``os.umask(old)``, briefly sets a
process-wide umask of 0 under which another thread's file would be created world-writable;
``tempfile.mkstemp`` is not used either, as it always creates mode 0600. A replaced file
does not keep its old mode.
"""

from __future__ import annotations

import os
import secrets
from pathlib import Path

_FLAGS = (os.O_WRONLY | os.O_CREAT | os.O_EXCL | getattr(os, "O_CLOEXEC", 0)
          | getattr(os, "O_BINARY", 0))
_ATTEMPTS = 100


def temp_name(path: Path) -> Path:
    """A fresh temporary name for ``path``: ``.{name}.{12 hex digits}.tmp`` beside it."""
    return path.with_name(f".{path.name}.{secrets.token_hex(6)}.tmp")


def _create_temp(path: Path) -> tuple[int, Path]:
    for _ in range(_ATTEMPTS):
        tmp = temp_name(path)
        try:
            return os.open(tmp, _FLAGS, 0o666), tmp
        except FileExistsError:
            continue
    raise FileExistsError(f"{path}: no free temporary name after {_ATTEMPTS} attempts")


def write_atomic(path: str | Path, data: bytes | str, *, encoding: str = "utf-8",
                 make_parents: bool = True, fsync: bool = True) -> Path:
    """Write ``data`` to ``path`` atomically, with mode ``0o666 & ~umask``.

    Parameters
    ----------
    path
        Target file; an existing file is replaced.
    data
        The file's content: bytes as they are, or text encoded with ``encoding`` (no newline
        translation: a newline is written as one byte on every platform).
    encoding
        Text encoding of a ``str`` ``data``.
    make_parents
        Create the target's missing parent folders first.
    fsync
        Flush the temporary file to the disk before the rename, so that after a power loss
        the target holds the old or the new bytes. False only for files that are cheap to
        make again (a generated data set: it halves ``hamp synth``'s time); the rename is
        atomic either way.

    Returns
    -------
    Path
        The target path.
    """
    path = Path(path)
    payload = data.encode(encoding) if isinstance(data, str) else bytes(data)
    if make_parents:
        path.parent.mkdir(parents=True, exist_ok=True)
    fd, tmp = _create_temp(path)
    try:
        with os.fdopen(fd, "wb") as handle:
            handle.write(payload)
            handle.flush()
            if fsync:
                os.fsync(handle.fileno())
        os.replace(tmp, path)
    except BaseException:
        tmp.unlink(missing_ok=True)
        raise
    return path
