"""The command line's exit codes, its error type and its failed-outcome report.

Exit codes of ``toas``:

``0`` (:data:`EXIT_OK`)
    The command did what it was asked.
``1`` (:data:`EXIT_FAILED`)
    It ran, and its outcome is a failure: a plan the planner refused, a
    goal that did not succeed. The report is printed as on success (one
    JSON object with ``--json``) and each reason is a line on stderr
    (:class:`Failed`).
``2`` (:data:`EXIT_USAGE`)
    It could not run: a usage error or bad input (:class:`CliError`,
    ``ValueError``), one line on stderr.
``130``
    Ctrl-C.
"""

import argparse
from collections.abc import Mapping
from dataclasses import dataclass
from typing import Any

#: What each sub-command module's ``register(subparsers)`` receives.
Subparsers = argparse._SubParsersAction

EXIT_OK = 0
EXIT_FAILED = 1
EXIT_USAGE = 2


class CliError(Exception):
    """A user error the CLI reports as one line with exit code 2."""


@dataclass(frozen=True)
class Failed:
    """A handler's report whose outcome is a failure: exit code 1.

    Attributes
    ----------
    report : mapping
        Printed as any report (stdout): a script reading ``--json`` gets its
        figures whatever the outcome.
    reasons : tuple of str
        Why, each one line ``toas COMMAND: failed: REASON`` on stderr (at
        least one: a failure without a reason says nothing).
    """

    report: Mapping[str, Any]
    reasons: tuple[str, ...]

    def __post_init__(self) -> None:
        """Check that there is a reason (ValueError otherwise)."""
        if not self.reasons or not all(isinstance(r, str) and r for r in self.reasons):
            raise ValueError(f"reasons must be one or more non-empty strings, "
                             f"got {self.reasons!r}")
