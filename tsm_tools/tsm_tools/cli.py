"""Shared command-line plumbing: one-line errors, never a traceback."""

from __future__ import annotations

import os
import sys
from typing import Callable, NoReturn


class CliError(Exception):
    """An error to report to the user in one line."""


def fail(prog: str, message: str, code: int = 2) -> NoReturn:
    print(f'{prog}: error: {message}', file=sys.stderr)
    raise SystemExit(code)


def run(prog: str, body: Callable[[], int], *errors: type[BaseException]) -> int:
    """Run ``body``; turn expected errors and Ctrl+C into one-line messages."""
    try:
        return body()
    except (CliError, *errors) as exc:
        fail(prog, str(exc))
    except KeyboardInterrupt:
        fail(prog, 'interrupted', 130)
    except BrokenPipeError:
        # The reader went away (`| head`): stop writing, no traceback (Python's signal docs).
        os.dup2(os.open(os.devnull, os.O_WRONLY), sys.stdout.fileno())
        return 1
