"""The error every command-line verb raises for bad input (exit code 2)."""


class UsageError(Exception):
    """Bad input: the message names the input, its value and what is allowed."""
