"""The one error type that the command line turns into a clean message."""


class IsdrefError(ValueError):
    """Bad input: a parameter, a name, a file or a combination that isdref rejects.

    The command line prints ``isdref: error: <message>`` on stderr and exits with
    code 2, without a traceback.
    """
