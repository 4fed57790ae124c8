/* The controller's model of the robot: the C twin of controller/nominal_model.py (nominal_model.h). */
#include "nominal_model.h"

NominalModel nominal_model(double mass, double inertia, double wheel_radius, double half_track, double wheel_friction)
{
    NominalModel m;
    double half_r = 0.5 * wheel_radius;
    m.m_half_r = half_r * mass;
    m.ib_half_r = half_r * inertia / half_track;
    m.inv_rm = 1.0 / (wheel_radius * mass);
    m.b_over_ri = half_track / (wheel_radius * inertia);
    m.f_over_r = wheel_friction / wheel_radius;
    m.b = half_track;
    return m;
}

void nominal_torque(const NominalModel *m, double a_v, double a_w, double *tau_r, double *tau_l)
{
    *tau_r = m->m_half_r * a_v + m->ib_half_r * a_w;
    *tau_l = m->m_half_r * a_v - m->ib_half_r * a_w;
}

void nominal_acceleration(const NominalModel *m, double tau_r, double tau_l, double *a_v, double *a_w)
{
    *a_v = (tau_r + tau_l) * m->inv_rm;
    *a_w = (tau_r - tau_l) * m->b_over_ri;
}

void nominal_friction(const NominalModel *m, double v, double w, double *f_r, double *f_l)
{
    double bw = m->b * w;
    *f_r = m->f_over_r * (v + bw);
    *f_l = m->f_over_r * (v - bw);
}
