"""Atomic file output: every file gbmpc writes goes through here.

A write goes to a temporary file in the target's directory, is flushed and ``fsync``-ed and
then ``os.replace``-d onto the target, so a reader (or a later run) sees either the old file or
the complete new one, never a half-written file.  An existing target that is not a regular
file (a directory, ``/dev/null``, a FIFO, a device node) is refused before anything is
written.  On any failure, including ``KeyboardInterrupt``, the temporary file is removed and
the old target is left untouched.
"""

from __future__ import annotations

import contextlib
import hashlib
import os
import stat
import tempfile
import tomllib
from collections.abc import Iterator
from pathlib import Path

from gbmpc.validation import InputError

__all__ = [
    "check_target",
    "atomic_path",
    "atomic_write_bytes",
    "atomic_write_text",
    "sha256_file",
    "read_toml",
    "cache_file_ok",
    "record_cache_digest",
    "MAX_CONFIG_BYTES",
]

#: Largest config file read [bytes].
MAX_CONFIG_BYTES = 1 << 20


def check_target(path, what: str = "output") -> Path:
    """Refuse an output path that exists and is not a regular file, or whose folder is not one.

    Raises
    ------
    InputError
        Naming the path.
    """
    path = Path(path)
    try:
        st = os.stat(path)
    except FileNotFoundError:
        st = None
    except OSError as exc:
        raise InputError(f"cannot write {what}: {exc.strerror}", None, path) from exc
    if st is not None and not stat.S_ISREG(st.st_mode):
        kind = "a directory" if stat.S_ISDIR(st.st_mode) else "not a regular file"
        raise InputError(f"{what} path is {kind} (allowed: a regular file path)", None, path)
    parent = path.parent
    if parent.exists() and not parent.is_dir():
        raise InputError(f"{parent} is not a directory", None, path)
    return path


@contextlib.contextmanager
def atomic_path(path, what: str = "output") -> Iterator[Path]:
    """Yield a temporary path next to ``path`` (same suffix); on success it replaces ``path``.

    For writers that take a file name (``savefig``, animation writers): write to the yielded
    path; when the block exits normally the file is fsync-ed and renamed onto ``path``.
    """
    path = check_target(path, what)
    path.parent.mkdir(parents=True, exist_ok=True)
    fd, tmp = tempfile.mkstemp(
        prefix=f".{path.name}.", suffix=".tmp" + path.suffix, dir=path.parent
    )
    os.close(fd)
    tmp = Path(tmp)
    try:  # mkstemp makes 0600: give the file the mode a plain open() would (or the old one's)
        mode = os.stat(path).st_mode & 0o7777 if path.exists() else 0o666 & ~_umask()
        os.chmod(tmp, mode)
    except OSError:
        pass
    try:
        yield tmp
        with open(tmp, "rb+") as fh:
            fh.flush()
            os.fsync(fh.fileno())
        check_target(path, what)  # the target may have changed kind meanwhile
        os.replace(tmp, path)
        _fsync_dir(path.parent)
    except BaseException:
        with contextlib.suppress(OSError):
            tmp.unlink()
        raise


def atomic_write_bytes(path, data: bytes, what: str = "output") -> Path:
    """Write ``data`` to ``path`` atomically (see module docstring). Returns the path."""
    with atomic_path(path, what) as tmp:
        with open(tmp, "wb") as fh:
            fh.write(data)
            fh.flush()
            os.fsync(fh.fileno())
    return Path(path)


def atomic_write_text(path, text: str, what: str = "output") -> Path:
    """Write ``text`` (UTF-8) to ``path`` atomically. Returns the path."""
    return atomic_write_bytes(path, text.encode("utf-8"), what)


def sha256_file(path) -> str:
    """SHA-256 (hex) of a file's bytes."""
    h = hashlib.sha256()
    with open(path, "rb") as fh:
        for chunk in iter(lambda: fh.read(1 << 20), b""):
            h.update(chunk)
    return h.hexdigest()


def _umask() -> int:
    old = os.umask(0o022)
    os.umask(old)
    return old


def _fsync_dir(d: Path) -> None:
    with contextlib.suppress(OSError):
        fd = os.open(d, os.O_RDONLY)
        try:
            os.fsync(fd)
        finally:
            os.close(fd)


def read_toml(path, what: str = "config") -> dict:
    """Read a TOML file; a missing file, a directory, bad UTF-8 or bad TOML names the file."""
    p = Path(path)
    try:
        if p.is_dir():
            raise InputError(f"is a directory (allowed: a {what} TOML file)", None, p)
        size = p.stat().st_size
        if size > MAX_CONFIG_BYTES:
            raise InputError(f"{size} bytes (allowed: <= {MAX_CONFIG_BYTES} bytes)", None, p)
        data = p.read_bytes()
    except InputError:
        raise
    except OSError as exc:
        raise InputError(f"cannot read {what}: {exc.strerror or exc}", None, p) from exc
    try:
        return tomllib.loads(data.decode("utf-8"))
    except UnicodeDecodeError as exc:
        raise InputError("not UTF-8 text", None, p) from exc
    except tomllib.TOMLDecodeError as exc:
        raise InputError(f"malformed TOML: {exc}", None, p) from exc


def _digest_path(path: Path) -> Path:
    return path.with_name(path.name + ".sha256")


def record_cache_digest(path) -> Path:
    """Write ``<path>.sha256`` (atomically) holding the SHA-256 of the cache file ``path``."""
    path = Path(path)
    return atomic_write_text(_digest_path(path), sha256_file(path) + "\n", what="cache digest")


def cache_file_ok(path) -> bool:
    """True if the cache file ``path`` may be used: a regular file, owned by this user, not
    writable by others, whose SHA-256 matches the ``<path>.sha256`` recorded when it was
    written.  A missing, tampered or foreign file gives False (the caller rebuilds it)."""
    path = Path(path)
    try:
        st = os.lstat(path)
        if not stat.S_ISREG(st.st_mode) or st.st_mode & stat.S_IWOTH:
            return False
        if hasattr(os, "getuid") and st.st_uid != os.getuid():
            return False
        want = _digest_path(path).read_text(encoding="ascii").strip()
        return sha256_file(path) == want
    except (OSError, UnicodeDecodeError):
        return False
