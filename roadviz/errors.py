"""The one exception type a user can cause.

Every message is one line that names the input, the value and what is allowed. The CLI
prints it as ``roadviz: error: <message>`` and exits with status 2, never a traceback.
"""


class InputError(ValueError):
    """Bad user input: a file, a parameter or an argument outside what is allowed."""

    def __init__(self, message: str):
        super().__init__(" ".join(str(message).split()))
