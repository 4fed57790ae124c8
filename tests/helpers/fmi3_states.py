"""The FMI 3.0 co-simulation state machine, written from the standard, independently of the FMUs.

FMI 3.0.2, section 2.3 (common states: the super state "FMU State Settable", Instantiated,
Initialization Mode, the super state Initialized, Terminated) and 4.2 (Step Mode). For an FMU
instantiated with ``eventModeUsed = fmi3False`` (these FMUs have ``hasEventMode = false``), no
structural parameters, no intermediate update and no clocks, the reachable states are
Instantiated, Initialization Mode, Step Mode and Terminated; a call that returns fmi3Error also
leads to Terminated ("error" below: the same allowed calls, reached another way). The table says
where each call is allowed by the standard; :data:`NOT_PROVIDED` lists the calls these FMUs do not
implement (their capability flags say so), which return fmi3Error with a reason where allowed.
"""

INSTANTIATED, INITIALIZATION, STEP_MODE, TERMINATED, ERROR_STATE = (
    "instantiated", "initializationMode", "stepMode", "terminated", "error")
REACHABLE = (INSTANTIATED, INITIALIZATION, STEP_MODE, TERMINATED, ERROR_STATE)

_ALL = frozenset(REACHABLE)  # the super state FMU State Settable
_TERMINATED = frozenset((TERMINATED, ERROR_STATE))
_INITIALIZED = frozenset((STEP_MODE,))  # Event Mode, Intermediate Update and Reconfiguration Mode: unreachable
_NOWHERE = frozenset()

ALLOWED_IN = {
    "fmi3SetDebugLogging": _ALL,
    "fmi3Reset": _ALL,
    **{name: _ALL for name in ("fmi3GetFMUState", "fmi3SetFMUState", "fmi3FreeFMUState", "fmi3SerializedFMUStateSize",
                               "fmi3SerializeFMUState", "fmi3DeserializeFMUState")},
    "fmi3EnterInitializationMode": frozenset((INSTANTIATED,)),
    "fmi3ExitInitializationMode": frozenset((INITIALIZATION,)),
    "fmi3Terminate": _INITIALIZED,
    # getters: in Instantiated the start values (3.0.2), then everywhere (after an error for debugging)
    **{f"fmi3Get{kind}": _ALL for kind in ("Float64", "Int32", "Boolean", "String")},
    # setters: start values, initial values, inputs (and tunable parameters) in Step Mode; not in Terminated
    **{f"fmi3Set{kind}": frozenset((INSTANTIATED, INITIALIZATION, STEP_MODE))
       for kind in ("Float64", "Int32", "Boolean", "String")},
    "fmi3GetDirectionalDerivative": frozenset((INITIALIZATION,)) | _INITIALIZED | _TERMINATED,
    "fmi3GetAdjointDerivative": frozenset((INITIALIZATION,)) | _INITIALIZED | _TERMINATED,
    "fmi3GetOutputDerivatives": _INITIALIZED | _TERMINATED,
    "fmi3DoStep": frozenset((STEP_MODE,)),
    # Event Mode only (never entered with eventModeUsed = false), configuration only with
    # structural parameters, model-exchange functions never in co-simulation
    "fmi3EnterEventMode": _NOWHERE,
    "fmi3EnterStepMode": _NOWHERE,
    "fmi3UpdateDiscreteStates": _NOWHERE,
    "fmi3EnterConfigurationMode": _NOWHERE,
    "fmi3ExitConfigurationMode": _NOWHERE,
    "fmi3EnterContinuousTimeMode": _NOWHERE,
    "fmi3GetContinuousStateDerivatives": _NOWHERE,
    "fmi3GetNumberOfContinuousStates": _NOWHERE,
    "fmi3GetClock": _ALL,  # no clocks here: see NOT_PROVIDED
}
NOT_PROVIDED = ("fmi3GetDirectionalDerivative", "fmi3GetAdjointDerivative", "fmi3GetOutputDerivatives", "fmi3GetClock")
NEXT_STATE = {"fmi3EnterInitializationMode": INITIALIZATION, "fmi3ExitInitializationMode": STEP_MODE,
              "fmi3Terminate": TERMINATED, "fmi3Reset": INSTANTIATED}
