"""Input files and output paths, validated before any work is done.

Every file a command reads is first checked to be an existing regular file
(:func:`check_input_file`): a FIFO would block the read and ``/dev/zero`` never ends, so
neither is opened.  Every command that writes (``report --out DIR``, ``lqr --plot DIR``,
``sweep --out FILE``, ``compare-solvers --plot PNG``) checks its path first, so that a
mistake costs nothing and is one line naming the option: an empty name, a missing parent
folder, a file where a folder is expected (or the reverse), a folder or file that cannot be
written (a file is created and removed in the folder first: permission bits alone pass
``/proc`` or a read-only mount).
"""

from __future__ import annotations

import os
import stat
from pathlib import Path

from imsc_opt.errors import InputError

#: what a path that is not a regular file is, by its ``st_mode`` test
_FILE_KINDS = ((stat.S_ISFIFO, "a FIFO (named pipe)"), (stat.S_ISCHR, "a character device"),
               (stat.S_ISBLK, "a block device"), (stat.S_ISSOCK, "a socket"))


def check_input_file(path, noun: str) -> Path:
    """Check that ``path`` is an existing regular file, without opening it; return it.

    Parameters
    ----------
    path : str or Path
    noun : str
        What the file should be, without article (``"Nastran .op2 file"``).

    Raises
    ------
    InputError
        Naming the path: missing, a folder, or a FIFO, device or socket (reading one
        blocks or never ends).
    """
    p = Path(path)
    try:
        mode = p.stat().st_mode
    except FileNotFoundError:
        raise InputError(str(p), f"an existing {noun}", "no such file") from None
    except OSError as exc:
        raise InputError(str(p), f"a readable {noun}", exc.strerror or str(exc)) from None
    if stat.S_ISDIR(mode):
        raise InputError(str(p), f"a {noun}", "a directory")
    if not stat.S_ISREG(mode):
        kind = next((k for test, k in _FILE_KINDS if test(mode)), "not a regular file")
        raise InputError(str(p), f"a {noun} (a regular file)", kind)
    return p


def _writable_dir(d: Path, label: str, path) -> None:
    if not d.exists():
        raise InputError(label, f"a path in an existing folder ({d} does not exist)", str(path))
    if not d.is_dir():
        raise InputError(label, f"a path in a folder ({d} is a file, not a folder)", str(path))
    if not os.access(d, os.W_OK | os.X_OK):
        raise InputError(label, f"a path in a writable folder ({d} is not writable)",
                         str(path))
    _probe(d, label, path)


def _probe(d: Path, label: str, path) -> None:
    """Create and remove a file in ``d``: permission bits do not tell (as root every
    folder passes ``os.access``, yet nothing can be created under ``/proc``; a read-only
    mount or a full disk neither), so the folder is tried before any work."""
    import tempfile

    try:
        fd, name = tempfile.mkstemp(prefix=".imsc-opt-probe-", dir=d)
    except OSError as exc:
        raise InputError(label, f"a path in a folder where files can be created ({d}: "
                         f"{exc.strerror or exc})", str(path)) from None
    os.close(fd)
    os.unlink(name)


def check_output_file(path, label: str, suffixes: tuple[str, ...] | None = None) -> Path:
    """Check that ``path`` can be written as a file; return it as a Path.

    An existing file is overwritten (the user named it); a folder, a missing or read-only
    parent folder, an empty name or (with ``suffixes``) a wrong extension is refused.
    """
    if path is None or not str(path).strip():
        raise InputError(label, "a file name", "" if path is None else str(path))
    p = Path(path)
    if suffixes is not None and p.suffix.lower() not in suffixes:
        raise InputError(label, f"a file name ending in {' or '.join(suffixes)}", str(path))
    if p.is_dir():
        raise InputError(label, "a file name, not a folder", str(path))
    _writable_dir(p.parent, label, path)
    if p.exists() and not os.access(p, os.W_OK):
        raise InputError(label, "a writable file (this one is read-only)", str(path))
    return p


def check_output_dir(path, label: str) -> Path:
    """Check that ``path`` is, or can be created as, a writable folder; return it.

    The folder itself may be missing (it is created on writing), its parent may not.
    """
    if path is None or not str(path).strip():
        raise InputError(label, "a folder name", "" if path is None else str(path))
    p = Path(path)
    if p.exists():
        if not p.is_dir():
            raise InputError(label, "a folder (this is a file)", str(path))
        if not os.access(p, os.W_OK | os.X_OK):
            raise InputError(label, "a writable folder", str(path))
        _probe(p, label, path)
        return p
    _writable_dir(p.parent, label, path)
    return p


def output_error(label: str, path, exc: OSError) -> InputError:
    """An OSError met while writing ``path`` as one InputError naming ``label``."""
    return InputError(label, "a writable path", f"{path}: {exc.strerror or exc}")
