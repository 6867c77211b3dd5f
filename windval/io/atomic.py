"""Output files written atomically, with the permissions a plain ``open()`` gives them.

Every file windval writes goes through :func:`atomic_output` (NetCDF:
:func:`windval.io.netcdf.to_netcdf`; aircraft descriptors:
:func:`windval.config.aircraft.save_aircraft`; simulated DataFlash logs:
:func:`windval.simulate.flight_log.write_dataflash_log`). What a user can rely on:

Atomic
    The data go to a hidden temporary file beside the target (``.<name>.<random>.tmp``),
    are flushed to disk and renamed over the target (:func:`os.replace`): a reader never
    sees a half-written file, and a failed or interrupted write leaves the old file as it
    was. The temporary file is removed on every error and on Ctrl-C; the command line turns
    SIGTERM into an exception too, so that it is removed then as well.
Permissions
    A new file gets ``0o666 & ~umask`` (0644 under the usual umask 022), exactly as
    ``open(path, "w")`` would create it (the kernel applies the umask; it is never read or
    changed here). A replaced file keeps its mode, and its group where the user may set it.
Symbolic links
    A target that is a symbolic link is written *through*: the file it points to is
    replaced and the link stays a link.
Overwriting
    An existing regular file is replaced. A read-only one (no write permission for the
    user) is refused, never replaced; so are a directory, a device or FIFO, and a folder
    that does not exist.
Errors
    Every failure to write (permission, disk full, file-size limit ...) is an
    :class:`~windval.errors.OutputError` naming the path and the cause.

The module uses only the standard library and :mod:`windval.errors`, so every layer of
windval (including :mod:`windval.config`) may write through it.

Examples
--------
>>> import os, tempfile
>>> from windval.io.atomic import atomic_output, write_text
>>> folder = tempfile.mkdtemp()
>>> path = write_text(os.path.join(folder, "notes.txt"), "hello\\n")
>>> with atomic_output(path) as tmp:  # a library that writes to a path of its own
...     with open(tmp, "w") as fh:
...         _ = fh.write("bye\\n")
>>> open(path).read()
'bye\\n'
"""

from __future__ import annotations

import contextlib
import errno
import os
import secrets
import stat
from collections.abc import Iterator
from pathlib import Path

from windval.errors import OutputError

__all__ = ["atomic_output", "check_output", "write_bytes", "write_text"]

#: Free space below which a write failure without an OS error code is blamed on a full disk.
_NEARLY_FULL_BYTES = 1 << 20


def _may_write(path: Path, st: os.stat_result) -> bool:
    """Whether the user may write ``path`` (for root: whether any write bit is set)."""
    if hasattr(os, "geteuid") and os.geteuid() == 0:
        return bool(st.st_mode & 0o222)  # root may write anything; honour a read-only mode
    return os.access(path, os.W_OK)


def check_output(target: str | os.PathLike[str]) -> Path:
    """Check that ``target`` may be written; return the file that will be replaced.

    Call it before long work, so that a bad ``-o`` fails before anything is read.

    Parameters
    ----------
    target : path-like
        The output path as given (it may be a symbolic link).

    Returns
    -------
    pathlib.Path
        The file that will be written: ``target`` with symbolic links resolved.

    Raises
    ------
    OutputError
        When ``target`` is a directory or not a regular file, is read-only, or its folder
        does not exist or cannot be written.
    """
    given = Path(os.fspath(target))
    real = Path(os.path.realpath(given))
    link = f" (the symbolic link points to {real})" if given.is_symlink() else ""
    if real.is_dir():
        raise OutputError(f"is a directory{link}; give a file name", path=given)
    folder = real.parent
    if not folder.is_dir():
        raise OutputError(f"cannot write: folder {str(folder)!r} does not exist{link}", given)
    try:
        st = os.stat(real)
    except FileNotFoundError:
        st = None
    except OSError as exc:
        raise OutputError(f"cannot write: {exc.strerror or exc}{link}", path=given) from None
    if st is not None:
        if not stat.S_ISREG(st.st_mode):
            raise OutputError(f"is not a regular file{link}; refusing to replace it", given)
        if not _may_write(real, st):
            raise OutputError(
                f"is read-only{link}; refusing to replace it (make it writable, remove it or "
                "choose another output)",
                path=given,
            )
    if not os.access(folder, os.W_OK | os.X_OK):
        raise OutputError(f"cannot write: folder {str(folder)!r} is not writable{link}", given)
    return real


