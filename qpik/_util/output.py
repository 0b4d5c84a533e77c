"""Checks of output paths, made before a run so that a long run is not lost at the end."""

from __future__ import annotations

import os
from collections.abc import Sequence
from pathlib import Path

from ..exceptions import InvalidOutput


def check_output(path: str | os.PathLike[str], suffixes: Sequence[str], what: str) -> Path:
    """Return ``path`` as a Path after checking its ending and that its folder can be written.

    Args:
        path: The file to be written.
        suffixes: Accepted endings, lower case with the dot (".gif").
        what: What the file holds, for the message ("video", "plot").

    Raises:
        InvalidOutput: if the ending is not one of ``suffixes``, or the folder does not exist
            or is not writable.
    """
    checked = Path(path)
    if checked.suffix.lower() not in suffixes:
        raise InvalidOutput(
            f"cannot write a {what} as {str(checked)!r}: the file name must end in "
            f"{' or '.join(suffixes)}"
        )
    folder = checked.parent
    if not folder.is_dir():
        raise InvalidOutput(
            f"cannot write {str(checked)!r}: the folder {str(folder)!r} does not exist"
        )
    if not os.access(folder, os.W_OK | os.X_OK):
        raise InvalidOutput(
            f"cannot write {str(checked)!r}: the folder {str(folder)!r} is not writable"
        )
    if checked.is_dir():
        raise InvalidOutput(f"cannot write {str(checked)!r}: it is a folder")
    return checked
