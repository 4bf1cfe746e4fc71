"""Writing a file so that nobody ever sees a part of it: a temporary file beside the target, synced
and renamed over it (`write_atomic`). A failed or killed write leaves the old file byte-identical;
the temporaries killed writes leave behind are removed by the next write of the same name.
"""

from __future__ import annotations

import hashlib
import os
import re
import stat
import tempfile
from pathlib import Path

from hem_cli.errors import InputError

def write_atomic(path: str | Path, data: str | bytes) -> None:
    """Write `data` (text, as UTF-8, or bytes) to `path` so that nobody ever sees a part of it.

    A regular file, new or existing, is written to a temporary file in its folder (`temp_prefix`),
    synced and renamed over it: a failure or a kill at any moment leaves the old file
    byte-identical (or no file), and the temporaries that killed writes of the same name left
    behind are removed (`sweep_temporaries`). A symbolic link is followed (the file it names is
    replaced, or made, the link stays); a loop of links is refused (ELOOP). A character device
    (/dev/null, a terminal) is written directly: it cannot be replaced and holds nothing to lose.
    A directory and every other special file are refused: a named pipe (FIFO), whose open would
    wait for a reader, a block device, a socket. Every OSError is raised again with `path` as its
    filename, so that the error message names the file the user gave (cli.common.HemGroup).
    """
    payload = data.encode("utf-8") if isinstance(data, str) else data
    try:
        target, st = output_target(path)
        if st is not None and not stat.S_ISREG(st.st_mode):
            _write_device(target, payload)
            return
        folder, name = os.path.split(target)
        fd, tmp = tempfile.mkstemp(dir=folder or ".", prefix=temp_prefix(name, _name_max(folder)), suffix=".tmp")
        try:
            with os.fdopen(fd, "wb") as fh:
                _lock(fh.fileno())  # held while the temporary is ours (sweep_temporaries)
                fh.write(payload)
                fh.flush()
                os.fsync(fh.fileno())
                os.chmod(tmp, st.st_mode & 0o777 if st is not None else 0o644)
                os.replace(tmp, target)
        except BaseException:
            try:
                os.unlink(tmp)
            except FileNotFoundError:
                pass
            raise
        sweep_temporaries(target)
    except OSError as exc:
        raise OSError(exc.errno, exc.strerror, str(path)) from exc


def output_target(path: str | Path) -> tuple[str, os.stat_result | None]:
    """Where a write of `path` goes (write_atomic): the file to write, replace or make (a symbolic
    link followed) and its os.stat (None for a new file). An OSError for a directory (EISDIR), a
    loop of links (ELOOP), a special file other than a character device (EINVAL); an InputError
    when the folder the file goes in (a dangling link's, not the link's) does not exist."""
    import errno

    path = str(path)
    try:
        st = os.stat(path)
    except FileNotFoundError:
        st = None
    if st is not None and stat.S_ISDIR(st.st_mode):
        raise IsADirectoryError(errno.EISDIR, "is a directory, not a file", path)
    if st is not None and not stat.S_ISREG(st.st_mode):
        if not stat.S_ISCHR(st.st_mode):
            raise OSError(errno.EINVAL, f"is {_special_kind(st.st_mode)}, not a regular file", path)
        return path, st  # written by its name (a link to /dev/null stays a link)
    target = os.path.realpath(path) if os.path.islink(path) else path
    folder = os.path.dirname(target) or "."
    if not os.path.isdir(folder):
        link = f" ({path} is a link to {os.readlink(path)})" if target != path else ""
        raise InputError(f"folder {folder} does not exist{link}", where=path, hint=f"create it first: mkdir -p {folder}")
    return target, st


def _write_device(path: str, payload: bytes) -> None:
    with open(path, "wb") as fh:
        fh.write(payload)


def _special_kind(mode: int) -> str:
    if stat.S_ISFIFO(mode):
        return "a named pipe (FIFO)"
    return "a block device" if stat.S_ISBLK(mode) else "a socket" if stat.S_ISSOCK(mode) else "a special file"


TEMP_RANDOM = r"[a-z0-9_]{8}"  # what tempfile.mkstemp puts between prefix and suffix


def temp_prefix(name: str, name_max: int = 255) -> str:
    """The prefix of write_atomic's temporaries for the file `name`: `.NAME.`, so that they are
    hidden and say whose they are; a name too long for that (the whole temporary name must fit in
    `name_max` bytes, a file system's limit) keeps its first bytes and a digest of the whole,
    `.NAM~0123abcd.`."""
    prefix = f".{name}."
    if len(os.fsencode(prefix)) + 8 + len(".tmp") <= name_max:
        return prefix
    raw = os.fsencode(name)
    tag = "~" + hashlib.sha256(raw).hexdigest()[:8] + "."
    room = name_max - len(".") - len(tag) - 8 - len(".tmp")
    return f".{os.fsdecode(raw[:room].decode('utf-8', 'ignore').encode())}{tag}"


def sweep_temporaries(target: str | Path) -> list[str]:
    """Remove the temporaries of write_atomic for `target` that no writer holds any longer (left by
    a write that was killed: a writer holds a lock on its temporary while it writes, which the
    system releases when the process ends); the names removed. Only names of hem's own pattern for
    this file (`temp_prefix`, then mkstemp's 8 characters, then .tmp) are looked at."""
    folder, name = os.path.split(str(target))
    pattern = re.compile(re.escape(temp_prefix(name, _name_max(folder))) + TEMP_RANDOM + r"\.tmp")
    removed = []
    try:
        entries = [e for e in os.scandir(folder or ".") if pattern.fullmatch(e.name)]
    except OSError:
        return removed
    for entry in entries:
        try:
            fd = os.open(entry.path, os.O_RDONLY | os.O_NOFOLLOW | os.O_NONBLOCK)
        except OSError:
            continue
        try:
            if stat.S_ISREG(os.fstat(fd).st_mode) and _lock(fd, wait=False):
                os.unlink(entry.path)
                removed.append(entry.name)
        except OSError:
            pass
        finally:
            os.close(fd)
    return removed


def _name_max(folder: str) -> int:
    try:
        return os.pathconf(folder or ".", "PC_NAME_MAX")
    except (OSError, ValueError):
        return 255


def _lock(fd: int, wait: bool = True) -> bool:
    """An exclusive advisory lock on the open file `fd` (flock); False if another holds it."""
    try:
        import fcntl
    except ImportError:  # no flock here: nothing is swept
        return False
    try:
        fcntl.flock(fd, fcntl.LOCK_EX | (0 if wait else fcntl.LOCK_NB))
    except BlockingIOError:
        return False
    return True
