"""HDF5 files with a format version: one way to open them for every dataset kind."""

from __future__ import annotations

from pathlib import Path

__all__ = ["open_versioned"]


def open_versioned(path: str | Path, expected_format: str, kind: str, rebuild: str):
    """Open an HDF5 file for reading and check its ``format`` attribute.

    Parameters
    ----------
    path : path
    expected_format : str
        The format string this code reads (e.g. ``aerotact.force-dataset/1``).
    kind : str
        What the file should be, for messages (e.g. ``"force dataset"``).
    rebuild : str
        The command that makes a file of the right format, named in the error.

    Returns
    -------
    h5py.File, open for reading (use it as a context manager).

    Raises
    ------
    ValueError
        Missing file, not HDF5, or another format version; the message names the path.
    """
    import h5py

    p = Path(path)
    if not p.is_file():
        raise ValueError(f"{kind} {str(p)!r} does not exist (expected an HDF5 file)")
    try:
        f = h5py.File(p, "r")
    except OSError as exc:
        raise ValueError(f"{str(p)!r} is not an HDF5 file ({exc})") from None
    fmt = f.attrs.get("format", "")
    if fmt != expected_format:
        f.close()
        raise ValueError(
            f"{str(p)!r} has {kind} format {fmt!r}; this aerotact reads {expected_format!r} "
            f"(regenerate it with `{rebuild}`)"
        )
    return f
