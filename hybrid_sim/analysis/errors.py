"""Errors of the analysis package."""

from __future__ import annotations

import functools
import struct
from pathlib import Path


class AnalysisError(Exception):
    """A bag cannot be read or analysed; the message (one line) names the file and what is wrong."""


# What decoding a damaged file can raise from deep inside numpy, struct, mcap or mcap_ros2: a corrupt
# bag must surface as one AnalysisError naming the file, never as a traceback.
DECODE_ERRORS: tuple[type[BaseException], ...] = (ValueError, KeyError, IndexError, AttributeError, TypeError,
                                                  UnicodeDecodeError, MemoryError, OverflowError, EOFError, struct.error)


def output_folder(path, what: str):
    """``path`` as a Path, created with its parents; AnalysisError naming ``what`` if it cannot be."""
    out = Path(path)
    try:
        out.mkdir(parents=True, exist_ok=True)
    except OSError as exc:
        raise AnalysisError(f"{out}: cannot create the {what} folder ({exc.strerror})") from None
    return out


def reraise_corrupt(func):
    """Decorate a reader taking the bag path first: turn a decoding failure into AnalysisError."""
    @functools.wraps(func)
    def wrapper(path, *args, **kwargs):
        try:
            return func(path, *args, **kwargs)
        except AnalysisError:
            raise
        except DECODE_ERRORS as exc:
            detail = str(exc).splitlines()[0][:200] if str(exc) else ""
            raise AnalysisError(
                f"{path}: corrupt or undecodable data ({type(exc).__name__}{': ' + detail if detail else ''})"
            ) from None

    return wrapper
