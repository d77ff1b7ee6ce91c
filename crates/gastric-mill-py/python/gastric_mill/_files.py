"""Files the package writes for the user: whole or not at all, with the
user's permissions (docs/guarantees.md)."""

from __future__ import annotations

import os
import tempfile
from pathlib import Path
from typing import Callable


def umask() -> int:
    """The process's umask (read by setting it, then setting it back)."""
    mask = os.umask(0o022)
    os.umask(mask)
    return mask


def write_whole(path: Path, write: Callable[[str], None], suffix: str = "") -> Path:
    """Writes `path` by `write(temporary path)`, then renames it over `path`:
    an error leaves `path` as it was and no temporary file behind. The file
    gets the permissions any file the user writes gets (0666 less the
    umask), not mkstemp's 0600."""
    path = Path(path)
    fd, tmp = tempfile.mkstemp(prefix=f".{path.name}.tmp-", suffix=suffix, dir=path.parent or ".")
    os.close(fd)
    try:
        write(tmp)
        os.chmod(tmp, 0o666 & ~umask())
        os.replace(tmp, path)
    except BaseException:
        if os.path.exists(tmp):
            os.remove(tmp)
        raise
    return path