def _create_temporary(final: Path, given: Path) -> Path:
    """Create an empty temporary file beside ``final``; the kernel applies the umask."""
    flags = os.O_WRONLY | os.O_CREAT | os.O_EXCL | getattr(os, "O_BINARY", 0)
    for _ in range(64):
        tmp = final.parent / f".{final.name}.{secrets.token_hex(4)}.tmp"
        try:
            fd = os.open(tmp, flags, 0o666)
        except FileExistsError:
            continue
        except OSError as exc:
            raise OutputError(f"cannot write: {exc.strerror or exc}", path=given) from None
        os.close(fd)
        return tmp
    raise OutputError("cannot create a temporary file beside it", path=given)  # pragma: no cover


#: The largest single write a writing library is assumed to make (an HDF5 chunk of a few
#: MiB): a file that fails within this of the file-size limit failed at the limit.
_LARGEST_WRITE_BYTES = 8 * 2**20


def _cause(exc: BaseException, tmp: Path) -> str:
    """The cause of a write failure, also when a library hides the OS error code."""
    if isinstance(exc, OSError) and exc.errno is not None:
        cause = exc.strerror or os.strerror(exc.errno)
        if exc.errno == errno.EFBIG:
            cause += " (file-size limit reached: see 'ulimit -f')"
        return cause
    library = f"{type(exc).__name__}: {exc}"
    try:
        size = os.stat(tmp).st_size
        fs = os.statvfs(tmp.parent)
    except (OSError, AttributeError):
        return library
    with contextlib.suppress(ImportError, OSError, ValueError):
        import resource  # POSIX only

        soft, _hard = resource.getrlimit(resource.RLIMIT_FSIZE)
        # The write that failed was refused whole, so the file stops short of the limit
        # by up to one write of the library (measured: 65090 bytes under a 65536 limit).
        if soft != resource.RLIM_INFINITY and size >= soft - _LARGEST_WRITE_BYTES:
            return (
                f"File too large: the file-size limit of {soft} bytes was reached "
                f"(see 'ulimit -f'; the writer reported {library})"
            )
    if fs.f_bavail * fs.f_frsize < _NEARLY_FULL_BYTES:
        return f"No space left on device (the writer reported {library})"
    return library


@contextlib.contextmanager
def atomic_output(
    target: str | os.PathLike[str],
    *,
    library_errors: tuple[type[BaseException], ...] = (),
) -> Iterator[Path]:
    """Give a temporary path to write; on success, move it over ``target`` atomically.

    Parameters
    ----------
    target : path-like
        The output file (see the module documentation for links, modes and overwriting).
    library_errors : tuple of exception types
        Exceptions by which the writing library reports a failed write without an OS error
        code (e.g. ``RuntimeError`` of the NetCDF library); they become
        :class:`~windval.errors.OutputError` with the cause found from the file system.

    Yields
    ------
    pathlib.Path
        An empty file in the target's folder, to be written (or overwritten) by path.

    Raises
    ------
    OutputError
        When the target may not be written, or writing fails (path and cause named).
    """
    given = Path(os.fspath(target))
    final = check_output(given)
    try:
        old = os.stat(final)
    except FileNotFoundError:
        old = None
    tmp = _create_temporary(final, given)
    try:
        mode = stat.S_IMODE(old.st_mode) if old else stat.S_IMODE(os.stat(tmp).st_mode)
        yield tmp
        with open(tmp, "rb+") as fh:
            os.fsync(fh.fileno())
        os.chmod(tmp, mode)  # the writer may have recreated the file
        if old is not None and hasattr(os, "chown"):
            owner = old.st_uid if os.geteuid() == 0 else -1
            with contextlib.suppress(OSError):  # keep the group where the user may
                os.chown(tmp, owner, old.st_gid)
        os.replace(tmp, final)
    except (OSError, *library_errors) as exc:
        cause = _cause(exc, tmp)
        tmp.unlink(missing_ok=True)
        raise OutputError(f"cannot write: {cause}", path=given) from None
    except BaseException:
        tmp.unlink(missing_ok=True)
        raise


def write_bytes(target: str | os.PathLike[str], data: bytes) -> Path:
    """Write ``data`` to ``target`` atomically (see :func:`atomic_output`).

    Parameters
    ----------
    target : path-like
    data : bytes

    Returns
    -------
    pathlib.Path
        ``target`` as given.
    """
    with atomic_output(target) as tmp, open(tmp, "wb") as fh:
        fh.write(data)
    return Path(os.fspath(target))


def write_text(target: str | os.PathLike[str], text: str, encoding: str = "utf-8") -> Path:
    """Write ``text`` to ``target`` atomically (see :func:`atomic_output`).

    Parameters
    ----------
    target : path-like
    text : str
    encoding : str

    Returns
    -------
    pathlib.Path
        ``target`` as given.
    """
    return write_bytes(target, text.encode(encoding))
