/* The controller's model of the robot, the matrices of (5) from nominal parameters: the C twin of
   controller/nominal_model.py (class NominalModel: nominal_model is its constructor, nominal_torque,
   nominal_acceleration and nominal_friction its methods). */
#ifndef NOMINAL_MODEL_H
#define NOMINAL_MODEL_H

/* entries of Mbar, Mbar^-1 and Vbar */
typedef struct {
    double m_half_r, ib_half_r, inv_rm, b_over_ri, f_over_r, b;
} NominalModel;

NominalModel nominal_model(double mass, double inertia, double wheel_radius, double half_track, double wheel_friction);
/* Mbar (a_v, a_w): wheel torques (right, left) that produce the accelerations */
void nominal_torque(const NominalModel *m, double a_v, double a_w, double *tau_r, double *tau_l);
/* Mbar^-1 (tau_r, tau_l): accelerations (v', w') that the torques produce */
void nominal_acceleration(const NominalModel *m, double tau_r, double tau_l, double *a_v, double *a_w);
/* Vbar nu: friction torques (right, left) */
void nominal_friction(const NominalModel *m, double v, double w, double *f_r, double *f_l);

#endif
