/* vel_7dof's joint integrator: one step of the commanded joint speeds,
 * clipped to the speed limits, (with acceleration limits) to what the step
 * may change and to what can still brake before the position limits, then
 * the angles clamped to the limits; a non-finite command is zero. And its
 * dynamic arm's velocity servo (servo_step, below).
 *
 * Tested by tests/test_kernels.py::test_integrate_joints_matches_numpy
 * (against a numpy reference, with and without acceleration limits) and
 * tests/test_components.py (test_arm_kinematic_* and test_integrator_*). */

#include "arguments.h"
#include "methods.h"

#include <math.h>

/* The fastest speed from which a joint, slowing by a·dt per step, stops
 * within distance (see pa10.stopping_speed). */
static double stopping_speed(double distance, double a, double dt)
{
    double speed_step = a * dt;
    double D = (distance > 0.0 ? distance : 0.0) / (speed_step * dt);
    double n = floor(sqrt(0.25 + 2.0 * D) - 0.5);
    return speed_step * (D + 0.5 * n * (n + 1.0)) / (n + 1.0);
}

/* integrate_joints(q, v_applied, vel, q_max, v_max, a_max, dt, q_next,
 * v_next): one step of vel_7dof's integrator; a_max may be None. */
PyObject *integrate_joints(PyObject *self, PyObject *const *args,
                           Py_ssize_t nargs)
{
    if (check_count(nargs, 9, "integrate_joints") < 0) {
        return NULL;
    }
    Buffer b[8] = {{{0}}};
    PyObject *result = NULL;
    Py_ssize_t n = 0;
    const double *v_in = vector(args[2], &b[0], 0, -1, "vel", &n);
    const double *q_now = v_in ? vector(args[0], &b[1], 0, n, "q", NULL)
                               : NULL;
    const double *v_now = q_now
        ? vector(args[1], &b[2], 0, n, "v_applied", NULL) : NULL;
    const double *q_max = v_now ? vector(args[3], &b[3], 0, n, "q_max", NULL)
                                : NULL;
    const double *v_max = q_max ? vector(args[4], &b[4], 0, n, "v_max", NULL)
                                : NULL;
    const double *a_max = NULL;
    if (v_max == NULL) {
        goto done;
    }
    if (args[5] != Py_None) {
        a_max = vector(args[5], &b[5], 0, n, "a_max", NULL);
        if (a_max == NULL) {
            goto done;
        }
    }
    double dt = PyFloat_AsDouble(args[6]);
    double *q_next = PyErr_Occurred()
        ? NULL : vector(args[7], &b[6], 1, n, "q_next", NULL);
    double *v_next = q_next ? vector(args[8], &b[7], 1, n, "v_next", NULL)
                            : NULL;
    if (v_next == NULL) {
        goto done;
    }
    /* A command holding NaN or inf is zero: the arm stops (braking at the
     * acceleration limits when there are any). */
    int finite = all_finite_values(v_in, n);
    for (Py_ssize_t i = 0; i < n; ++i) {
        double q = q_now[i];
        double v = finite ? v_in[i] : 0.0;
        v = fmin(fmax(v, -v_max[i]), v_max[i]);
        if (a_max != NULL) {
            double dv = a_max[i] * dt;
            v = fmin(fmax(v, v_now[i] - dv), v_now[i] + dv);
            v = fmin(v, stopping_speed(q_max[i] - q, a_max[i], dt));
            v = fmax(v, -stopping_speed(q_max[i] + q, a_max[i], dt));
        }
        /* A start outside narrowed limits may stay, never move outward. */
        double q_new = fmin(fmax(q + dt * v, fmin(-q_max[i], q)),
                            fmax(q_max[i], q));
        v_next[i] = (q_new - q) * (1.0 / dt);
        q_next[i] = q_new;
    }
    Py_INCREF(Py_None);
    result = Py_None;
done:
    release(b, 8);
    return result;
}

/* servo_step(command, measured, servo, tau, dt, integral_gain, limits,
 * desired, acceleration): one step of vel_7dof's velocity servo
 * (velocity_servo.py), in place. servo = [q_r; v_r; i] (21): the reference
 * follows u = command[7:] to first order (time constant tau, exactly over
 * the step, u held), i integrates integral_gain · (q_r − q) (q =
 * measured[:7]) within ±limits, held for a joint whose error and integral
 * reach its limit. desired = [q_r + i; v_r] (14) and acceleration =
 * (u − v_r) / tau (7) are written for the step that follows.
 *
 * Tested by tests/test_kernels.py::test_servo_step_matches_numpy and
 * tests/test_servo.py. */
PyObject *servo_step(PyObject *self, PyObject *const *args, Py_ssize_t nargs)
{
    if (check_count(nargs, 9, "servo_step") < 0) {
        return NULL;
    }
    Buffer b[6] = {{{0}}};
    PyObject *result = NULL;
    Py_ssize_t n = 0;
    const double *command = vector(args[0], &b[0], 0, -1, "command", &n);
    n /= 2;
    const double *measured = command
        ? vector(args[1], &b[1], 0, 2 * n, "measured", NULL) : NULL;
    double *servo = measured ? vector(args[2], &b[2], 1, 3 * n, "servo", NULL)
                             : NULL;
    double tau = servo ? PyFloat_AsDouble(args[3]) : 0.0;
    double dt = servo ? PyFloat_AsDouble(args[4]) : 0.0;
    double gain = servo ? PyFloat_AsDouble(args[5]) : 0.0;
    const double *limits = servo && !PyErr_Occurred()
        ? vector(args[6], &b[3], 0, n, "limits", NULL) : NULL;
    double *desired = limits ? vector(args[7], &b[4], 1, 2 * n, "desired",
                                      NULL) : NULL;
    double *acceleration = desired
        ? vector(args[8], &b[5], 1, n, "acceleration", NULL) : NULL;
    if (acceleration == NULL) {
        goto done;
    }
    double decay = exp(-dt / tau);
    double *q = servo, *v = servo + n, *integral = servo + 2 * n;
    for (Py_ssize_t j = 0; j < n; ++j) {
        double u = command[n + j], lag = v[j] - u;
        double error = q[j] - measured[j];
        /* Conditional integration: a joint whose PD already asks for the
         * motor's whole torque holds its integral. */
        if (fabs(error + integral[j]) < limits[j]) {
            integral[j] = fmin(fmax(integral[j] + gain * dt * error,
                                    -limits[j]), limits[j]);
        }
        q[j] += dt * u + lag * tau * (1.0 - decay);
        v[j] = u + lag * decay;
        desired[j] = q[j] + integral[j];
        desired[n + j] = v[j];
        acceleration[j] = (u - v[j]) / tau;
    }
    Py_INCREF(Py_None);
    result = Py_None;
done:
    release(b, 6);
    return result;
}
