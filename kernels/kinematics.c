/* The Cartesian side of the loop: frm_ctrl's hand velocity from the frame
 * error (frame_control), coord_trans's composition (compose_frame),
 * tr_jacob's rotated Jacobian rows (jacobian_rows), pa10fk's tool frame and
 * wire Jacobian (tool_kinematics), and the mixer's weighted rows
 * (weight_rows).
 *
 * Tested by tests/test_kernels.py (the frame_control rotation-error tests,
 * test_kernels_refuse_wrong_buffers_by_name), tests/test_components.py (the
 * test_frm_ctrl_*, test_tr_jacob_*, test_coord_trans_* and test_mixer_*
 * tests) and tests/test_forward_kinematics.py (test_frame_matches_dh_model,
 * test_jacobian_matches_finite_differences,
 * test_spec_tool_is_flange_then_tool_and_contexts_independent). */

#include "arguments.h"
#include "frames.h"
#include "methods.h"
#include "parameters.h"

#include <math.h>
#include <stdlib.h>
#include <string.h>

/* frm_ctrl's law: v = e / k_pv, scaled to v_m when faster, e the position
 * error and k_pr times the rotation error of ref against cur; the state is
 * 1 when |W e| <= tolerance, W the arrival weights, e in the world's axes or
 * (arrival_in_tool) the hand's. params as parameters.h has them (FC_*).
 * v stays zero, the state 0, unless both frames are valid. */
static double frame_velocity(const double *ref, const double *cur,
                             const double *params, double tolerance,
                             double *v)
{
    if (!frame_is_valid(ref) || !frame_is_valid(cur)) {
        return 0.0;
    }
    double k_pv = params[FC_K_PV], v_m = params[FC_V_M],
           k_pr = params[FC_K_PR];
    /* R = R_ref R_curᵀ */
    double R[9];
    for (int r = 0; r < 3; ++r) {
        for (int c = 0; c < 3; ++c) {
            R[3 * r + c] = ref[3 * r] * cur[3 * c] +
                           ref[3 * r + 1] * cur[3 * c + 1] +
                           ref[3 * r + 2] * cur[3 * c + 2];
        }
    }
    double w[3];
    rotation_log(R, w);
    double e[6] = {ref[9] - cur[9], ref[10] - cur[10], ref[11] - cur[11],
                   k_pr * w[0], k_pr * w[1], k_pr * w[2]};
    double norm = 0.0;
    for (int j = 0; j < 6; ++j) {
        norm += e[j] * e[j];
    }
    norm = sqrt(norm);
    double gain = 1.0 / k_pv;
    if (norm * gain > v_m) {
        gain = v_m / norm;
    }
    for (int j = 0; j < 3; ++j) {
        v[j] = e[j] * gain;
        v[3 + j] = w[j] * gain;
    }
    double e_arrival[6];
    if (params[FC_ARRIVAL_IN_TOOL] != 0.0) {
        /* R_WTᵀ e, the translation and the rotation part alike */
        for (int r = 0; r < 3; ++r) {
            e_arrival[r] = e_arrival[3 + r] = 0.0;
            for (int k = 0; k < 3; ++k) {
                e_arrival[r] += cur[3 * k + r] * e[k];
                e_arrival[3 + r] += cur[3 * k + r] * e[3 + k];
            }
        }
    } else {
        memcpy(e_arrival, e, sizeof e_arrival);
    }
    double arrival = 0.0;
    for (int j = 0; j < 6; ++j) {
        double weighted = params[FC_ARRIVAL_WEIGHTS + j] * e_arrival[j];
        arrival += weighted * weighted;
    }
    return sqrt(arrival) <= tolerance ? 1.0 : 0.0;
}

/* frame_control(ref, cur, params, tolerance, vel_out) -> state
 * params = (k_pv, v_m, k_pr); vel_out (6) may be None. */
