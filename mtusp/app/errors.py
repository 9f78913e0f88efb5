"""The application's own error: a problem with the user's input, reported as one line and exit code 2."""


class CliError(Exception):
    """A problem with the user's input, reported as one line and exit code 2."""
