"""The error type of the command line."""


class CliError(Exception):
    """A user error the CLI reports as one line with exit code 2."""
