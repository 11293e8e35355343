"""The one exception type that the command line turns into a clear message."""


class StickleError(Exception):
    """A user-facing error: bad input, a missing device, a failed build.

    The message names what is wrong and where; the CLI prints it as one line
    (or a block, for build logs) and exits with status 2, never a traceback.
    """
