"""Shared command-line plumbing: one-line errors, never a traceback."""

from __future__ import annotations

import argparse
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


def positive_int(text: str) -> int:
    """argparse type: an integer >= 1."""
    try:
        v = int(text)
    except ValueError:
        raise argparse.ArgumentTypeError(f'{text!r} is not an integer') from None
    if v < 1:
        raise argparse.ArgumentTypeError(f'{v} must be >= 1')
    return v
