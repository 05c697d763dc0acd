"""The one exception type users see.

Every error caused by bad input (an unknown config choice, a malformed demonstration file,
weights outside their bounds, a QP the solver cannot solve) is raised as a `BenchError` whose
message is a single line naming the file or key and what was expected. The CLI prints that
line and exits with status 2, without a traceback.
"""

from collections.abc import Sequence


class BenchError(Exception):
    """Bad input or an unrecoverable condition, described in one line."""


def asks_for_help(argv: Sequence[str], usage: str | None) -> bool:
    """True, after printing `usage` (a command module's docstring) to stdout, when `argv`
    holds ``--help`` or ``-h``: every command answers these before it reads anything else."""
    if "--help" not in argv and "-h" not in argv:
        return False
    print((usage or "").strip())
    return True
