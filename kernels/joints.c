/* vel_7dof's joint integrator: one step of the commanded joint speeds,
 * clipped to the speed limits, (with acceleration limits) to what the step
 * may change and to what can still brake before the position limits, then
 * the angles clamped to the limits; a non-finite command is zero.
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
