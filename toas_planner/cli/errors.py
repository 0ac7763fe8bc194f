"""The error type of the command line, and the type of its sub-command table."""

import argparse

#: What each sub-command module's ``register(subparsers)`` receives.
Subparsers = argparse._SubParsersAction


class CliError(Exception):
    """A user error the CLI reports as one line with exit code 2."""
