"""What a run can fail with: each error names the component, the variable or the file.

:class:`RunError` is any run that stopped early; :class:`FmuError` an FMU call that failed
(or an FMU file refused before t = 0); :class:`TerminationRequested` an FMI 3.0 FMU that asked to
end the simulation; :class:`WiringError` a system that cannot be simulated
as wired; :class:`SspError` an SSP file that cannot be read safely.
"""

STATUS = ("ok", "warning", "discard", "error", "fatal", "pending")


def with_log(text, messages):
    """``text`` followed by what the FMU logged last."""
    return text + (("; it logged:\n  " + "\n  ".join(messages)) if messages else "; it logged nothing")


class RunError(RuntimeError):
    """A run that stopped early; ``time`` is the communication point where it failed."""

    def __init__(self, message, time):
        super().__init__(message)
        self.time = time


class WiringError(ValueError):
    """A system that cannot be simulated as wired; raised before t = 0."""


class SspError(ValueError):
    """An SSP file that cannot be read safely or does not describe a system."""


class FmuError(RunError):
    """An FMU call that failed during a run.

    Attributes
    ----------
    component : str
        Name of the component whose call failed.
    time : float
        Communication point at which it failed (s).
    messages : list of str
        What the instance logged last.
    """

    def __init__(self, component, function, status, time, messages, detail=None):
        if detail is not None:
            text = f"FMU {component!r} at t = {time:.6g} s: {detail}"
        else:
            label = "no instance" if status is None else STATUS[status] if 0 <= status < len(STATUS) else "illegal status"
            text = f"FMU {component!r}: {function} returned {label} at t = {time:.6g} s"
        super().__init__(with_log(text, messages), time)
        self.component, self.messages = component, list(messages)


class TerminationRequested(RunError):
    """An FMI 3.0 FMU set ``terminateSimulation`` in its step from ``time``: the run ended there.

    The rows up to ``time`` were passed on; the master then called ``fmi3Terminate`` on every instance,
    as the standard asks. ``component`` and ``messages`` are those of the FMU that asked.
    """

    def __init__(self, component, time, messages):
        text = (f"FMU {component!r} asked to end the simulation in its step from t = {time:.6g} s (fmi3DoStep set "
                f"terminateSimulation): the run ends there, the rows up to t = {time:.6g} s are kept")
        super().__init__(with_log(text, messages), time)
        self.component, self.messages = component, list(messages)
