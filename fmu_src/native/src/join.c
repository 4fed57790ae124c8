/* A planned start: the C twin of controller/join.py, function for function and in the same order of
   operations (see join.h). No FMI call here. */
#include <math.h>
#include <string.h>

#include "model.h"
#include "trajectories.h"
#include "join.h"

#define PI 3.141592653589793
#define JOIN_DISTANCE 1.0
#define JOIN_STEP 0.25
#define JOIN_TORQUE 0.7
#define JOIN_SPEED 0.9
#define JOIN_TURN_RATE 1.5
#define JOIN_START_TURN 0.3
#define JOIN_STALL 0.3
#define JOIN_TURNS 4
#define JOIN_CHECKS 60
#define JOIN_SHORTEST_DRIVE 0.5
static const double JOIN_ACCELERATIONS[] = {0.2, 0.35, 0.5, 0.7, 1.0, 1.4};
#define N_ACCELERATIONS (sizeof JOIN_ACCELERATIONS / sizeof JOIN_ACCELERATIONS[0])

static void quintic(double p0, double v0, double a0, double p1, double v1, double a1, double h, double c[6])
{
    double d = p1 - (p0 + v0 * h + 0.5 * a0 * h * h);
    double dv = v1 - (v0 + a0 * h);
    double da = a1 - a0;
    double h2 = h * h;
    double h3 = h2 * h;
    c[0] = p0;
    c[1] = v0;
    c[2] = 0.5 * a0;
    c[3] = (10.0 * d - 4.0 * dv * h + 0.5 * da * h2) / h3;
    c[4] = (-15.0 * d + 7.0 * dv * h - da * h2) / (h3 * h);
    c[5] = (6.0 * d - 3.0 * dv * h + 0.5 * da * h2) / (h3 * h2);
}

static void derivatives(const double c[6], double t, double p[4])
{
    p[0] = c[0] + t * (c[1] + t * (c[2] + t * (c[3] + t * (c[4] + t * c[5]))));
    p[1] = c[1] + t * (2.0 * c[2] + t * (3.0 * c[3] + t * (4.0 * c[4] + t * 5.0 * c[5])));
    p[2] = 2.0 * c[2] + t * (6.0 * c[3] + t * (12.0 * c[4] + t * 20.0 * c[5]));
    p[3] = 6.0 * c[3] + t * (24.0 * c[4] + t * 60.0 * c[5]);
}

/* (x, y, heading, v, w, v', w') in the frame of the drive's start */
static void drive(const double cx[6], const double cy[6], double t, double s[7])
{
    double px[4], py[4], v, w, v_dot;
    derivatives(cx, t, px);
    derivatives(cy, t, py);
    s[0] = px[0];
    s[1] = py[0];
    if (t == 0.0) {
        double a0 = 2.0 * cx[2];
        s[2] = 0.0;
        s[3] = 0.0;
        s[4] = 3.0 * cy[3] / a0;
        s[5] = a0;
        s[6] = 8.0 * cy[4] / a0 - 18.0 * cx[3] * cy[3] / (a0 * a0);
        return;
    }
    v = sqrt(px[1] * px[1] + py[1] * py[1]);
    w = (px[1] * py[2] - py[1] * px[2]) / (v * v);
    v_dot = (px[1] * px[2] + py[1] * py[2]) / v;
    s[2] = atan2(py[1], px[1]);
    s[3] = v;
    s[4] = w;
    s[5] = v_dot;
    s[6] = (px[1] * py[3] - py[1] * px[3]) / (v * v) - 2.0 * w * v_dot / v;
}

static int feasible(const double cx[6], const double cy[6], double h, double a0, double accel_v, double accel_w,
                    double v_top)
{
    double s[7], t, slowest;
    int k;
    if (!(fabs(3.0 * cy[3] / a0) <= JOIN_START_TURN))
        return 0;
    for (k = 0; k <= JOIN_CHECKS; k++) {
        t = h * (double)k / JOIN_CHECKS;
        drive(cx, cy, t, s);
        if (!(s[3] <= v_top && fabs(s[4]) <= JOIN_TURN_RATE
              && fabs(s[5]) / accel_v + fabs(s[6]) / accel_w <= JOIN_TORQUE))
            return 0;
        slowest = 0.3 < a0 * t ? 0.3 : a0 * t; /* Python's min(a0 * t, 0.3) */
        if (k && !(s[3] >= JOIN_STALL * slowest))
            return 0;
    }
    return 1;
}

static double turn_time(double turn, double accel_w)
{
    return 2.0 * sqrt(fabs(turn) / (JOIN_TORQUE * accel_w));
}

