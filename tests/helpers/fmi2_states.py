"""The FMI 2.0 co-simulation calling sequence, and what a runtime returns when it refuses a call.

The table is the standard's (FMI 2.0.4, section 4.2.4, "State Machine of Calling Sequence
from Master to Slave"), written here independently of the FMUs so that the fuzzer
(tests/helpers/fuzz_driver.py) and the state-table test (tests/fmu/test_reliability.py) check the FMUs
against the standard, not against themselves. The per-variable footnotes of the standard's
table (which variables a setter may set in which state) are checked by the fuzzer's model.

A runtime's :class:`StatusPolicy` says which status a refused call comes back with. FMI says
fmi2Error; pythonfmu 0.7.0's wrapper cannot return it (see :data:`PYTHONFMU`), so its FMUs
refuse with the strongest status it can return and behave as after fmi2Error. Native FMUs
(C, real statuses) use :data:`NATIVE`.
"""

from dataclasses import dataclass, field

OK, WARNING, DISCARD, ERROR, FATAL = 0, 1, 2, 3, 4
STATUS_NAMES = ("ok", "warning", "discard", "error", "fatal", "pending")

INSTANTIATED, INITIALIZATION, STEP_COMPLETE, STEP_IN_PROGRESS = (
    "instantiated", "initializationMode", "stepComplete", "stepInProgress")
STEP_FAILED, STEP_CANCELED, TERMINATED, ERROR_STATE = "stepFailed", "stepCanceled", "terminated", "error"
STATES = (INSTANTIATED, INITIALIZATION, STEP_COMPLETE, STEP_IN_PROGRESS, STEP_FAILED, STEP_CANCELED,
          TERMINATED, ERROR_STATE)
# stepInProgress and stepCanceled need asynchronous steps (canRunAsynchronuously), which
# neither runtime offers: the states a synchronous FMU can be in
REACHABLE = (INSTANTIATED, INITIALIZATION, STEP_COMPLETE, STEP_FAILED, TERMINATED, ERROR_STATE)

_ALL = frozenset(STATES)
_ALIVE = _ALL - {STEP_IN_PROGRESS}  # fmi2FreeInstance, fmi2Reset, the FMU-state functions
_READABLE = frozenset((INITIALIZATION, STEP_COMPLETE, STEP_FAILED, STEP_CANCELED, TERMINATED, ERROR_STATE))
_WRITABLE = frozenset((INSTANTIATED, INITIALIZATION, STEP_COMPLETE))
_STATUS = frozenset((STEP_COMPLETE, STEP_IN_PROGRESS, STEP_FAILED, TERMINATED))

ALLOWED_IN = {
    "fmi2SetDebugLogging": _ALL,
    "fmi2SetupExperiment": frozenset((INSTANTIATED,)),
    "fmi2EnterInitializationMode": frozenset((INSTANTIATED,)),
    "fmi2ExitInitializationMode": frozenset((INITIALIZATION,)),
    "fmi2Terminate": frozenset((STEP_COMPLETE, STEP_FAILED)),
    "fmi2Reset": _ALIVE,
    **{f"fmi2Get{kind}": _READABLE for kind in ("Real", "Integer", "Boolean", "String")},
    **{f"fmi2Set{kind}": _WRITABLE for kind in ("Real", "Integer", "Boolean", "String")},
    **{name: _ALIVE for name in ("fmi2GetFMUstate", "fmi2SetFMUstate", "fmi2FreeFMUstate",
                                 "fmi2SerializedFMUstateSize", "fmi2SerializeFMUstate", "fmi2DeSerializeFMUstate")},
    "fmi2GetDirectionalDerivative": _READABLE,
    "fmi2SetRealInputDerivatives": _WRITABLE,
    "fmi2GetRealOutputDerivatives": frozenset((STEP_COMPLETE, STEP_FAILED, STEP_CANCELED, TERMINATED, ERROR_STATE)),
    "fmi2DoStep": frozenset((STEP_COMPLETE,)),
    "fmi2CancelStep": frozenset((STEP_IN_PROGRESS,)),
    **{f"fmi2Get{kind}Status": _STATUS for kind in ("", "Real", "Integer", "Boolean", "String")},
}
# what the instance's life-cycle calls lead to (when allowed and successful)
NEXT_STATE = {"fmi2EnterInitializationMode": INITIALIZATION, "fmi2ExitInitializationMode": STEP_COMPLETE,
              "fmi2Terminate": TERMINATED, "fmi2Reset": INSTANTIATED}


