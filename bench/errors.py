"""The one exception type that turns into a clean one-line CLI error."""


class UserError(Exception):
    """Bad input from the user: printed as ``error: <message>`` with exit status 2.

    The message must name what is wrong and how to fix it, on one line.
    """

    exit_status = 2


class CommandFailed(Exception):
    """A command that could not finish for a reason outside the user's input (e.g. a worker
    killed from outside): printed as ``error: <message>`` with exit status 1."""

    exit_status = 1


class BenchWarning(UserWarning):
    """Something the user should know that does not stop the command (e.g. a budget
    that ends before learning starts); ``bench`` prints it as one ``warning:`` line."""
