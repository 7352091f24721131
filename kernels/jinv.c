/* jinv_solve, the Python side of jinv's solve (solve.c): reads and checks
 * the arguments, gives a non-finite table or angle q̇ = 0 and a fault
 * count, allocates the work and solves.
 *
 * Tested by tests/test_kernels.py (test_jinv_solve_* and
 * test_kernels_refuse_wrong_buffers_by_name), tests/test_joint_limits.py
 * (test_ports_and_refusals, test_nonfinite_angles_give_zero) and
 * tests/test_components.py::test_jinv_nonfinite_input_gives_zero. */

#include "arguments.h"
#include "methods.h"
#include "solve.h"

#include <stdlib.h>
#include <string.h>

/* The buffers and values of jinv_solve's arguments into task, qdot and
 * spectrum (NULL when None, else zeroed); -1 and an error otherwise. */
static int read_arguments(PyObject *const *args, Buffer *b, Task *task,
                          double **qdot, double **spectrum)
{
    Py_ssize_t rows = 0, n = 0;
    const double *scale = vector(args[1], &b[1], 0, -1, "row_scale", &rows);
    const double *inverse_limits = scale
        ? vector(args[2], &b[2], 0, -1, "inverse_limits", &n) : NULL;
    const double *table = inverse_limits
        ? vector(args[0], &b[0], 0, rows * (n + 1), "y_jacob", NULL) : NULL;
    if (table == NULL) {
        return -1;
    }
    double inverse_threshold_sq = PyFloat_AsDouble(args[3]);
    double max_damping_sq = PyFloat_AsDouble(args[4]);
    Py_ssize_t primary_rows = PyLong_AsSsize_t(args[5]);
    double time_constant = PyFloat_AsDouble(args[10]);
    if (PyErr_Occurred()) {
        return -1;
    }
    if (n < 1) {
        PyErr_SetString(PyExc_ValueError, "jinv_solve: need at least one "
                        "joint (inverse_limits)");
        return -1;
    }
    if (primary_rows < 1 || primary_rows > rows) {
        PyErr_Format(PyExc_ValueError, "jinv_solve: primary_rows must be in "
                     "[1, %zd], got %zd", rows, primary_rows);
        return -1;
    }
    *qdot = vector(args[6], &b[3], 1, n, "vel", NULL);
    if (*qdot == NULL) {
        return -1;
    }
    *spectrum = NULL;
    if (args[7] != Py_None) {
        *spectrum = vector(args[7], &b[4], 1, 2 * n, "spectrum", NULL);
        if (*spectrum == NULL) {
            return -1;
        }
        memset(*spectrum, 0, sizeof(double) * 2 * n);
    }
    const double *th = NULL, *q_max = NULL;
    if (args[8] != Py_None) {
        th = vector(args[8], &b[5], 0, n, "th", NULL);
        q_max = th ? vector(args[9], &b[6], 0, n, "position_limits", NULL)
                   : NULL;
        if (q_max == NULL) {
            return -1;
        }
        if (!(time_constant > 0.0)) {
            /* (PyErr_Format has no %g: the value goes through %R.) */
            PyObject *value = PyFloat_FromDouble(time_constant);
            PyErr_Format(PyExc_ValueError, "jinv_solve: limit_time_constant "
                         "must be > 0, got %R", value);
            Py_XDECREF(value);
            return -1;
        }
    }
    *task = (Task){table, scale, inverse_limits, (int)rows, (int)n,
                   (int)primary_rows, inverse_threshold_sq, max_damping_sq,
                   th, q_max, time_constant};
    return 0;
}

/* jinv_solve(table, row_scale, inverse_limits, inverse_threshold_sq,
 *            max_damping_sq, primary_rows, qdot_out, spectrum_out,
 *            th, position_limits, limit_time_constant)
 *   -> (velocity_scale, count, clamped)
 * table: rows × (n+1) of [b_i, A_i]; rows before primary_rows are the
 * primary task, the others are solved in its null space (primary_rows =
 * rows: one weighted task). spectrum_out (2n, or None) receives the
 * squared singular values then the squared dampings of the last primary
 * solve before saturating at the speed limits, descending, zero-padded; count is how many there are, or -1 on a
 * non-finite table or th (q̇ = 0).
 * With th (n angles, or None): a joint may approach its position limit
 * ±position_limits at most as fast as (distance left) / limit_time_constant;
 * a joint the solution would drive faster is held at that speed and the
 * task solved again with the other joints (clamped counts them). */
PyObject *jinv_solve(PyObject *self, PyObject *const *args, Py_ssize_t nargs)
{
    if (check_count(nargs, 11, "jinv_solve") < 0) {
        return NULL;
    }
    Buffer b[7] = {{{0}}};
    PyObject *result = NULL;
    double *work = NULL;
    Task task;
    double *qdot = NULL, *spectrum = NULL;
    if (read_arguments(args, b, &task, &qdot, &spectrum) < 0) {
        goto done;
    }
    int n = task.n;
    if (!all_finite_values(task.table, (Py_ssize_t)task.rows * (n + 1)) ||
        (task.th != NULL && !all_finite_values(task.th, n))) {
        memset(qdot, 0, sizeof(double) * n);
        result = Py_BuildValue("(dii)", 0.0, -1, 0);
        goto done;
    }
    work = malloc(sizeof(double) * task_work_size(task.rows, n));
    if (work == NULL) {
        PyErr_NoMemory();
        goto done;
    }
    double velocity_scale;
    int clamped;
    int count = solve_jinv(&task, work, qdot, spectrum, &velocity_scale,
                           &clamped);
    result = Py_BuildValue("(dii)", velocity_scale, count, clamped);
done:
    free(work);
    release(b, 7);
    return result;
}

/* joint_bounds(inverse_limits, th, position_limits, limit_time_constant,
 * low_out, high_out): joint_velocity_bounds for the collision guard; th
 * None: the speed limits alone. */
PyObject *joint_bounds(PyObject *self, PyObject *const *args,
                       Py_ssize_t nargs)
{
    if (check_count(nargs, 6, "joint_bounds") < 0) {
        return NULL;
    }
    Buffer b[5] = {{{0}}};
    Py_ssize_t n = 0;
    Task task = {0};
    task.inverse_limits = vector(args[0], &b[0], 0, -1, "inverse_limits",
                                 &n);
    int ok = task.inverse_limits != NULL;
    task.n = (int)n;
    if (ok && args[1] != Py_None) {
        task.th = vector(args[1], &b[1], 0, n, "th", NULL);
        task.position_limits = task.th ? vector(args[2], &b[2], 0, n,
                                                "position_limits", NULL)
                                       : NULL;
        task.limit_time_constant = PyFloat_AsDouble(args[3]);
        ok = task.position_limits != NULL && !PyErr_Occurred();
    }
    double *low = ok ? vector(args[4], &b[3], 1, n, "low", NULL) : NULL;
    double *high = low ? vector(args[5], &b[4], 1, n, "high", NULL) : NULL;
    if (high != NULL) {
        joint_velocity_bounds(&task, low, high);
    }
    release(b, 5);
    if (high == NULL) {
        return NULL;
    }
    Py_RETURN_NONE;
}