@dataclass(frozen=True)
class StatusPolicy:
    """What a runtime returns; the fuzzer's model predicts statuses through it.

    Attributes
    ----------
    name : str
    error : dict
        call -> the status of a call that fails: refused because FMI forbids it in the current
        state, or because of its arguments (a NaN input, an unknown variable, ...). Calls not
        listed return fmi2Error. Either way the instance is in FMI's ``error`` state after it.
    step_refused : frozenset
        Statuses of a doStep refused in stepComplete for its arguments or by the model; after
        fmi2Discard the instance is in stepFailed, after fmi2Error in error.
    invalid_utf8 : int
        Status of fmi2SetString with a value that is not UTF-8.
    lost_after_invalid_utf8 : bool
        Whether that status ends the instance (fmi2Fatal: no call is allowed afterwards).
    answered_by_runtime : dict
        call -> status for calls the runtime answers itself, the same in every state, without
        asking the FMU's code (so the FMU cannot refuse them); they change no state.
    deserialize_validates : bool
        fmi2DeSerializeFMUstate itself refuses bytes that are not exactly one saved state
        (native: magic, format, size, GUID, every field; trailing bytes too), instead of handing
        back a handle that fmi2SetFMUstate then refuses (pythonfmu: JSON, whitespace tolerated).
    discard_keeps_state : bool
        A discarded step leaves the FMU as before the call, still stepping (FMI 3.0, which has
        no stepFailed: tests/helpers/fmi3_dialect.py), instead of in stepFailed.
    """

    name: str
    error: dict = field(default_factory=dict)
    step_refused: frozenset = frozenset((ERROR, DISCARD))
    invalid_utf8: int = ERROR
    lost_after_invalid_utf8: bool = False
    answered_by_runtime: dict = field(default_factory=dict)
    deserialize_validates: bool = False
    discard_keeps_state: bool = False

    def error_status(self, call):
        return self.error.get(call, ERROR)


# pythonfmu 0.7.0: an exception in a Python callback becomes fmi2Fatal and destroys the
# instance (a later fmi2FreeInstance releases its objects a second time), do_step returning
# False becomes fmi2Discard, and every other callback returns fmi2OK. So the strongest status
# that leaves the instance usable is fmi2Discard for fmi2DoStep and fmi2OK for the rest. The
# wrapper decodes fmi2SetString values as UTF-8 before calling Python; a value that is not
# UTF-8 leaves a pending exception, the call fails as fmi2Fatal before the adapter runs.
_PYTHON_CALLS = ("fmi2SetupExperiment", "fmi2EnterInitializationMode", "fmi2ExitInitializationMode",
                 "fmi2Terminate", "fmi2GetReal", "fmi2GetInteger", "fmi2GetBoolean", "fmi2GetString",
                 "fmi2SetReal", "fmi2SetInteger", "fmi2SetBoolean", "fmi2SetString", "fmi2GetFMUstate",
                 "fmi2SetFMUstate", "fmi2DeSerializeFMUstate")
PYTHONFMU = StatusPolicy(
    name="pythonfmu",
    error={**{call: OK for call in _PYTHON_CALLS}, "fmi2DoStep": DISCARD},
    step_refused=frozenset((DISCARD,)),
    invalid_utf8=FATAL,
    lost_after_invalid_utf8=True,
    answered_by_runtime={
        "fmi2SetDebugLogging": OK, "fmi2CancelStep": ERROR, "fmi2GetStatus": ERROR,
        "fmi2GetRealStatus": OK,  # fmi2LastSuccessfulTime, from the wrapper's own bookkeeping
        "fmi2GetBooleanStatus": OK,  # fmi2Terminated
        "fmi2GetIntegerStatus": DISCARD, "fmi2GetStringStatus": DISCARD,
        "fmi2GetDirectionalDerivative": ERROR, "fmi2SetRealInputDerivatives": ERROR,
        "fmi2GetRealOutputDerivatives": ERROR,
    },
)
NATIVE = StatusPolicy(name="native", deserialize_validates=True)
POLICIES = {policy.name: policy for policy in (PYTHONFMU, NATIVE)}
