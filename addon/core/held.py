"""What the sampled and custom kinds keep between frames: bounded caches (the oldest entry goes when
one is full), the version of a file they read, and the names of data held in memory (a Blender
mesh object's geometry, a text block's code) that a node's `file` can hold in place of a path."""
from __future__ import annotations

import hashlib
from pathlib import Path

MEMORY = "memory:"           # a node's file that names data held in memory: memory:LABEL:HASH


class Bounded(dict):
    """A dict of at most `limit` entries: putting one more drops the oldest."""

    def __init__(self, limit: int):
        super().__init__()
        self.limit = int(limit)

    def put(self, key, value):
        if key not in self and len(self) >= self.limit:
            self.pop(next(iter(self)))
        self[key] = value
        return value

    def get_or_make(self, key, make):
        value = self.get(key)
        return value if value is not None else self.put(key, make())


def file_version(path: Path) -> tuple:
    """A file's identity and version: the same path, time and size are the same contents."""
    st = path.stat()
    return (str(path.resolve()), st.st_mtime_ns, st.st_size)


def memory_name(label: str, data: bytes) -> str:
    """The name of data held in memory: `memory:LABEL:HASH`, the hash of the data, so that an edit is
    a new name and the same data the same name."""
    return f"{MEMORY}{label}:{hashlib.sha1(data).hexdigest()[:16]}"


def memory_label(name: str) -> str:
    """The LABEL of a `memory:LABEL:HASH` name (a label may hold colons itself)."""
    return name[len(MEMORY):].rsplit(":", 1)[0]
