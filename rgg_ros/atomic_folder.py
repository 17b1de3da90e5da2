"""Put a finished folder in place of another so that a kill at any moment leaves one of them whole.

POSIX ``rename`` cannot replace a non-empty folder, so "delete the old, rename the new" leaves
nothing if the process dies in between. Linux's ``renameat2(RENAME_EXCHANGE)`` swaps two paths in
one step; where it is missing the old folder is first moved to a hidden ``.<name>.previous``
sibling, and put back if the second rename fails.
"""
from __future__ import annotations

import ctypes
import errno
import os
import shutil
import sys
from pathlib import Path

_AT_FDCWD = -100
_RENAME_EXCHANGE = 2
# errors that mean "this kernel or filesystem cannot exchange", not "the exchange went wrong"
_NO_EXCHANGE = (errno.ENOSYS, errno.EINVAL, errno.EOPNOTSUPP)


def _renameat2():
    if not sys.platform.startswith("linux"):
        return None
    try:
        fn = ctypes.CDLL(None, use_errno=True).renameat2
    except (OSError, AttributeError):  # a libc older than glibc 2.28
        return None
    fn.argtypes = (ctypes.c_int, ctypes.c_char_p, ctypes.c_int, ctypes.c_char_p, ctypes.c_uint)
    return fn


def exchange(a: Path, b: Path) -> bool:
    """Swap two existing paths atomically; False where the system cannot."""
    fn = _renameat2()
    if fn is None:
        return False
    if fn(_AT_FDCWD, os.fsencode(a), _AT_FDCWD, os.fsencode(b), _RENAME_EXCHANGE) == 0:
        return True
    err = ctypes.get_errno()
    if err in _NO_EXCHANGE:
        return False
    raise OSError(err, os.strerror(err), str(a), None, str(b))


def previous_path(out: Path) -> Path:
    return out.with_name(f".{out.name}.previous")


def replace_folder(new: Path, out: Path) -> None:
    """Move the folder ``new`` to ``out``, replacing what is there; ``new`` is gone afterwards."""
    new, out = Path(new), Path(out)
    if not os.path.lexists(out):
        os.replace(new, out)  # a rename onto a free name is atomic
        return
    if exchange(new, out):
        shutil.rmtree(new)  # ``new`` now holds the previous folder
        return
    previous = previous_path(out)
    shutil.rmtree(previous, ignore_errors=True)
    os.replace(out, previous)
    try:
        os.replace(new, out)
    except BaseException:
        os.replace(previous, out)
        raise
    shutil.rmtree(previous)