/* join.turns: 0, then j pi / JOIN_TURNS and its negative for j = 1 .. JOIN_TURNS */
static double turn_of(int i)
{
    int j = (i + 1) / 2;
    double turn = (double)j * PI / JOIN_TURNS;
    return i == 0 ? 0.0 : (i % 2 ? turn : -turn);
}

void join_plan(const Trajectory *tr, double t, double x, double y, double theta, double join_max, double m_half_r,
               double ib_half_r, double tau_max, double v_max, double join[JOIN_FIELDS], Problem *problem)
{
    Reference ref;
    double accel_v, accel_w, v_top, duration, cd, sd, px, py, vx, vy, ax, ay, rest, h, heading, c, s, cx[6], cy[6];
    long k = 1;
    int i;
    size_t a;
    join[JOIN_DURATION] = 0.0;
    if (!(join_max > 0.0))
        return;
    trajectory_sample(tr, t, 0, 0.0, &ref, problem);
    if (problem->status != MODEL_OK)
        return;
    if (!(sqrt((ref.xd - x) * (ref.xd - x) + (ref.yd - y) * (ref.yd - y)) > JOIN_DISTANCE
          || faces_against(ref.thd, theta)))
        return;
    accel_v = tau_max / m_half_r;
    accel_w = tau_max / ib_half_r;
    v_top = JOIN_SPEED * v_max;
    while ((double)k * JOIN_STEP <= join_max) {
        duration = (double)k * JOIN_STEP;
        k++;
        if (tr->kind == KIND_CSV && t + duration > tr->t_end)
            break;
        trajectory_sample(tr, t + duration, 1, theta, &ref, problem);
        if (problem->status != MODEL_OK)
            return;
        if (ref.vd < STOPPED_SPEED)
            continue;
        cd = cos(ref.thd);
        sd = sin(ref.thd);
        px = ref.xd - x;
        py = ref.yd - y;
        vx = ref.vd * cd;
        vy = ref.vd * sd;
        ax = ref.vd_dot * cd - ref.vd * ref.wd * sd;
        ay = ref.vd_dot * sd + ref.vd * ref.wd * cd;
        for (i = 0; i <= 2 * JOIN_TURNS; i++) {
            double turn = turn_of(i);
            rest = turn_time(turn, accel_w);
            h = duration - rest;
            if (h < JOIN_SHORTEST_DRIVE)
                continue;
            heading = theta + turn;
            c = cos(heading);
            s = sin(heading);
            for (a = 0; a < N_ACCELERATIONS; a++) {
                double a0 = JOIN_ACCELERATIONS[a];
                quintic(0.0, 0.0, a0, c * px + s * py, c * vx + s * vy, c * ax + s * ay, h, cx);
                quintic(0.0, 0.0, 0.0, c * py - s * px, c * vy - s * vx, c * ay - s * ax, h, cy);
                if (feasible(cx, cy, h, a0, accel_v, accel_w, v_top)) {
                    join[JOIN_X] = x;
                    join[JOIN_Y] = y;
                    join[JOIN_THETA] = theta;
                    join[JOIN_TURN] = turn;
                    join[JOIN_TURN_TIME] = rest;
                    join[JOIN_HEADING] = heading;
                    join[JOIN_DURATION] = duration;
                    memcpy(join + JOIN_CX, cx, sizeof cx);
                    memcpy(join + JOIN_CY, cy, sizeof cy);
                    return;
                }
            }
        }
    }
}

void join_sample(const double join[JOIN_FIELDS], double tau, Reference *ref)
{
    double rest = join[JOIN_TURN_TIME], s[7], c, sn;
    if (tau < rest) {
        double a = 4.0 * join[JOIN_TURN] / (rest * rest), r;
        ref->xd = join[JOIN_X];
        ref->yd = join[JOIN_Y];
        ref->vd = 0.0;
        ref->vd_dot = 0.0;
        if (tau < 0.5 * rest) {
            ref->thd = wrap_angle(join[JOIN_THETA] + 0.5 * a * tau * tau);
            ref->wd = a * tau;
            ref->wd_dot = a;
        } else {
            r = rest - tau;
            ref->thd = wrap_angle(join[JOIN_THETA] + join[JOIN_TURN] - 0.5 * a * r * r);
            ref->wd = a * r;
            ref->wd_dot = -a;
        }
        return;
    }
    drive(join + JOIN_CX, join + JOIN_CY, tau - rest, s);
    c = cos(join[JOIN_HEADING]);
    sn = sin(join[JOIN_HEADING]);
    ref->xd = join[JOIN_X] + c * s[0] - sn * s[1];
    ref->yd = join[JOIN_Y] + sn * s[0] + c * s[1];
    ref->thd = wrap_angle(join[JOIN_HEADING] + s[2]);
    ref->vd = s[3];
    ref->wd = s[4];
    ref->vd_dot = s[5];
    ref->wd_dot = s[6];
}
