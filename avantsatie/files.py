"""Files and folders replaced whole: after a crash, a kill or a full disk, the old one or the new one, never
half."""

from __future__ import annotations

import contextlib
import os
import shutil
import tempfile
from collections.abc import Iterator
from pathlib import Path


def write_atomic(path: Path, text: str, *, durable: bool = True) -> None:
    """Write a temp file beside `path`, fsync it, rename it over `path`, fsync the folder.

    `durable=False` skips the fsyncs (a simulated session has no power cut to survive): still never half.

    A failure (a full disk) removes the temp file and leaves `path` as it was.

    Raises:
        OSError: writing or renaming failed.
    """
    data = text.encode("utf-8")
    tmp = path.with_name(f".{path.name}.{os.getpid()}.tmp")
    fd = os.open(tmp, os.O_WRONLY | os.O_CREAT | os.O_TRUNC | getattr(os, "O_CLOEXEC", 0), 0o644)
    try:
        try:
            view = memoryview(data)
            while view:
                view = view[os.write(fd, view) :]
            if durable:
                os.fsync(fd)
        finally:
            os.close(fd)
        os.replace(tmp, path)
    except BaseException:
        with contextlib.suppress(OSError):
            os.unlink(tmp)
        raise
    if not durable:
        return
    folder = os.open(path.parent, os.O_RDONLY)
    try:
        os.fsync(folder)
    finally:
        os.close(folder)


@contextlib.contextmanager
def folder_replaced(out: Path) -> Iterator[Path]:
    """A fresh folder beside `out` to fill; when the block ends without an error it is swapped in for `out`
    (the earlier `out`, if any, removed after): a reader never sees a half-written folder, and no file of
    an earlier one is left beside the new ones. On an error the fresh folder is removed, `out` kept.

    Raises:
        OSError: `out`'s parent cannot be written.
    """
    out = out.absolute()
    out.parent.mkdir(parents=True, exist_ok=True)
    fresh = Path(tempfile.mkdtemp(dir=out.parent, prefix=f".{out.name}.new."))
    try:
        yield fresh
        os.chmod(fresh, 0o777 & ~_umask())  # mkdtemp's folder is private; the result is an ordinary one
        if out.exists():
            old = Path(tempfile.mkdtemp(dir=out.parent, prefix=f".{out.name}.old."))
            os.replace(out, old / out.name)
            os.replace(fresh, out)
            shutil.rmtree(old)
        else:
            os.replace(fresh, out)
    finally:
        if fresh.exists():
            shutil.rmtree(fresh)


def _umask() -> int:
    mask = os.umask(0)
    os.umask(mask)
    return mask
