"""The one error type a user can cause.

Every message says what was wrong and how to fix it; the CLI prints it on one line and
exits non-zero without a traceback.
"""


class AutosearchError(Exception):
    """A problem with the user's input (file, option, data), not a bug in the toolkit."""
