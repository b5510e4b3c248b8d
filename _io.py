"""Atomic file output: write to a temporary file in the same folder, then rename.

An interrupted or failing run never leaves a half-written file under the final name: the
temporary file is removed on any error, and ``os.replace`` is atomic on POSIX and Windows.
"""

from __future__ import annotations

import json
import os
import tempfile
from collections.abc import Iterator
from contextlib import contextmanager
from pathlib import Path
from typing import Any, Union

from teleresync.errors import InputError

PathLike = Union[str, os.PathLike]


def _folder(path: Path, field: str) -> Path:
    folder = path.parent if str(path.parent) else Path(".")
    if not folder.is_dir():
        raise InputError(f"{field}: folder {str(folder)!r} does not exist (for {str(path)!r})")
    return folder


def check_output_file(path: PathLike, *, field: str = "output") -> Path:
    """Check that ``path`` can be written as a file: its folder exists and it is not a folder.

    Call it before slow work so that a bad output path fails at once, not after the run.

    Raises:
        InputError: naming ``field``, the path and what is allowed.
    """
    path = Path(path)
    _folder(path, field)
    if path.is_dir():
        raise InputError(f"{field}: {str(path)!r} is a folder; allowed: a file name in an existing folder")
    return path


def check_output_folder(path: PathLike, *, field: str = "output") -> Path:
    """Check that ``path`` is an existing folder or can be created (it is not a file)."""
    path = Path(path)
    if path.exists() and not path.is_dir():
        raise InputError(f"{field}: {str(path)!r} exists and is not a folder; allowed: a folder (created if missing)")
    return path


@contextmanager
def atomic_path(path: PathLike, *, field: str = "output", suffix: str = ".tmp") -> Iterator[Path]:
    """Yield a temporary path next to ``path``; on success rename it to ``path``, else delete it.

    Args:
        path: the final file name. Its folder must exist and it must not be a folder
            (``InputError`` naming ``field`` otherwise).
        field: the option or argument name used in the error message.
        suffix: suffix of the temporary file (some writers, e.g. matplotlib, pick the format by it).
    """
    path = check_output_file(path, field=field)
    folder = _folder(path, field)
    try:
        fd, tmp = tempfile.mkstemp(prefix=f".{path.name}.", suffix=suffix, dir=folder)
    except OSError as exc:
        raise InputError(f"{field}: cannot write in folder {str(folder)!r}: {exc.strerror or exc}") from exc
    os.close(fd)
    try:
        yield Path(tmp)
        umask = os.umask(0)
        os.umask(umask)
        os.chmod(tmp, 0o666 & ~umask)  # mkstemp makes 0600 files; give the usual permissions
        try:
            os.replace(tmp, path)
        except OSError as exc:
            raise InputError(f"{field}: cannot write {str(path)!r}: {exc.strerror or exc}") from exc
    except BaseException:
        if os.path.exists(tmp):
            os.unlink(tmp)
        raise


def write_text_atomic(path: PathLike, text: str, *, field: str = "output") -> Path:
    """Write ``text`` (UTF-8) to ``path`` atomically; return the path."""
    with atomic_path(path, field=field) as tmp:
        tmp.write_text(text, encoding="utf-8")
    return Path(path)


def write_json_atomic(path: PathLike, data: Any, *, field: str = "output", indent: int | None = 1) -> Path:
    """Write ``data`` as JSON to ``path`` atomically; return the path."""
    return write_text_atomic(path, json.dumps(data, indent=indent), field=field)


def read_json(path: PathLike, what: str) -> Any:
    """Read and parse a JSON file; ``what`` names it in errors (e.g. "path file").

    Raises:
        InputError: the file cannot be read, or is not valid JSON (with the line).
    """
    p = Path(path)
    try:
        text = p.read_text(encoding="utf-8")
    except OSError as exc:
        raise InputError(f"{what}: cannot read {str(p)!r}: {exc.strerror or exc}") from exc
    try:
        return json.loads(text)
    except json.JSONDecodeError as exc:
        raise InputError(f"{p}: not valid JSON ({exc.msg} at line {exc.lineno})") from exc
