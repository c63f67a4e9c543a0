"""skidlab's exceptions (raised by the extension module and by the package)."""


class Error(Exception):
    """Base class of skidlab's errors."""


class InputError(Error, ValueError):
    """Bad input: the scenario, the URDF or an option value. The message is the CLI's, naming
    the file, line and column where skidlab knows them (``scenario.toml:12:3``)."""


class SimulationError(Error, RuntimeError):
    """A failure while running (the plant could not be built or advanced, an I/O error)."""


class ControllerError(SimulationError):
    """A Python controller raised, or answered something other than finite torques. The
    message names the sample k and t_k; the controller's own exception is ``__cause__``.

    ``result`` is the run up to the sample before the failure (metrics, report and time
    series complete), or ``None`` if it failed before the first sample.
    """

    def __init__(self, message, result=None):
        super().__init__(message)
        self.result = result
