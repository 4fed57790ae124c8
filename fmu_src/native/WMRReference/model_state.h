/* WMRReference: what the next step depends on (controller/trajectories.py, Generator.STATE), as plain data. */
#ifndef MODEL_STATE_H
#define MODEL_STATE_H

/* the outputs need no inputs: in initialisation mode they read as the reset values of the parameters set
   (the sample at the start time), so a host that passes values before exitInitializationMode passes these */
#define MODEL_OUTPUTS_IN_INITIALIZATION 1

typedef struct {
    int has_t; /* t is not None */
    double t;
    Outputs out; /* the SIGNALS attributes of Generator: the last sample */
} ModelState;

#endif
