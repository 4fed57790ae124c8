/* Reference trajectories: the C twin of controller/trajectories.py (the equations are at the top of
   that module), function for function, for the models that generate a reference (WMRController,
   WMRReference). Needs model.h first: from_parameters reads the FMU's generated Parameters. */
#ifndef TRAJECTORIES_H
#define TRAJECTORIES_H

#include <stddef.h>
#include <stdio.h>

/* a model function's refusal: the status and its reason, written to why[n] */
typedef struct {
    ModelStatus status;
    char *why;
    size_t n;
} Problem;

#define REFUSE(problem, code, ...) \
    (snprintf((problem)->why, (problem)->n, __VA_ARGS__), (problem)->status = (code))

/* one sample: (x_d, y_d, theta_d, v_d, w_d, v_d', w_d') */
typedef struct {
    double xd, yd, thd, vd, wd, vd_dot, wd_dot;
} Reference;

#define NOT_SET_SPEED -1.0 /* trajectories.NOT_SET_SPEED: the start value of desired.v, no reference */

/* KIND_INPUT: no trajectory, the controller reads the reference from its inputs */
typedef enum { KIND_CIRCLE, KIND_FIGURE_EIGHT, KIND_LINE, KIND_CSV, KIND_INPUT } TrajectoryKind;

#define STOPPED_SPEED 0.01 /* m/s: slower than this the reference stands still (its heading is held) */
#define END_TOLERANCE 1e-3 /* of the sample period: how far past its last sample a CSV path reads as that sample */

/* a part of a sampled trajectory: at rest at a stop, or moving along a fit */
typedef struct {
    double t_from, t_to;
    int at_rest;
    double x, y;          /* at rest: the stop point */
    double heading, turn; /* the heading held; at rest it turns by turn from it over the stop */
    double t0, h;         /* moving: the fit's pieces (bspline.h) */
    size_t intervals;
    double *px, *py;
    int leaves, arrives;  /* moving: its speed reaches STOPPED_SPEED first at t_leaves, heading leaving, */
    double t_leaves, leaving, t_arrives, arriving; /* last at t_arrives, heading arriving */
} Part;

typedef struct {
    TrajectoryKind kind;
    double x0, y0, radius, rate, phase; /* Circle, FigureEight */
    double dx, dy;                      /* Line */
    double t_start, t_end;              /* Sampled */
    size_t n_parts;
    Part *parts;                        /* Sampled: in time order */
} Trajectory;

/* trajectories.from_parameters: the trajectory of the trajectory.* parameters (MODEL_ERROR in problem
   on a refusal; free_trajectory releases it either way) */
void from_parameters(Trajectory *tr, const Parameters *p, Problem *problem);
/* Trajectory.sample(t, heading) at t (MODEL_DISCARD in problem where the reference is undefined);
   has_heading, heading: the previous theta_d, which a reference slower than STOPPED_SPEED keeps
   (Python's heading is not None) */
void trajectory_sample(const Trajectory *tr, double t, int has_heading, double heading, Reference *ref,
                       Problem *problem);
/* trajectories.sample_time: the time to read tr at for a sample at t after one at t_prev (has_prev, Python's
   t_prev is not None): a sample less than END_TOLERANCE of its sample period past the last sample of a CSV
   path reads that sample (a host's communication points carry rounding) */
double sample_time(const Trajectory *tr, double t, int has_prev, double t_prev);
void free_trajectory(Trajectory *tr);

#endif
