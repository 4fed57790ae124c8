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

typedef struct {
    TrajectoryKind kind;
    double x0, y0, radius, rate, phase; /* Circle, FigureEight */
    double dx, dy;                      /* Line */
    double t_start, t_end, t0, h;       /* Sampled */
    size_t intervals;
    double *x, *y;                      /* Sampled: the fit's pieces (bspline.h) */
} Trajectory;

/* trajectories.from_parameters: the trajectory of the trajectory.* parameters (MODEL_ERROR in problem
   on a refusal; free_trajectory releases it either way) */
void from_parameters(Trajectory *tr, const Parameters *p, Problem *problem);
/* Trajectory.sample at t (MODEL_DISCARD in problem where the reference is undefined) */
void trajectory_sample(const Trajectory *tr, double t, Reference *ref, Problem *problem);
void free_trajectory(Trajectory *tr);

#endif
