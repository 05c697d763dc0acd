"""The one exception type users see.

Every error caused by bad input (an unknown config choice, a malformed demonstration file,
weights outside their bounds, a QP the solver cannot solve) is raised as a `BenchError` whose
message is a single line naming the file or key and what was expected. The CLI prints that
line and exits with status 2, without a traceback.
"""

import os
import sys
from collections.abc import Sequence


class BenchError(Exception):
    """Bad input or an unrecoverable condition, described in one line."""


def asks_for_help(argv: Sequence[str], usage: str | None) -> bool:
    """True, after printing `usage` (a command module's docstring) to stdout, when `argv`
    holds ``--help`` or ``-h``: every command answers these before it reads anything else."""
    if "--help" not in argv and "-h" not in argv:
        return False
    print_text((usage or "").strip())
    return True


def print_text(text: str) -> None:
    """Print `text` to stdout; a reader that stops early (``--help | head -3``) ends the
    output quietly instead of with a BrokenPipeError."""
    try:
        print(text, flush=True)
    except BrokenPipeError:
        # stdout is gone: point it at /dev/null, or Python's final flush raises the same error again
        os.dup2(os.open(os.devnull, os.O_WRONLY), sys.stdout.fileno())
