/* The start-up lead: the C twin of controller/lead.py (lead.h), function for function and in the same order of
   operations; Python's min and max are pyfloat.c's. No FMI call here. */
#include <math.h>

#include "model.h"
#include "trajectories.h"
#include "kinematic.h"
#include "lead.h"
#include "pyfloat.h"

double lead_merge_time(double lead)
{
    return py_max(3.0 * lead, LEAD_MERGE);
}

int faces_against(double thd, double theta)
{
    return fabs(wrap_angle(thd - theta)) > 0.5 * PI;
}

int passed(double xd, double yd, double thd, double x, double y)
{
    return (xd - x) * cos(thd) + (yd - y) * sin(thd) >= 0.0;
}

double start_lead(const Trajectory *tr, double t, double x, double y, double theta, double lead_max,
                  Problem *problem)
{
    Reference ref;
    long k = 1;
    if (!(lead_max > 0.0) || (tr->kind == KIND_CSV && t + lead_merge_time(lead_max) > tr->t_end))
        return 0.0;
    trajectory_sample(tr, t, 0, 0.0, &ref, problem);
    if (problem->status != MODEL_OK || !faces_against(ref.thd, theta) || passed(ref.xd, ref.yd, ref.thd, x, y))
        return 0.0;
    while ((double)k * LEAD_STEP < lead_max) {
        trajectory_sample(tr, t + (double)k * LEAD_STEP, 0, 0.0, &ref, problem);
        if (problem->status != MODEL_OK)
            return 0.0;
        if (passed(ref.xd, ref.yd, ref.thd, x, y))
            break;
        k++;
    }
    return py_min((double)k * LEAD_STEP, lead_max);
}

void read_ahead(const Trajectory *tr, double t, double since_start, double lead, int has_heading, double heading,
                Reference *ref, Problem *problem)
{
    double merge = lead_merge_time(lead), r, ahead, rate, curvature, pace;
    if (!(since_start < merge)) {
        trajectory_sample(tr, t, has_heading, heading, ref, problem);
        return;
    }
    r = 1.0 - since_start / merge;
    ahead = lead * r * r * r;
    rate = -3.0 * lead * r * r / merge;
    curvature = 6.0 * lead * r / (merge * merge);
    trajectory_sample(tr, t + ahead, has_heading, heading, ref, problem);
    pace = 1.0 + rate;
    ref->vd_dot = ref->vd_dot * pace * pace + ref->vd * curvature;
    ref->wd_dot = ref->wd_dot * pace * pace + ref->wd * curvature;
    ref->vd *= pace;
    ref->wd *= pace;
}
