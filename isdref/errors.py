"""The error types that the command line turns into one clean message and an exit code.

* :class:`IsdrefError` -- bad input (a parameter, a name, a file, an option or a
  combination isdref rejects): exit code 2.
* :class:`NumericalError` -- input that is well formed but makes the computation
  meaningless (an unstable step size, an ill-conditioned or singular model, no
  stationary state, a non-finite or implausible result): exit code 3.

The command line prints ``isdref: error: <message>`` on stderr, without a traceback.
Messages name the API's parameters (``free needs at least one parameter``); an error
that names one says which in :attr:`IsdrefError.param`, and the command line puts its
flag in the parameter's place (``--free needs at least one parameter``).
"""


class IsdrefError(ValueError):
    """Bad input: a parameter, a name, a file or a combination that isdref rejects.

    The command line prints ``isdref: error: <message>`` on stderr and exits with
    :attr:`exit_code` (2), without a traceback.

    Parameters
    ----------
    message : str
    param : str or tuple of str, optional
        The API parameters the message names (the first mention of each is what the
        command line replaces by its flag).
    """

    exit_code = 2

    def __init__(self, message: str = "", param: str | tuple | None = None):
        super().__init__(message)
        self.param = param

    def __reduce__(self):                # a worker's error reaches the parent with its param
        return type(self), (str(self), self.param)


class NumericalError(IsdrefError):
    """A computation that would give a meaningless number, with its cause.

    Raised before a run (step size beyond RK4's stability or accuracy bound,
    singular or ill-conditioned matrices) or after it (non-finite values, no
    motion under a nonzero road). The command line exits with code 3.
    """

    exit_code = 3