PyObject *frame_control(PyObject *self, PyObject *const *args,
                        Py_ssize_t nargs)
{
    if (check_count(nargs, 5, "frame_control") < 0) {
        return NULL;
    }
    Buffer b[4] = {{{0}}};
    PyObject *result = NULL;
    const double *ref = vector(args[0], &b[0], 0, 12, "ref_frm", NULL);
    const double *cur = ref ? vector(args[1], &b[1], 0, 12, "cur_frm", NULL)
                            : NULL;
    const double *p = cur ? vector(args[2], &b[2], 0, FC_PARAMS, "params",
                                   NULL)
                          : NULL;
    double tolerance = p ? PyFloat_AsDouble(args[3]) : 0.0;
    double *vel = NULL;
    if (p == NULL || PyErr_Occurred()) {
        goto done;
    }
    if (args[4] != Py_None) {
        vel = vector(args[4], &b[3], 1, 6, "vel", NULL);
        if (vel == NULL) {
            goto done;
        }
    }
    double v[6] = {0.0};
    double state = frame_velocity(ref, cur, p, tolerance, v);
    if (vel != NULL) {
        memcpy(vel, v, sizeof v);
    }
    result = PyFloat_FromDouble(state);
done:
    release(b, 4);
    return result;
}

/* compose_frame(T, frame_in, out): out = T ∘ frame_in. */
PyObject *compose_frame(PyObject *self, PyObject *const *args,
                        Py_ssize_t nargs)
{
    if (check_count(nargs, 3, "compose_frame") < 0) {
        return NULL;
    }
    Buffer b[3] = {{{0}}};
    PyObject *result = NULL;
    const double *T = vector(args[0], &b[0], 0, 12, "trans", NULL);
    const double *in = T ? vector(args[1], &b[1], 0, 12, "in", NULL) : NULL;
    double *out = in ? vector(args[2], &b[2], 1, 12, "out", NULL) : NULL;
    if (out != NULL) {
        compose(T, in, out);
        Py_INCREF(Py_None);
        result = Py_None;
    }
    release(b, 3);
    return result;
}

/* jacobian_rows(T, vel, jacob, out): row i of out (6 × (n+1)) is
 * [vel_i, (diag(R, R) J)_i], R the rotation of T, J the 6 × n jacob. */
PyObject *jacobian_rows(PyObject *self, PyObject *const *args,
                        Py_ssize_t nargs)
{
    if (check_count(nargs, 4, "jacobian_rows") < 0) {
        return NULL;
    }
    Buffer b[4] = {{{0}}};
    PyObject *result = NULL;
    Py_ssize_t size = 0;
    const double *T = vector(args[0], &b[0], 0, 12, "trans", NULL);
    const double *vel = T ? vector(args[1], &b[1], 0, 6, "vel", NULL) : NULL;
    const double *J = vel ? vector(args[2], &b[2], 0, -1, "jacob", &size)
                          : NULL;
    Py_ssize_t n = J ? jacobian_columns(size, "jacob") : -1;
    double *out = n > 0
        ? vector(args[3], &b[3], 1, 6 * (n + 1), "y_jacob", NULL) : NULL;
    if (out != NULL) {
        for (int block = 0; block < 2; ++block) {
            const double *Jb = J + 3 * block * n;
            for (int r = 0; r < 3; ++r) {
                double *row = out + (3 * block + r) * (n + 1);
                row[0] = vel[3 * block + r];
                for (Py_ssize_t c = 0; c < n; ++c) {
                    row[1 + c] = T[3 * r] * Jb[c] + T[3 * r + 1] * Jb[n + c] +
                                 T[3 * r + 2] * Jb[2 * n + c];
                }
            }
        }
        Py_INCREF(Py_None);
        result = Py_None;
    }
    release(b, 4);
    return result;
}

/* The tool frame (mm) from the flange pose X (3 × 4 row-major, m) and the
 * tool (12, mm); the wire Jacobian [v (mm/s); ω] from Drake's J (6 × n,
 * [ω; v], m/s). */
