"""Atomic file writes: a temporary file beside the target, renamed over it when complete."""
from __future__ import annotations

import os
import tempfile
from pathlib import Path
from typing import Callable

from .errors import OutputError


def atomic_write(path: Path, write: Callable[[Path], None]) -> Path:
    """Call write(tmp_path), then rename tmp_path over path. On any failure path is untouched."""
    path = Path(path)
    parent = path.parent if str(path.parent) else Path(".")
    if not parent.is_dir():
        raise OutputError(f"{path}: cannot write: the folder {parent} does not exist")
    if path.is_dir():
        raise OutputError(f"{path}: cannot write: it is a folder")
    try:
        fd, tmp = tempfile.mkstemp(prefix=f".{path.stem}.", suffix=f".tmp{path.suffix}", dir=parent)
    except OSError as e:
        raise OutputError(f"{path}: cannot write into {parent}: {e.strerror}") from None
    os.close(fd)
    tmp_path = Path(tmp)
    try:
        write(tmp_path)
        os.chmod(tmp_path, path.stat().st_mode & 0o777 if path.exists() else _default_mode())
        os.replace(tmp_path, path)
    except OSError as e:
        raise OutputError(f"{path}: cannot write: {e.strerror or e}") from None
    finally:
        if tmp_path.exists():
            tmp_path.unlink()
    return path


def remove_stale_temporaries(path: Path) -> list[Path]:
    """Remove what an atomic write of `path` left when its process was killed (a SIGKILL runs no
    `finally`): the hidden `.STEM.*.tmpSUFFIX` files beside it. For a writer that is about to write
    `path` itself, so no other writer of the same file is running. Returns what it removed."""
    path = Path(path)
    parent = path.parent if str(path.parent) else Path(".")
    import glob
    gone = []
    for tmp in parent.glob(f".{glob.escape(path.stem)}.*.tmp{glob.escape(path.suffix)}"):
        try:
            tmp.unlink()
            gone.append(tmp)
        except OSError:
            pass
    return gone


def _default_mode() -> int:
    umask = os.umask(0)
    os.umask(umask)
    return 0o666 & ~umask


def atomic_write_text(path: Path, text: str) -> Path:
    return atomic_write(path, lambda tmp: tmp.write_text(text, encoding="utf-8"))


def atomic_write_bytes(path: Path, data: bytes) -> Path:
    return atomic_write(path, lambda tmp: tmp.write_bytes(data))
