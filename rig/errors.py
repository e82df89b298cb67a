"""Exceptions the CLI turns into one line on stderr and an exit code."""


class BadInput(Exception):
    """The user's input is wrong (a file, a port, an argument): exit code 2."""

    exit_code = 2


class Failure(Exception):
    """The job could not be done although the input was fine: exit code 1."""

    exit_code = 1