static void tool_frame_and_jacobian(const double *X, const double *J,
                                    const double *tool, Py_ssize_t n,
                                    double *frame, double *jacob)
{
    for (int r = 0; r < 3; ++r) {
        for (int c = 0; c < 3; ++c) {
            frame[3 * r + c] = X[4 * r] * tool[c] + X[4 * r + 1] * tool[3 + c] +
                               X[4 * r + 2] * tool[6 + c];
        }
        frame[9 + r] = X[4 * r + 3] * 1000.0 + X[4 * r] * tool[9] +
                       X[4 * r + 1] * tool[10] + X[4 * r + 2] * tool[11];
    }
    for (Py_ssize_t i = 0; i < 3 * n; ++i) {
        jacob[i] = J[3 * n + i] * 1000.0;
        jacob[3 * n + i] = J[i];
    }
}

/* tool_kinematics(X_BF, J_BT, tool, frame_out, jacob_out): the tool frame
 * (mm) from the flange pose X_BF (3 × 4, m) and the tool (12, mm); the wire
 * Jacobian [v (mm/s); ω] from Drake's J_BT (6 × n, [ω; v], m/s). */
PyObject *tool_kinematics(PyObject *self, PyObject *const *args,
                          Py_ssize_t nargs)
{
    if (check_count(nargs, 5, "tool_kinematics") < 0) {
        return NULL;
    }
    Buffer b[3] = {{{0}}};
    PyObject *result = NULL;
    double X[12];
    Py_ssize_t size = 0;
    const double *tool = vector(args[2], &b[0], 0, 12, "tool", NULL);
    double *frame = tool ? vector(args[3], &b[1], 1, 12, "frame", NULL)
                         : NULL;
    double *jacob = frame ? vector(args[4], &b[2], 1, -1, "jacob", &size)
                          : NULL;
    Py_ssize_t n = jacob ? jacobian_columns(size, "jacob") : -1;
    double *J = NULL;
    if (n < 0 || matrix(args[0], 3, 4, X, "X_BF") < 0) {
        goto done;
    }
    J = malloc(sizeof(double) * 6 * (size_t)(n > 0 ? n : 1));
    if (J == NULL) {
        PyErr_NoMemory();
        goto done;
    }
    if (matrix(args[1], 6, n, J, "J_BT") < 0) {
        goto done;
    }
    tool_frame_and_jacobian(X, J, tool, n, frame, jacob);
    Py_INCREF(Py_None);
    result = Py_None;
done:
    free(J);
    release(b, 3);
    return result;
}

/* weight_rows(out, first_row, columns, weights, rows_in): rows first_row …
 * of out (columns wide) become rows_in's rows times their weights; rows_in
 * None, or all weights zero, gives zero rows. */
PyObject *weight_rows(PyObject *self, PyObject *const *args,
                      Py_ssize_t nargs)
{
    if (check_count(nargs, 5, "weight_rows") < 0) {
        return NULL;
    }
    Buffer b[3] = {{{0}}};
    PyObject *result = NULL;
    Py_ssize_t out_size = 0, rows = 0;
    double *out = vector(args[0], &b[0], 1, -1, "out", &out_size);
    Py_ssize_t first = out ? PyLong_AsSsize_t(args[1]) : 0;
    Py_ssize_t cols = out ? PyLong_AsSsize_t(args[2]) : 0;
    const double *w = (out && !PyErr_Occurred())
        ? vector(args[3], &b[1], 0, -1, "weights", &rows) : NULL;
    const double *in = NULL;
    if (w == NULL) {
        goto done;
    }
    if (first < 0 || cols < 1 || (first + rows) * cols > out_size) {
        PyErr_Format(PyExc_ValueError, "weight_rows: %zd rows of %zd values "
                     "do not fit at row %zd of %zd values", rows, cols,
                     first, out_size);
        goto done;
    }
    if (args[4] != Py_None) {
        in = vector(args[4], &b[2], 0, rows * cols, "rows", NULL);
        if (in == NULL) {
            goto done;
        }
    }
    double *block = out + first * cols;
    if (in == NULL || !any_nonzero_values(w, rows)) {
        memset(block, 0, sizeof(double) * rows * cols);
    } else {
        for (Py_ssize_t i = 0; i < rows; ++i) {
            for (Py_ssize_t j = 0; j < cols; ++j) {
                block[i * cols + j] = in[i * cols + j] * w[i];
            }
        }
    }
    Py_INCREF(Py_None);
    result = Py_None;
done:
    release(b, 3);
    return result;
}
