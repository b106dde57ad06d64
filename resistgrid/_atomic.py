"""Files written whole or not at all: write a temporary file beside the
target, flush and fsync it, then rename it over the target."""

from __future__ import annotations

import contextlib
import os
import secrets
from pathlib import Path

import numpy as np

__all__ = ["atomic_write", "save_npy"]

#: How a temporary file is opened: created here and now, never through a link.
_TMP_FLAGS = os.O_RDWR | os.O_CREAT | os.O_EXCL | getattr(os, "O_NOFOLLOW", 0) | getattr(
    os, "O_BINARY", 0)

#: Tries at a fresh random name before giving up (as tempfile.mkstemp does).
_TMP_TRIES = 100


def _create(path, flags) -> int:
    """``open``'s opener: create the temporary file here and now (never through a link)."""
    return os.open(path, _TMP_FLAGS, 0o600)


@contextlib.contextmanager
def atomic_write(
    path, mode: str = "w", *, encoding: str | None = "utf-8", newline: str | None = None
):
    """Open a temporary file next to ``path``; on success rename it to ``path``.

    If the block raises (or the process dies) the old ``path`` is untouched
    and the temporary file is removed (or, after a kill, left only under a
    hidden ``.name.*.tmp`` name).  The temporary file's name is chosen before
    it is created, so a Ctrl-C at any moment, even while it is being
    created, cannot leave it behind.

    Examples
    --------
    >>> import tempfile, os
    >>> d = tempfile.mkdtemp()
    >>> with atomic_write(os.path.join(d, "a.txt")) as fh:
    ...     _ = fh.write("hello")
    >>> with open(os.path.join(d, "a.txt")) as fh:
    ...     fh.read()
    'hello'
    """
    path = Path(path)
    parent = path.parent if str(path.parent) else Path(".")
    binary = "b" in mode
    tmp = None
    try:
        text = {} if binary else {"encoding": encoding, "newline": newline}
        for _ in range(_TMP_TRIES):
            tmp = parent / f".{path.name}.{secrets.token_hex(6)}.tmp"
            try:
                # one call creates the file and the object that owns its descriptor:
                # a Ctrl-C can no longer land between os.open and os.fdopen, where
                # the bare descriptor was never closed (the ``with`` below closes it)
                fh = open(tmp, mode, opener=_create, **text)  # noqa: SIM115
                break
            except FileExistsError:  # another file's name: not ours to remove
                tmp = None
        else:
            raise FileExistsError(f"no free temporary file name beside {path}")
        with fh:
            yield fh
            fh.flush()
            os.fsync(fh.fileno())
        os.chmod(tmp, 0o644)
        os.replace(tmp, path)
    except BaseException:
        if tmp is not None:
            with contextlib.suppress(OSError):
                os.unlink(tmp)
        raise


class _WriteOnly:
    """A file's ``write`` and nothing else.  numpy writes an array to a real
    file with ``ndarray.tofile``, which turns a signal arriving as it starts
    (a Ctrl-C) into ``TypeError: expected str, bytes or os.PathLike object``;
    to any other writer it hands the data in chunks, so a Ctrl-C stays a
    KeyboardInterrupt."""

    __slots__ = ("write",)

    def __init__(self, fh):
        self.write = fh.write


def save_npy(path, array) -> None:
    """Save ``array`` as ``.npy`` atomically (no pickles)."""
    with atomic_write(path, "wb") as fh:
        np.save(_WriteOnly(fh), np.asarray(array), allow_pickle=False)
