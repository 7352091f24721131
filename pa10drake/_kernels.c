/* The per-step arithmetic of the RMRC systems, compiled.
 *
 * Each system's Python callback reads its ports and parameters and hands the
 * buffers to one function here, which writes the output in place. On arrays
 * of 7 to 104 doubles a numpy call costs about a microsecond whatever it
 * does; these loops cost tens of nanoseconds. Arguments are float64 buffers
 * (numpy arrays, BasicVector views); matrices may have any strides. */

#define PY_SSIZE_T_CLEAN
#include <Python.h>

#include <math.h>
#include <stdlib.h>
#include <string.h>

/* ------------------------------------------------------------------------ */
/* Buffers                                                                   */

typedef struct {
    Py_buffer view;
    int held;
} Buffer;

static void release(Buffer *buffers, int count)
{
    for (int i = 0; i < count; ++i) {
        if (buffers[i].held) {
            PyBuffer_Release(&buffers[i].view);
            buffers[i].held = 0;
        }
    }
}

static int is_double(const Py_buffer *view)
{
    const char *f = view->format;
    if (view->itemsize != sizeof(double) || f == NULL) {
        return 0;
    }
    if (*f == '<' || *f == '=' || *f == '@') {
        ++f;
    }
    return f[0] == 'd' && f[1] == '\0';
}

/* A contiguous vector of doubles; size < 0 accepts any size. */
static double *vector(PyObject *obj, Buffer *buffer, int writable,
                      Py_ssize_t size, const char *what, Py_ssize_t *size_out)
{
    int flags = PyBUF_C_CONTIGUOUS | PyBUF_FORMAT;
    if (writable) {
        flags |= PyBUF_WRITABLE;
    }
    if (PyObject_GetBuffer(obj, &buffer->view, flags) < 0) {
        PyErr_Format(PyExc_TypeError,
                     "%s: expected a contiguous%s float64 array", what,
                     writable ? " writable" : "");
        return NULL;
    }
    buffer->held = 1;
    if (!is_double(&buffer->view)) {
        PyErr_Format(PyExc_TypeError, "%s: expected float64 values", what);
        return NULL;
    }
    Py_ssize_t count = buffer->view.len / (Py_ssize_t)sizeof(double);
    if (size >= 0 && count != size) {
        PyErr_Format(PyExc_ValueError, "%s: expected %zd values, got %zd",
                     what, size, count);
        return NULL;
    }
    if (size_out != NULL) {
        *size_out = count;
    }
    return (double *)buffer->view.buf;
}

/* A rows × cols matrix of doubles with any strides, copied row-major into
 * dst. */
static int matrix(PyObject *obj, Py_ssize_t rows, Py_ssize_t cols,
                  double *dst, const char *what)
{
    Py_buffer view;
    if (PyObject_GetBuffer(obj, &view, PyBUF_RECORDS_RO) < 0) {
        PyErr_Format(PyExc_TypeError, "%s: expected a float64 matrix", what);
        return -1;
    }
    int ok = is_double(&view) && view.ndim == 2 && view.shape[0] == rows &&
             view.shape[1] == cols;
    if (!ok) {
        PyErr_Format(PyExc_ValueError, "%s: expected a %zd x %zd float64 "
                     "matrix", what, rows, cols);
        PyBuffer_Release(&view);
        return -1;
    }
    const char *base = (const char *)view.buf;
    for (Py_ssize_t i = 0; i < rows; ++i) {
        for (Py_ssize_t j = 0; j < cols; ++j) {
            dst[i * cols + j] = *(const double *)(
                base + i * view.strides[0] + j * view.strides[1]);
        }
    }
    PyBuffer_Release(&view);
    return 0;
}

static int all_finite_values(const double *x, Py_ssize_t n)
{
    for (Py_ssize_t i = 0; i < n; ++i) {
        if (!isfinite(x[i])) {
            return 0;
        }
    }
    return 1;
}

static int any_nonzero_values(const double *x, Py_ssize_t n)
{
    for (Py_ssize_t i = 0; i < n; ++i) {
        if (x[i] != 0.0) {
            return 1;
        }
    }
    return 0;
}

/* A 6 × n Jacobian's n from its size; -1 (and an error) if not 6 × n. */
static Py_ssize_t jacobian_columns(Py_ssize_t size, const char *what)
{
    if (size < 6 || size % 6 != 0) {
        PyErr_Format(PyExc_ValueError, "%s: expected 6 x n values, got %zd",
                     what, size);
        return -1;
    }
    return size / 6;
}

static int check_count(Py_ssize_t nargs, Py_ssize_t expected,
                       const char *name)
{
    if (nargs != expected) {
        PyErr_Format(PyExc_TypeError, "%s takes %zd arguments, got %zd",
                     name, expected, nargs);
        return -1;
    }
    return 0;
}

/* ------------------------------------------------------------------------ */
/* Frames: 12 values, rotation row-major then position.                      */

static int frame_is_valid(const double *f)
{
    const double tol = 1e-6;
    if (!all_finite_values(f, 12)) {
        return 0;
    }
    double a = f[0], b = f[1], c = f[2], d = f[3], e = f[4], g = f[5];
    double h = f[6], i = f[7], k = f[8];
    if (fabs(a * a + b * b + c * c - 1.0) > tol ||
        fabs(d * d + e * e + g * g - 1.0) > tol ||
        fabs(h * h + i * i + k * k - 1.0) > tol ||
        fabs(a * d + b * e + c * g) > tol ||
        fabs(a * h + b * i + c * k) > tol ||
        fabs(d * h + e * i + g * k) > tol) {
        return 0;
    }
    return a * (e * k - g * i) - b * (d * k - g * h) + c * (d * i - e * h) > 0;
}

/* The axis-angle vector of R (row-major 3×3), angle in [0, π], accurate near
 * 0 and near π. */
static void rotation_log(const double *R, double *w)
{
    double skew[3] = {0.5 * (R[7] - R[5]), 0.5 * (R[2] - R[6]),
                      0.5 * (R[3] - R[1])};
    double sin_angle = sqrt(skew[0] * skew[0] + skew[1] * skew[1] +
                            skew[2] * skew[2]);
    double cos_angle = 0.5 * (R[0] + R[4] + R[8] - 1.0);
    double angle = atan2(sin_angle, cos_angle);
    if (sin_angle < 1e-12 && cos_angle > 0) {
        memcpy(w, skew, sizeof skew);
        return;
    }
    if (sin_angle < 1e-12 || cos_angle < -0.9) {
        /* Near a half-turn: R + Rᵀ = 2 cos I + 2 (1 − cos) a aᵀ; take the
         * best-conditioned column of the symmetric part. */
        double B[9];
        for (int r = 0; r < 3; ++r) {
            for (int c = 0; c < 3; ++c) {
                B[3 * r + c] = 0.5 * (R[3 * r + c] + R[3 * c + r]) -
                               (r == c ? cos_angle : 0.0);
            }
        }
        int k = 0;
        for (int j = 1; j < 3; ++j) {
            if (B[4 * j] > B[4 * k]) {
                k = j;
            }
        }
        double axis[3] = {B[k], B[3 + k], B[6 + k]};
        double norm = sqrt(axis[0] * axis[0] + axis[1] * axis[1] +
                           axis[2] * axis[2]);
        double sign = (axis[0] * skew[0] + axis[1] * skew[1] +
                       axis[2] * skew[2]) < 0 ? -1.0 : 1.0;
        for (int j = 0; j < 3; ++j) {
            w[j] = sign * axis[j] / norm * angle;
        }
        return;
    }
    for (int j = 0; j < 3; ++j) {
        w[j] = skew[j] * (angle / sin_angle);
    }
}

/* frame_control(ref, cur, params, tolerance, vel_out) -> state
 * params = (k_pv, v_m, k_pr); vel_out (6) may be None. */
static PyObject *frame_control(PyObject *self, PyObject *const *args,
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
    const double *p = cur ? vector(args[2], &b[2], 0, 3, "params", NULL)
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
    double state = 0.0;
    if (frame_is_valid(ref) && frame_is_valid(cur)) {
        double k_pv = p[0], v_m = p[1], k_pr = p[2];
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
        /* v = e / k_pv, scaled to v_m when faster. */
        double gain = 1.0 / k_pv;
        if (norm * gain > v_m) {
            gain = v_m / norm;
        }
        for (int j = 0; j < 3; ++j) {
            v[j] = e[j] * gain;
            v[3 + j] = w[j] * gain;
        }
        state = norm <= tolerance ? 1.0 : 0.0;
    }
    if (vel != NULL) {
        memcpy(vel, v, sizeof v);
    }
    result = PyFloat_FromDouble(state);
done:
    release(b, 4);
    return result;
}

/* compose_frame(T, frame_in, out): out = T ∘ frame_in. */
/* out = a ∘ b, frames of 12 values. */
static void compose(const double *a, const double *b, double *out)
{
    double f[12];
    for (int r = 0; r < 3; ++r) {
        for (int c = 0; c < 3; ++c) {
            f[3 * r + c] = a[3 * r] * b[c] + a[3 * r + 1] * b[3 + c] +
                           a[3 * r + 2] * b[6 + c];
        }
        f[9 + r] = a[3 * r] * b[9] + a[3 * r + 1] * b[10] +
                   a[3 * r + 2] * b[11] + a[9 + r];
    }
    memcpy(out, f, sizeof f);
}

static PyObject *compose_frame(PyObject *self, PyObject *const *args,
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
static PyObject *jacobian_rows(PyObject *self, PyObject *const *args,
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

/* tool_kinematics(X_BF, J_BT, tool, frame_out, jacob_out): the tool frame
 * (mm) from the flange pose X_BF (3 × 4, m) and the tool (12, mm); the wire
 * Jacobian [v (mm/s); ω] from Drake's J_BT (6 × n, [ω; v], m/s). */
static PyObject *tool_kinematics(PyObject *self, PyObject *const *args,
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
    Py_INCREF(Py_None);
    result = Py_None;
done:
    free(J);
    release(b, 3);
    return result;
}

/* ------------------------------------------------------------------------ */
/* Mixer and joint integration                                               */

/* weight_rows(out, first_row, columns, weights, rows_in): rows first_row …
 * of out (columns wide) become rows_in's rows times their weights; rows_in
 * None, or all weights zero, gives zero rows. */
static PyObject *weight_rows(PyObject *self, PyObject *const *args,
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
static PyObject *integrate_joints(PyObject *self, PyObject *const *args,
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

/* ------------------------------------------------------------------------ */
/* jinv: damped least squares through the eigen decomposition of the Gram   */
/* matrix of the smaller side.                                               */

/* Eigenvalues w and eigenvectors (columns of v) of the symmetric k × k
 * row-major a (destroyed), by cyclic Jacobi rotations: accurate to the
 * rounding of a, about 6 sweeps for k = 7. */
static void symmetric_eigen(double *a, int k, double *w, double *v)
{
    for (int i = 0; i < k * k; ++i) {
        v[i] = 0.0;
    }
    for (int i = 0; i < k; ++i) {
        v[i * k + i] = 1.0;
    }
    for (int sweep = 0; sweep < 50; ++sweep) {
        double off = 0.0, diagonal = 0.0;
        for (int p = 0; p < k; ++p) {
            diagonal += a[p * k + p] * a[p * k + p];
            for (int q = p + 1; q < k; ++q) {
                off += a[p * k + q] * a[p * k + q];
            }
        }
        if (off <= 1e-30 * diagonal || off == 0.0) {
            break;
        }
        for (int p = 0; p < k - 1; ++p) {
            for (int q = p + 1; q < k; ++q) {
                double apq = a[p * k + q];
                if (apq == 0.0) {
                    continue;
                }
                double theta = (a[q * k + q] - a[p * k + p]) / (2.0 * apq);
                double t = (theta >= 0 ? 1.0 : -1.0) /
                           (fabs(theta) + sqrt(theta * theta + 1.0));
                double c = 1.0 / sqrt(t * t + 1.0), s = t * c;
                for (int r = 0; r < k; ++r) {
                    double arp = a[r * k + p], arq = a[r * k + q];
                    a[r * k + p] = c * arp - s * arq;
                    a[r * k + q] = s * arp + c * arq;
                }
                for (int r = 0; r < k; ++r) {
                    double apr = a[p * k + r], aqr = a[q * k + r];
                    a[p * k + r] = c * apr - s * aqr;
                    a[q * k + r] = s * apr + c * aqr;
                }
                a[p * k + q] = a[q * k + p] = 0.0;
                for (int r = 0; r < k; ++r) {
                    double vrp = v[r * k + p], vrq = v[r * k + q];
                    v[r * k + p] = c * vrp - s * vrq;
                    v[r * k + q] = s * vrp + c * vrq;
                }
            }
        }
    }
    for (int i = 0; i < k; ++i) {
        w[i] = a[i * k + i];
    }
}

typedef struct {
    double inverse_threshold_sq;
    double max_damping_sq;
    double *scratch;  /* room for the Gram matrix, its eigenvectors and
                         three vectors, at n = the larger side */
} Damping;

static double damping_sq(const Damping *d, double sigma_sq)
{
    double x = 1.0 - sigma_sq * d->inverse_threshold_sq;
    return x > 0.0 ? d->max_damping_sq * x : 0.0;
}

/* Rows of a row-major table with a b column: row i is [b_i, A_i]. */
typedef struct {
    const double *data;
    int rows, n;
} Rows;

#define ROW_A(t, i) ((t).data + (size_t)(i) * ((t).n + 1) + 1)
#define ROW_B(t, i) ((t).data[(size_t)(i) * ((t).n + 1)])

/* The Gram matrix of A's smaller side into G (k × k, k = min(m, n)): A Aᵀ
 * when m ≤ n, else AᵀA; and the right-hand side in that space into y: b,
 * or Aᵀ b. Returns k. */
static int gram(Rows t, double *G, double *y)
{
    int m = t.rows, n = t.n;
    if (m <= n) {
        for (int i = 0; i < m; ++i) {
            const double *ai = ROW_A(t, i);
            for (int j = 0; j <= i; ++j) {
                const double *aj = ROW_A(t, j);
                double s = 0.0;
                for (int c = 0; c < n; ++c) {
                    s += ai[c] * aj[c];
                }
                G[i * m + j] = G[j * m + i] = s;
            }
            y[i] = ROW_B(t, i);
        }
        return m;
    }
    for (int i = 0; i < n * n; ++i) {
        G[i] = 0.0;
    }
    for (int c = 0; c < n; ++c) {
        y[c] = 0.0;
    }
    for (int r = 0; r < m; ++r) {
        const double *a = ROW_A(t, r);
        for (int i = 0; i < n; ++i) {
            for (int j = 0; j <= i; ++j) {
                G[i * n + j] += a[i] * a[j];
            }
            y[i] += a[i] * ROW_B(t, r);
        }
    }
    for (int i = 0; i < n; ++i) {
        for (int j = 0; j < i; ++j) {
            G[j * n + i] = G[i * n + j];
        }
    }
    return n;
}

/* a = L Lᵀ, L into a's lower triangle; 0 when a is not positive definite. */
static int cholesky(double *a, int k)
{
    for (int j = 0; j < k; ++j) {
        double pivot = a[j * k + j];
        for (int c = 0; c < j; ++c) {
            pivot -= a[j * k + c] * a[j * k + c];
        }
        if (!(pivot > 0.0)) {
            return 0;
        }
        pivot = sqrt(pivot);
        a[j * k + j] = pivot;
        for (int i = j + 1; i < k; ++i) {
            double s = a[i * k + j];
            for (int c = 0; c < j; ++c) {
                s -= a[i * k + c] * a[j * k + c];
            }
            a[i * k + j] = s / pivot;
        }
    }
    return 1;
}

/* x ← L⁻ᵀ x (back substitution). */
static void solve_upper(const double *L, int k, double *x)
{
    for (int i = k - 1; i >= 0; --i) {
        double s = x[i];
        for (int c = i + 1; c < k; ++c) {
            s -= L[c * k + i] * x[c];
        }
        x[i] = s / L[i * k + i];
    }
}

/* x ← (L Lᵀ)⁻¹ x. */
static void cholesky_solve(const double *L, int k, double *x)
{
    for (int i = 0; i < k; ++i) {
        double s = x[i];
        for (int c = 0; c < i; ++c) {
            s -= L[i * k + c] * x[c];
        }
        x[i] = s / L[i * k + i];
    }
    solve_upper(L, k, x);
}

/* Away from singularities every σ ≥ σ₀ and no direction is damped: then
 * q̇ is the plain minimum-norm solution, by Cholesky, several times cheaper
 * than the eigen decomposition. Returns 0 (and nothing written) when some
 * σ < σ₀, the test being that G − σ₀² I is positive definite. */
static int undamped_solve(const Damping *d, Rows t, double *qdot,
                          double *basis, int *rank)
{
    int m = t.rows, n = t.n;
    double *G = d->scratch, *shifted = G + n * n, *y = shifted + n * n;
    double *x = y + n;
    int k = gram(t, G, y);
    memcpy(shifted, G, sizeof(double) * k * k);
    for (int i = 0; i < k; ++i) {
        shifted[i * k + i] -= 1.0 / d->inverse_threshold_sq;
    }
    if (!cholesky(shifted, k) || !cholesky(G, k)) {
        return 0;
    }
    cholesky_solve(G, k, y);
    for (int c = 0; c < n; ++c) {
        qdot[c] = 0.0;
    }
    if (m <= n) {  /* q̇ = Aᵀ (A Aᵀ)⁻¹ b */
        for (int i = 0; i < m; ++i) {
            const double *a = ROW_A(t, i);
            for (int c = 0; c < n; ++c) {
                qdot[c] += a[c] * y[i];
            }
        }
    } else {       /* q̇ = (AᵀA)⁻¹ Aᵀ b */
        memcpy(qdot, y, sizeof(double) * n);
    }
    if (basis == NULL) {
        return 1;
    }
    /* The row space: the columns of Aᵀ L⁻ᵀ are orthonormal, since
     * L⁻¹ A Aᵀ L⁻ᵀ = I; with m > n it is all of Rⁿ. */
    for (int j = 0; j < k; ++j) {
        for (int i = 0; i < k; ++i) {
            x[i] = i == j ? 1.0 : 0.0;
        }
        if (m <= n) {
            solve_upper(G, k, x);
        }
        for (int c = 0; c < n; ++c) {
            double s = 0.0;
            if (m <= n) {
                for (int i = 0; i < m; ++i) {
                    s += ROW_A(t, i)[c] * x[i];
                }
            } else {
                s = x[c];
            }
            basis[c * n + j] = s;
        }
    }
    *rank = k;
    return 1;
}

/* q̇ minimising |A q̇ − b|² + Σ λ_i² along each singular direction; the
 * squared singular values and dampings, descending, into sigma_sq and
 * damping (min(m, n) each, when not NULL); with basis, its columns (n × r,
 * r into *rank) an orthonormal basis of A's row space. */
static void damped_solve(const Damping *d, Rows t, double *qdot,
                         double *sigma_sq, double *damping, double *basis,
                         int *rank)
{
    if (sigma_sq == NULL && undamped_solve(d, t, qdot, basis, rank)) {
        return;
    }
    int m = t.rows, n = t.n;
    double *G = d->scratch, *E = G + n * n, *w = E + n * n;
    double *coef = w + n, *y = coef + n;
    /* A Aᵀ = U Σ² Uᵀ: q̇ = Aᵀ U diag(1/(σ² + λ²)) Uᵀ b; or AᵀA = V Σ² Vᵀ:
     * q̇ = V diag(1/(σ² + λ²)) Vᵀ Aᵀ b. */
    int k = gram(t, G, y);
    symmetric_eigen(G, k, w, E);
    double largest = 1.0;
    for (int j = 0; j < k; ++j) {
        w[j] = w[j] > 0.0 ? w[j] : 0.0;
        largest = w[j] > largest ? w[j] : largest;
    }
    for (int j = 0; j < k; ++j) {
        double s = 0.0;
        for (int i = 0; i < k; ++i) {
            s += E[i * k + j] * y[i];
        }
        coef[j] = s / (w[j] + damping_sq(d, w[j]));
    }
    for (int c = 0; c < n; ++c) {
        qdot[c] = 0.0;
    }
    if (m <= n) {
        for (int i = 0; i < m; ++i) {
            double s = 0.0;
            for (int j = 0; j < k; ++j) {
                s += E[i * k + j] * coef[j];
            }
            const double *a = ROW_A(t, i);
            for (int c = 0; c < n; ++c) {
                qdot[c] += a[c] * s;
            }
        }
    } else {
        for (int c = 0; c < n; ++c) {
            double s = 0.0;
            for (int j = 0; j < k; ++j) {
                s += E[c * k + j] * coef[j];
            }
            qdot[c] = s;
        }
    }
    if (basis != NULL) {
        int r = 0;
        for (int j = 0; j < k; ++j) {
            if (!(w[j] > 1e-12 * largest)) {
                continue;
            }
            double inverse_sigma = 1.0 / sqrt(w[j]);
            for (int c = 0; c < n; ++c) {
                double s = 0.0;
                if (m <= n) {
                    for (int i = 0; i < m; ++i) {
                        s += ROW_A(t, i)[c] * E[i * k + j];
                    }
                    s *= inverse_sigma;
                } else {
                    s = E[c * k + j];
                }
                basis[c * n + r] = s;
            }
            ++r;
        }
        *rank = r;
    }
    if (sigma_sq != NULL) {
        /* Descending, by selection: k ≤ n is small. */
        for (int i = 0; i < k; ++i) {
            int best = i;
            for (int j = i + 1; j < k; ++j) {
                if (w[j] > w[best]) {
                    best = j;
                }
            }
            double tmp = w[i];
            w[i] = w[best];
            w[best] = tmp;
            sigma_sq[i] = w[i];
            damping[i] = damping_sq(d, w[i]);
        }
    }
}

/* Copies the rows of src (scaled by their row scale) that are not all zero
 * into dst; returns how many. */
static int active_rows(const double *src, const double *scale, int first,
                       int count, int n, double *dst)
{
    int kept = 0;
    for (int i = first; i < first + count; ++i) {
        const double *row = src + (size_t)i * (n + 1);
        if (!any_nonzero_values(row, n + 1)) {
            continue;
        }
        double *out = dst + (size_t)kept * (n + 1);
        for (int c = 0; c <= n; ++c) {
            out[c] = row[c] * scale[i];
        }
        ++kept;
    }
    return kept;
}

/* The bound on joint c's speed on the side of sign (+1 or −1): its speed
 * limit, and the joint-limit bound when there is one. */
static double joint_bound(const double *inverse_limits, const double *bound,
                          int c, double sign)
{
    double limit = inverse_limits[c] > 0.0 ? 1.0 / inverse_limits[c]
                                           : INFINITY;
    if (bound == NULL) {
        return sign * limit;
    }
    return sign > 0.0 ? fmin(limit, bound[c]) : fmax(-limit, bound[c]);
}

/* Brings qdot within the speed limits (|qdot_c| * inverse_limits_c <= 1)
 * and, with joint limits, the bounds [bound_low_c, bound_high_c] that qdot
 * already keeps. Within the limits qdot is left as it is, to the bit.
 * Otherwise the primary part p = qdot_primary keeps its motion: it is scaled
 * down whole only when alone too fast (by k), and the secondary part
 * s = qdot − p yields first, taking the largest share alpha in [0, 1] that
 * every joint allows for k p + alpha s. When no share is allowed (a joint
 * limit that only the secondary part kept), the whole of qdot is scaled
 * down, direction kept, which keeps the bounds as they contain zero.
 * Returns the scale applied to the primary part. */
static double within_speed_limits(double *qdot, const double *qdot_primary,
                                  const double *inverse_limits,
                                  const double *bound_low,
                                  const double *bound_high, int n)
{
    double ratio = 0.0, primary_ratio = 0.0;
    for (int c = 0; c < n; ++c) {
        ratio = fmax(ratio, fabs(qdot[c]) * inverse_limits[c]);
        primary_ratio = fmax(primary_ratio,
                             fabs(qdot_primary[c]) * inverse_limits[c]);
    }
    if (ratio <= 1.0) {
        return 1.0;
    }
    double k = primary_ratio > 1.0 ? 1.0 / primary_ratio : 1.0;
    double alpha_low = 0.0, alpha_high = 1.0;
    for (int c = 0; c < n; ++c) {
        double low = joint_bound(inverse_limits, bound_low, c, -1.0);
        double high = joint_bound(inverse_limits, bound_high, c, 1.0);
        double p = k * qdot_primary[c];
        if (p < low - 1e-12 * (1.0 + fabs(p)) ||
            p > high + 1e-12 * (1.0 + fabs(p))) {
            alpha_high = -1.0;  /* only the secondary part kept this bound */
        }
        /* Within the bound up to the rounding of k p. */
        p = fmin(fmax(p, low), high);
        double secondary = qdot[c] - qdot_primary[c];
        if (secondary > 0.0) {
            alpha_low = fmax(alpha_low, (low - p) / secondary);
            alpha_high = fmin(alpha_high, (high - p) / secondary);
        } else if (secondary < 0.0) {
            alpha_low = fmax(alpha_low, (high - p) / secondary);
            alpha_high = fmin(alpha_high, (low - p) / secondary);
        }
    }
    if (alpha_low > alpha_high) {
        double velocity_scale = 1.0 / ratio;
        for (int c = 0; c < n; ++c) {
            qdot[c] *= velocity_scale;
        }
        return velocity_scale;
    }
    for (int c = 0; c < n; ++c) {
        double low = joint_bound(inverse_limits, bound_low, c, -1.0);
        double high = joint_bound(inverse_limits, bound_high, c, 1.0);
        double p = fmin(fmax(k * qdot_primary[c], low), high);
        /* Rounding of the sum must not step past a bound it touches. */
        qdot[c] = fmin(fmax(p + alpha_high * (qdot[c] - qdot_primary[c]),
                            low), high);
    }
    return k;
}

/* One solve of the stacked task: the primary rows, then (strict priority)
 * the rest in the primary task's null space. qdot_primary receives the
 * primary task's part of qdot (all of it with one weighted task). work holds
 * 2 tables, the primary row-space basis (n × n), two vectors, then the
 * scratch of damped_solve; returns the number of singular values. */
static int solve_task(Damping *d, const double *table, const double *scale,
                      int rows, int n, int primary_rows, double *qdot,
                      double *qdot_primary, double *spectrum, double *work)
{
    size_t table_size = (size_t)rows * (n + 1);
    int big = rows > n ? rows : n;
    double *primary = work, *secondary = primary + table_size;
    double *basis = secondary + table_size, *z = basis + n * n;
    double *residual = z + n;
    d->scratch = residual + big;
    Rows first = {primary, active_rows(table, scale, 0, primary_rows, n,
                                       primary), n};
    Rows rest = {secondary, active_rows(table, scale, primary_rows,
                                        rows - primary_rows, n, secondary), n};
    memset(qdot, 0, sizeof(double) * n);
    memset(qdot_primary, 0, sizeof(double) * n);
    if (spectrum != NULL) {
        memset(spectrum, 0, sizeof(double) * 2 * n);
    }
    if (first.rows == 0) {
        return 0;
    }
    int rank = 0;
    damped_solve(d, first, qdot, spectrum, spectrum ? spectrum + n : NULL,
                 rest.rows > 0 ? basis : NULL, &rank);
    memcpy(qdot_primary, qdot, sizeof(double) * n);
    if (rest.rows > 0) {
        /* The secondary rows, after what the primary motion already does,
         * projected onto N = I − V Vᵀ and solved there. */
        double *projected = (double *)rest.data;
        for (int i = 0; i < rest.rows; ++i) {
            double *row = projected + (size_t)i * (n + 1);
            double *a = row + 1;
            double done_already = 0.0;
            for (int c = 0; c < n; ++c) {
                done_already += a[c] * qdot[c];
            }
            row[0] -= done_already;
            for (int j = 0; j < rank; ++j) {
                double s = 0.0;
                for (int c = 0; c < n; ++c) {
                    s += a[c] * basis[c * n + j];
                }
                residual[j] = s;
            }
            for (int c = 0; c < n; ++c) {
                double s = 0.0;
                for (int j = 0; j < rank; ++j) {
                    s += residual[j] * basis[c * n + j];
                }
                a[c] -= s;
            }
        }
        damped_solve(d, rest, z, NULL, NULL, NULL, NULL);
        for (int j = 0; j < rank; ++j) {
            double s = 0.0;
            for (int c = 0; c < n; ++c) {
                s += basis[c * n + j] * z[c];
            }
            residual[j] = s;
        }
        for (int c = 0; c < n; ++c) {
            double s = 0.0;
            for (int j = 0; j < rank; ++j) {
                s += basis[c * n + j] * residual[j];
            }
            qdot[c] += z[c] - s;
        }
    }
    return first.rows < n ? first.rows : n;
}

/* jinv_solve(table, row_scale, inverse_limits, inverse_threshold_sq,
 *            max_damping_sq, primary_rows, qdot_out, spectrum_out,
 *            th, position_limits, limit_time_constant)
 *   -> (velocity_scale, count, clamped)
 * table: rows × (n+1) of [b_i, A_i]; rows before primary_rows are the
 * primary task, the others are solved in its null space (primary_rows =
 * rows: one weighted task). spectrum_out (2n, or None) receives the
 * squared singular values then the squared dampings of the (last) primary
 * solve,
 * descending, zero-padded; count is how many there are, or -1 on a
 * non-finite table or th (q̇ = 0).
 * With th (n angles, or None): a joint may approach its position limit
 * ±position_limits at most as fast as (distance left) / limit_time_constant;
 * a joint the solution would drive faster is held at that speed and the
 * task solved again with the other joints (clamped counts them). */
static PyObject *jinv_solve(PyObject *self, PyObject *const *args,
                            Py_ssize_t nargs)
{
    if (check_count(nargs, 11, "jinv_solve") < 0) {
        return NULL;
    }
    Buffer b[7] = {{{0}}};
    PyObject *result = NULL;
    double *work = NULL;
    Py_ssize_t rows = 0, n = 0;
    const double *scale = vector(args[1], &b[1], 0, -1, "row_scale", &rows);
    const double *inverse_limits = scale
        ? vector(args[2], &b[2], 0, -1, "inverse_limits", &n) : NULL;
    const double *table = inverse_limits
        ? vector(args[0], &b[0], 0, rows * (n + 1), "y_jacob", NULL) : NULL;
    if (table == NULL) {
        goto done;
    }
    Damping d;
    d.inverse_threshold_sq = PyFloat_AsDouble(args[3]);
    d.max_damping_sq = PyFloat_AsDouble(args[4]);
    Py_ssize_t primary_rows = PyLong_AsSsize_t(args[5]);
    double time_constant = PyFloat_AsDouble(args[10]);
    if (PyErr_Occurred()) {
        goto done;
    }
    if (n < 1) {
        PyErr_SetString(PyExc_ValueError, "jinv_solve: need at least one "
                        "joint (inverse_limits)");
        goto done;
    }
    if (primary_rows < 1 || primary_rows > rows) {
        PyErr_Format(PyExc_ValueError, "jinv_solve: primary_rows must be in "
                     "[1, %zd], got %zd", rows, primary_rows);
        goto done;
    }
    double *qdot = vector(args[6], &b[3], 1, n, "vel", NULL);
    double *spectrum = NULL;
    const double *th = NULL, *q_max = NULL;
    if (qdot == NULL) {
        goto done;
    }
    if (args[7] != Py_None) {
        spectrum = vector(args[7], &b[4], 1, 2 * n, "spectrum", NULL);
        if (spectrum == NULL) {
            goto done;
        }
        memset(spectrum, 0, sizeof(double) * 2 * n);
    }
    if (args[8] != Py_None) {
        th = vector(args[8], &b[5], 0, n, "th", NULL);
        q_max = th ? vector(args[9], &b[6], 0, n, "position_limits", NULL)
                   : NULL;
        if (q_max == NULL) {
            goto done;
        }
        if (!(time_constant > 0.0)) {
            PyErr_Format(PyExc_ValueError, "jinv_solve: limit_time_constant "
                         "must be > 0, got %g", time_constant);
            goto done;
        }
    }
    if (!all_finite_values(table, rows * (n + 1)) ||
        (th != NULL && !all_finite_values(th, n))) {
        memset(qdot, 0, sizeof(double) * n);
        result = Py_BuildValue("(dii)", 0.0, -1, 0);
        goto done;
    }
    size_t big = (size_t)(rows > n ? rows : n);
    size_t table_size = (size_t)rows * (n + 1);
    work = malloc(sizeof(double) * (3 * table_size + 2 * big * big +
                                    6 * big + 2 * n * n + 5 * n));
    if (work == NULL) {
        PyErr_NoMemory();
        goto done;
    }
    double *reduced = work + 2 * table_size + 2 * big * big + 6 * big +
                      2 * n * n;
    double *held = reduced + table_size, *held_speed = held + n;
    double *bound_low = held_speed + n, *bound_high = bound_low + n;
    double *qdot_primary = bound_high + n;
    int count = solve_task(&d, table, scale, (int)rows, (int)n,
                           (int)primary_rows, qdot, qdot_primary, spectrum,
                           work);
    int clamped = 0;
    if (th != NULL) {
        /* The speed a joint may have toward each limit: what closes the
         * distance left in limit_time_constant; never a push away from a
         * start beyond the limit, only no further out. */
        for (Py_ssize_t c = 0; c < n; ++c) {
            bound_high[c] = fmax((q_max[c] - th[c]) / time_constant, 0.0);
            bound_low[c] = fmin((-q_max[c] - th[c]) / time_constant, 0.0);
            held[c] = 0.0;
        }
        for (Py_ssize_t round = 0; round < n; ++round) {
            /* The joint furthest past its bound (relative to its speed
             * limit) is held at the bound. */
            Py_ssize_t worst = -1;
            double worst_excess = 0.0;
            for (Py_ssize_t c = 0; c < n; ++c) {
                if (held[c] != 0.0) {
                    continue;
                }
                double excess = fmax(qdot[c] - bound_high[c],
                                     bound_low[c] - qdot[c]) *
                                inverse_limits[c];
                if (excess > worst_excess * (1.0 + 1e-12) + 1e-12) {
                    worst = c;
                    worst_excess = excess;
                }
            }
            if (worst < 0) {
                break;
            }
            held[worst] = 1.0;
            held_speed[worst] = qdot[worst] > bound_high[worst]
                ? bound_high[worst] : bound_low[worst];
            ++clamped;
            /* The task again, with the held joints' columns taken out and
             * what they do moved to the right-hand side. */
            memcpy(reduced, table, sizeof(double) * table_size);
            for (Py_ssize_t r = 0; r < rows; ++r) {
                double *row = reduced + r * (n + 1);
                for (Py_ssize_t c = 0; c < n; ++c) {
                    if (held[c] != 0.0) {
                        row[0] -= row[1 + c] * held_speed[c];
                        row[1 + c] = 0.0;
                    }
                }
            }
            count = solve_task(&d, reduced, scale, (int)rows, (int)n,
                               (int)primary_rows, qdot, qdot_primary,
                               spectrum, work);
            for (Py_ssize_t c = 0; c < n; ++c) {
                if (held[c] != 0.0) {
                    qdot[c] = qdot_primary[c] = held_speed[c];
                }
            }
        }
    }
    double velocity_scale = within_speed_limits(
        qdot, qdot_primary, inverse_limits, th ? bound_low : NULL,
        th ? bound_high : NULL, (int)n);
    result = Py_BuildValue("(dii)", velocity_scale, count, clamped);
done:
    free(work);
    release(b, 7);
    return result;
}

/* ------------------------------------------------------------------------ */
/* Collision guard: signed distances of the checked pairs and the velocity-  */
/* damper rows on their rates.                                               */
/*                                                                           */
/* Every arm shape is a capsule (a segment swept by a ball), so each pair is */
/* a segment or point (radius r) against a segment or point, a box or a      */
/* cylinder. Lengths here are in metres, as Drake's; results in mm.          */

enum {
    CHAIN_JOINT = 27,   /* X_PF (12), axis in F (3), X_MC (12) */
    SHAPE_VALUES = 17,  /* carrier joint (-1: none), X (12), kind, a, b, c */
    WITNESS_VALUES = 8, /* pair, d, p_A (3), p_B (3) */
};
enum { SHAPE_SPHERE, SHAPE_CAPSULE, SHAPE_BOX, SHAPE_CYLINDER };

static void transform_point(const double *X, const double *p, double *out)
{
    double v[3];
    for (int r = 0; r < 3; ++r) {
        v[r] = X[3 * r] * p[0] + X[3 * r + 1] * p[1] + X[3 * r + 2] * p[2] +
               X[9 + r];
    }
    memcpy(out, v, sizeof v);
}

/* p in X's frame: Xᵀ (p − origin). */
static void inverse_transform_point(const double *X, const double *p,
                                    double *out)
{
    double d[3] = {p[0] - X[9], p[1] - X[10], p[2] - X[11]};
    for (int c = 0; c < 3; ++c) {
        out[c] = X[c] * d[0] + X[3 + c] * d[1] + X[6 + c] * d[2];
    }
}

static void rotate(const double *X, const double *v, double *out)
{
    double w[3];
    for (int r = 0; r < 3; ++r) {
        w[r] = X[3 * r] * v[0] + X[3 * r + 1] * v[1] + X[3 * r + 2] * v[2];
    }
    memcpy(out, w, sizeof w);
}

static double dot3(const double *a, const double *b)
{
    return a[0] * b[0] + a[1] * b[1] + a[2] * b[2];
}

static double clamp01(double x)
{
    return x < 0.0 ? 0.0 : (x > 1.0 ? 1.0 : x);
}

/* A unit vector normal to u (which need not be unit; any if u is zero). */
static void any_normal(const double *u, double *n)
{
    double helper[3] = {1, 0, 0};
    if (fabs(u[0]) > 0.6 * sqrt(dot3(u, u))) {
        helper[0] = 0;
        helper[1] = 1;
    }
    n[0] = u[1] * helper[2] - u[2] * helper[1];
    n[1] = u[2] * helper[0] - u[0] * helper[2];
    n[2] = u[0] * helper[1] - u[1] * helper[0];
    double length = sqrt(dot3(n, n));
    if (length == 0.0) {
        n[0] = 0;
        n[1] = 0;
        n[2] = 1;
        return;
    }
    for (int i = 0; i < 3; ++i) {
        n[i] /= length;
    }
}

/* The closest points c1 on p1 + s d1 and c2 on p2 + t d2, s, t in [0, 1]
 * (Ericson, Real-Time Collision Detection, 5.1.9). */
static void closest_on_segments(const double *p1, const double *d1,
                                const double *p2, const double *d2,
                                double *c1, double *c2)
{
    const double tiny = 1e-24;
    double r[3] = {p1[0] - p2[0], p1[1] - p2[1], p1[2] - p2[2]};
    double a = dot3(d1, d1), e = dot3(d2, d2), f = dot3(d2, r);
    double s = 0.0, t = 0.0;
    if (a <= tiny && e <= tiny) {
        /* two points */
    } else if (a <= tiny) {
        t = clamp01(f / e);
    } else {
        double c = dot3(d1, r);
        if (e <= tiny) {
            s = clamp01(-c / a);
        } else {
            double b = dot3(d1, d2), denominator = a * e - b * b;
            s = denominator > 0.0 ? clamp01((b * f - c * e) / denominator)
                                  : 0.0;
            t = (b * s + f) / e;
            if (t < 0.0) {
                t = 0.0;
                s = clamp01(-c / a);
            } else if (t > 1.0) {
                t = 1.0;
                s = clamp01((b - c) / a);
            }
        }
    }
    for (int i = 0; i < 3; ++i) {
        c1[i] = p1[i] + s * d1[i];
        c2[i] = p2[i] + t * d2[i];
    }
}

/* Squared distance from p0 + t u (t in [lo, hi]) to the box |x_i| <= h_i,
 * on a piece where each coordinate keeps its side: minimised in closed
 * form; the best t into *t_best when it improves *best. */
static void box_piece(const double *p0, const double *u, const double *h,
                      double lo, double hi, double *best, double *t_best)
{
    double mid = 0.5 * (lo + hi), uu = 0.0, uw = 0.0;
    double w[3], side[3];
    for (int i = 0; i < 3; ++i) {
        double x = p0[i] + mid * u[i];
        side[i] = x > h[i] ? 1.0 : (x < -h[i] ? -1.0 : 0.0);
        w[i] = p0[i] - side[i] * h[i];
        if (side[i] != 0.0) {
            uu += u[i] * u[i];
            uw += u[i] * w[i];
        }
    }
    double t = uu > 0.0 ? -uw / uu : lo;
    t = t < lo ? lo : (t > hi ? hi : t);
    double g = 0.0;
    for (int i = 0; i < 3; ++i) {
        if (side[i] != 0.0) {
            double v = w[i] + t * u[i];
            g += v * v;
        }
    }
    if (g < *best) {
        *best = g;
        *t_best = t;
    }
}

/* The deepest point's signed distance max_i(|x_i| − h_i) at p0 + t u. */
static double box_depth(const double *p0, const double *u, const double *h,
                        double t)
{
    double deepest = -INFINITY;
    for (int i = 0; i < 3; ++i) {
        deepest = fmax(deepest, fabs(p0[i] + t * u[i]) - h[i]);
    }
    return deepest;
}

/* Segment p0 + t u, t in [0, 1] (the box's frame) against the box |x| <= h:
 * the segment's point c and the box's q nearest each other, the normal n
 * from the box toward the segment; returns the signed distance (the
 * deepest point's depth when they cross). */
static double segment_box(const double *p0, const double *u, const double *h,
                          double *c, double *q, double *n)
{
    /* The squared distance is convex and quadratic between the t where a
     * coordinate crosses a face's plane. */
    double breaks[8] = {0.0, 1.0};
    int count = 2;
    for (int i = 0; i < 3; ++i) {
        if (u[i] == 0.0) {
            continue;
        }
        for (int sign = -1; sign <= 1; sign += 2) {
            double t = (sign * h[i] - p0[i]) / u[i];
            if (t > 0.0 && t < 1.0) {
                breaks[count++] = t;
            }
        }
    }
    for (int i = 1; i < count; ++i) {  /* insertion sort of <= 8 values */
        for (int j = i; j > 0 && breaks[j] < breaks[j - 1]; --j) {
            double swap = breaks[j];
            breaks[j] = breaks[j - 1];
            breaks[j - 1] = swap;
        }
    }
    double best = INFINITY, t_best = 0.0;
    for (int i = 0; i + 1 < count; ++i) {
        box_piece(p0, u, h, breaks[i], breaks[i + 1], &best, &t_best);
    }
    if (sqrt(best) > 1e-12) {
        double length = sqrt(best);
        for (int i = 0; i < 3; ++i) {
            c[i] = p0[i] + t_best * u[i];
            q[i] = c[i] > h[i] ? h[i] : (c[i] < -h[i] ? -h[i] : c[i]);
            n[i] = (c[i] - q[i]) / length;
        }
        return length;
    }
    /* Crossing: the deepest point, where the convex piecewise-linear depth
     * is least: at an end or where two of ±x_i(t) − h_i meet. */
    double t_deep = 0.0, deepest = box_depth(p0, u, h, 0.0);
    double at_end = box_depth(p0, u, h, 1.0);
    if (at_end < deepest) {
        deepest = at_end;
        t_deep = 1.0;
    }
    for (int k = 0; k < 6; ++k) {
        for (int l = k + 1; l < 6; ++l) {
            int i = k / 2, j = l / 2;
            double si = k % 2 ? -1.0 : 1.0, sj = l % 2 ? -1.0 : 1.0;
            double slope = si * u[i] - sj * u[j];
            if (slope == 0.0) {
                continue;
            }
            double t = (sj * p0[j] - si * p0[i] + h[i] - h[j]) / slope;
            if (t > 0.0 && t < 1.0) {
                double depth = box_depth(p0, u, h, t);
                if (depth < deepest) {
                    deepest = depth;
                    t_deep = t;
                }
            }
        }
    }
    int face = 0;
    double most = -INFINITY;
    for (int i = 0; i < 3; ++i) {
        c[i] = p0[i] + t_deep * u[i];
        if (fabs(c[i]) - h[i] > most) {
            most = fabs(c[i]) - h[i];
            face = i;
        }
    }
    memcpy(q, c, 3 * sizeof(double));
    double sign = c[face] < 0.0 ? -1.0 : 1.0;
    q[face] = sign * h[face];
    n[0] = n[1] = n[2] = 0.0;
    n[face] = sign;
    return deepest;
}

/* Point x against the solid cylinder rho <= radius, |z| <= half (its frame):
 * the signed distance, the nearest surface point q and the outward normal
 * n there. */
static double point_cylinder(const double *x, double radius, double half,
                             double *q, double *n)
{
    double rho = hypot(x[0], x[1]);
    double radial[2] = {1.0, 0.0};
    if (rho > 0.0) {
        radial[0] = x[0] / rho;
        radial[1] = x[1] / rho;
    }
    double side = rho - radius, cap = fabs(x[2]) - half;
    double up = x[2] < 0.0 ? -1.0 : 1.0;
    if (side > 0.0 || cap > 0.0) {
        double r = fmin(rho, radius), z = fmax(-half, fmin(half, x[2]));
        q[0] = r * radial[0];
        q[1] = r * radial[1];
        q[2] = z;
        double d[3] = {x[0] - q[0], x[1] - q[1], x[2] - q[2]};
        double length = sqrt(dot3(d, d));
        for (int i = 0; i < 3; ++i) {
            n[i] = d[i] / length;
        }
        return length;
    }
    if (side > cap) {
        q[0] = radius * radial[0];
        q[1] = radius * radial[1];
        q[2] = x[2];
        n[0] = radial[0];
        n[1] = radial[1];
        n[2] = 0.0;
        return side;
    }
    q[0] = x[0];
    q[1] = x[1];
    q[2] = up * half;
    n[0] = n[1] = 0.0;
    n[2] = up;
    return cap;
}

/* Segment p0 + t u against the cylinder (its frame): the signed distance of
 * a point is convex along the segment; golden-section search for its
 * least value. */
static double segment_cylinder(const double *p0, const double *u,
                               double radius, double half, double *c,
                               double *q, double *n)
{
    const double ratio = 0.6180339887498949;
    double lo = 0.0, hi = 1.0, x[3];
    double t1 = hi - ratio * (hi - lo), t2 = lo + ratio * (hi - lo);
    double f1, f2;
    for (int i = 0; i < 3; ++i) {
        x[i] = p0[i] + t1 * u[i];
    }
    f1 = point_cylinder(x, radius, half, q, n);
    for (int i = 0; i < 3; ++i) {
        x[i] = p0[i] + t2 * u[i];
    }
    f2 = point_cylinder(x, radius, half, q, n);
    while (hi - lo > 1e-12) {
        if (f1 <= f2) {
            hi = t2;
            t2 = t1;
            f2 = f1;
            t1 = hi - ratio * (hi - lo);
            for (int i = 0; i < 3; ++i) {
                x[i] = p0[i] + t1 * u[i];
            }
            f1 = point_cylinder(x, radius, half, q, n);
        } else {
            lo = t1;
            t1 = t2;
            f1 = f2;
            t2 = lo + ratio * (hi - lo);
            for (int i = 0; i < 3; ++i) {
                x[i] = p0[i] + t2 * u[i];
            }
            f2 = point_cylinder(x, radius, half, q, n);
        }
    }
    double t = 0.5 * (lo + hi), best = INFINITY;
    const double candidates[3] = {0.0, t, 1.0};
    for (int k = 0; k < 3; ++k) {
        double qk[3], nk[3], xk[3];
        for (int i = 0; i < 3; ++i) {
            xk[i] = p0[i] + candidates[k] * u[i];
        }
        double f = point_cylinder(xk, radius, half, qk, nk);
        if (f < best) {
            best = f;
            memcpy(c, xk, sizeof xk);
            memcpy(q, qk, sizeof qk);
            memcpy(n, nk, sizeof nk);
        }
    }
    return best;
}

/* A shape posed in the world: X_WG and, for a sphere or capsule, its core
 * segment start + t·axis and radius. */
typedef struct {
    const double *values;  /* the SHAPE_VALUES row */
    double X[12];
    double start[3], axis[3];
    double radius;        /* of the core's ball; bounding radius otherwise */
    double bound;         /* a ball about X's origin enclosing the shape */
} Posed;

static void pose_shape(const double *values, const double (*body)[12],
                       Posed *s)
{
    s->values = values;
    int carrier = (int)values[0];
    if (carrier >= 0) {
        compose(body[carrier], values + 1, s->X);
    } else {
        memcpy(s->X, values + 1, sizeof s->X);
    }
    int kind = (int)values[13];
    double a = values[14], b = values[15], c = values[16];
    double half = kind == SHAPE_CAPSULE ? b : 0.0;
    for (int i = 0; i < 3; ++i) {
        s->axis[i] = 2.0 * half * s->X[3 * i + 2];
        s->start[i] = s->X[9 + i] - 0.5 * s->axis[i];
    }
    s->radius = a;
    s->bound = kind == SHAPE_BOX ? sqrt(a * a + b * b + c * c)
             : kind == SHAPE_CYLINDER ? hypot(a, b) : a + half;
}

/* The signed distance between A (a sphere or capsule) and B, its witness
 * points pa, pb (world) and the unit normal n from B toward A: pa − pb =
 * d n. */
static double signed_distance(const Posed *A, const Posed *B, double *pa,
                              double *pb, double *n)
{
    int kind = (int)B->values[13];
    double c[3], q[3], d;
    double rb = 0.0;
    if (kind == SHAPE_SPHERE || kind == SHAPE_CAPSULE) {
        closest_on_segments(A->start, A->axis, B->start, B->axis, c, q);
        double v[3] = {c[0] - q[0], c[1] - q[1], c[2] - q[2]};
        double length = sqrt(dot3(v, v));
        if (length > 1e-12) {
            for (int i = 0; i < 3; ++i) {
                n[i] = v[i] / length;
            }
        } else {  /* the cores meet: any direction across both */
            double across[3] = {
                A->axis[1] * B->axis[2] - A->axis[2] * B->axis[1],
                A->axis[2] * B->axis[0] - A->axis[0] * B->axis[2],
                A->axis[0] * B->axis[1] - A->axis[1] * B->axis[0]};
            if (dot3(across, across) > 1e-24) {
                double l = sqrt(dot3(across, across));
                for (int i = 0; i < 3; ++i) {
                    n[i] = across[i] / l;
                }
            } else {
                any_normal(dot3(A->axis, A->axis) > 0 ? A->axis : B->axis, n);
            }
        }
        rb = B->radius;
        d = length;
    } else {
        double p0[3], end[3], u[3], local_c[3], local_q[3], local_n[3];
        double finish[3] = {A->start[0] + A->axis[0], A->start[1] + A->axis[1],
                            A->start[2] + A->axis[2]};
        inverse_transform_point(B->X, A->start, p0);
        inverse_transform_point(B->X, finish, end);
        for (int i = 0; i < 3; ++i) {
            u[i] = end[i] - p0[i];
        }
        const double *v = B->values + 14;
        d = kind == SHAPE_BOX
            ? segment_box(p0, u, v, local_c, local_q, local_n)
            : segment_cylinder(p0, u, v[0], v[1], local_c, local_q, local_n);
        transform_point(B->X, local_c, c);
        transform_point(B->X, local_q, q);
        rotate(B->X, local_n, n);
    }
    for (int i = 0; i < 3; ++i) {
        pa[i] = c[i] - A->radius * n[i];
        pb[i] = q[i] + rb * n[i];
    }
    return d - A->radius - rb;
}

/* clearance_rows(chain, th, shapes, pairs, influence, safety, rate, vel,
 *                rows_out, witness_out) -> (count, violated, nearest)
 * chain: per joint of a serial chain (n × CHAIN_JOINT): the joint's parent
 * frame F in the previous joint's child body (the first: in the world), its
 * unit axis in F, and the child body in the joint's child frame M. shapes
 * (m × SHAPE_VALUES): the joint whose child body carries the shape (-1:
 * none moves it; then X is its pose in the world, else in that body),
 * kind (SHAPE_*), and its sizes (m): sphere radius; capsule radius and half
 * length (along z); box half sizes; cylinder radius and half length.
 * pairs (p × 2): shape indices, the first a sphere or capsule. For each
 * pair whose signed distance d (mm) is within influence, in order, a row of
 * rows_out (p × (n+1)): [−(d − safety) · rate, ∂ḋ/∂q̇] (mm/s, mm per rad),
 * ḋ = n̂ · (v_A − v_B) at the witness points, a point p on the child body of
 * joint j moving at Σ_{i ≤ j} a_i × (p − o_i) q̇_i; and a row of witness_out
 * (p × WITNESS_VALUES): [pair index, d, p_A, p_B] (mm, world). Returns the
 * row count, how many rows some joint moves (|row| > 1e-6) whose rate at
 * vel (n) is below the bound by more than 1e-9, the row of the least d and
 * that d (-1 and influence without rows; -1, 0, -1, NaN when an angle is
 * not finite). Where two shapes overlap, d is the depth of the deepest
 * point of A's core less its radius, which is never deeper than the
 * shapes' penetration depth (the two agree for two capsules). */
static PyObject *clearance_rows(PyObject *self, PyObject *const *args,
                                Py_ssize_t nargs)
{
    if (check_count(nargs, 10, "clearance_rows") < 0) {
        return NULL;
    }
    Buffer b[7] = {{{0}}};
    PyObject *result = NULL;
    Py_ssize_t chain_size = 0, shape_size = 0, pair_size = 0;
    double influence = PyFloat_AsDouble(args[4]);
    double safety = PyFloat_AsDouble(args[5]);
    double rate = PyFloat_AsDouble(args[6]);
    if (PyErr_Occurred()) {
        return NULL;
    }
    const double *chain = vector(args[0], &b[0], 0, -1, "chain", &chain_size);
    Py_ssize_t n = chain_size / CHAIN_JOINT;
    if (chain != NULL && (n < 1 || n > 16 || chain_size % CHAIN_JOINT)) {
        PyErr_Format(PyExc_ValueError, "chain: expected n x %d values, got "
                     "%zd", CHAIN_JOINT, chain_size);
        chain = NULL;
    }
    const double *th = chain ? vector(args[1], &b[1], 0, n, "th", NULL) : NULL;
    const double *shapes = th ? vector(args[2], &b[2], 0, -1, "shapes",
                                       &shape_size) : NULL;
    Py_ssize_t m = shape_size / SHAPE_VALUES;
    if (shapes != NULL && (m > 256 || shape_size % SHAPE_VALUES)) {
        PyErr_Format(PyExc_ValueError, "shapes: expected m x %d values "
                     "(m <= 256), got %zd", SHAPE_VALUES, shape_size);
        shapes = NULL;
    }
    const double *pairs = shapes ? vector(args[3], &b[3], 0, -1, "pairs",
                                          &pair_size) : NULL;
    Py_ssize_t k = pair_size / 2;
    if (pairs != NULL && pair_size % 2) {
        PyErr_SetString(PyExc_ValueError, "pairs: expected p x 2 values");
        pairs = NULL;
    }
    for (Py_ssize_t i = 0; pairs != NULL && i < m; ++i) {
        const double *s = shapes + i * SHAPE_VALUES;
        if (s[0] >= (double)n || s[13] < SHAPE_SPHERE ||
            s[13] > SHAPE_CYLINDER) {
            PyErr_Format(PyExc_ValueError, "shapes: row %zd: carrier or kind "
                         "out of range", i);
            pairs = NULL;
        }
    }
    for (Py_ssize_t i = 0; pairs != NULL && i < k; ++i) {
        const double *pair = pairs + 2 * i;
        int in_range = pair[0] >= 0 && pair[0] < (double)m && pair[1] >= 0 &&
                       pair[1] < (double)m;
        int kind_a = in_range ? (int)shapes[(Py_ssize_t)pair[0] *
                                            SHAPE_VALUES + 13] : -1;
        if (kind_a != SHAPE_SPHERE && kind_a != SHAPE_CAPSULE) {
            PyErr_Format(PyExc_ValueError, "pairs: pair %zd: a shape index "
                         "out of range, or its first not a sphere or "
                         "capsule", i);
            pairs = NULL;
        }
    }
    const double *vel = pairs ? vector(args[7], &b[4], 0, n, "vel", NULL)
                              : NULL;
    double *rows = vel ? vector(args[8], &b[5], 1, k * (n + 1), "rows_out",
                                NULL) : NULL;
    double *witness = rows ? vector(args[9], &b[6], 1, k * WITNESS_VALUES,
                                    "witness_out", NULL) : NULL;
    Posed *posed = witness ? malloc((size_t)(m > 0 ? m : 1) * sizeof *posed)
                           : NULL;
    if (witness != NULL && posed == NULL) {
        PyErr_NoMemory();
    }
    int finite = 1;
    for (Py_ssize_t j = 0; posed != NULL && j < n; ++j) {
        finite = finite && isfinite(th[j]);
    }
    if (posed != NULL && !finite) {
        result = Py_BuildValue("(iiid)", -1, 0, -1, NAN);
        free(posed);
        posed = NULL;
    }
    if (posed != NULL) {
        double body[16][12], axis[16][3], origin[16][3];
        double parent[12] = {1, 0, 0, 0, 1, 0, 0, 0, 1, 0, 0, 0};
        for (Py_ssize_t j = 0; j < n; ++j) {
            const double *joint = chain + j * CHAIN_JOINT;
            const double *u = joint + 12;
            double F[12], M[12], R[9];
            compose(parent, joint, F);
            /* Rodrigues: R = I + sin q K + (1 − cos q) K², K = [u]×. */
            double s = sin(th[j]), c = 1.0 - cos(th[j]);
            double K[9] = {0, -u[2], u[1], u[2], 0, -u[0], -u[1], u[0], 0};
            for (int r = 0; r < 3; ++r) {
                for (int q = 0; q < 3; ++q) {
                    double K2 = K[3 * r] * K[q] + K[3 * r + 1] * K[3 + q] +
                                K[3 * r + 2] * K[6 + q];
                    R[3 * r + q] = (r == q) + s * K[3 * r + q] + c * K2;
                }
            }
            for (int r = 0; r < 3; ++r) {
                for (int q = 0; q < 3; ++q) {
                    M[3 * r + q] = F[3 * r] * R[q] + F[3 * r + 1] * R[3 + q] +
                                   F[3 * r + 2] * R[6 + q];
                }
                M[9 + r] = F[9 + r];
                axis[j][r] = F[3 * r] * u[0] + F[3 * r + 1] * u[1] +
                             F[3 * r + 2] * u[2];
                origin[j][r] = F[9 + r];
            }
            compose(M, joint + 15, body[j]);
            memcpy(parent, body[j], sizeof parent);
        }
        for (Py_ssize_t i = 0; i < m; ++i) {
            pose_shape(shapes + i * SHAPE_VALUES,
                       (const double (*)[12])body, &posed[i]);
        }
        const double reach = influence / 1000.0;
        long count = 0, violated = 0, nearest_row = -1;
        double nearest = INFINITY;
        for (Py_ssize_t i = 0; i < k; ++i) {
            const Posed *A = &posed[(Py_ssize_t)pairs[2 * i]];
            const Posed *B = &posed[(Py_ssize_t)pairs[2 * i + 1]];
            /* Enclosing balls farther apart than the influence distance:
             * the pair is not within it. */
            double centre_a[3] = {A->start[0] + 0.5 * A->axis[0],
                                  A->start[1] + 0.5 * A->axis[1],
                                  A->start[2] + 0.5 * A->axis[2]};
            double gap[3] = {centre_a[0] - B->X[9], centre_a[1] - B->X[10],
                             centre_a[2] - B->X[11]};
            if (sqrt(dot3(gap, gap)) - A->bound - B->bound > reach) {
                continue;
            }
            int kind_b = (int)B->values[13];
            if (kind_b == SHAPE_BOX || kind_b == SHAPE_CYLINDER) {
                /* Tighter for a box or cylinder: A's ball against the
                 * shape's slabs in its own frame. */
                double c[3];
                const double *h = B->values + 14;
                inverse_transform_point(B->X, centre_a, c);
                double outside = kind_b == SHAPE_BOX
                    ? fmax(fmax(fabs(c[0]) - h[0], fabs(c[1]) - h[1]),
                           fabs(c[2]) - h[2])
                    : fmax(hypot(c[0], c[1]) - h[0], fabs(c[2]) - h[1]);
                if (outside - A->bound > reach) {
                    continue;
                }
            }
            double pa[3], pb[3], normal[3];
            double d = 1000.0 * signed_distance(A, B, pa, pb, normal);
            if (!(d <= influence)) {
                continue;
            }
            double *w = witness + count * WITNESS_VALUES;
            w[0] = (double)i;
            w[1] = d;
            for (int r = 0; r < 3; ++r) {
                w[2 + r] = 1000.0 * pa[r];
                w[5 + r] = 1000.0 * pb[r];
            }
            double *row = rows + count * (n + 1);
            memset(row, 0, (size_t)(n + 1) * sizeof(double));
            row[0] = -(d - safety) * rate;
            const Posed *sides[2] = {A, B};
            const double *points[2] = {pa, pb};
            for (int side = 0; side < 2; ++side) {
                Py_ssize_t last = (Py_ssize_t)sides[side]->values[0];
                double sign = side == 0 ? 1000.0 : -1000.0;
                const double *p = points[side];
                for (Py_ssize_t j = 0; j <= last; ++j) {
                    /* n̂ · (a × r) */
                    double r0 = p[0] - origin[j][0], r1 = p[1] - origin[j][1],
                           r2 = p[2] - origin[j][2];
                    const double *a = axis[j];
                    row[1 + j] += sign * (normal[0] * (a[1] * r2 - a[2] * r1) +
                                          normal[1] * (a[2] * r0 - a[0] * r2) +
                                          normal[2] * (a[0] * r1 - a[1] * r0));
                }
            }
            double largest = 0.0, rate_now = 0.0;
            for (Py_ssize_t j = 0; j < n; ++j) {
                largest = fmax(largest, fabs(row[1 + j]));
                rate_now += row[1 + j] * vel[j];
            }
            violated += largest > 1e-6 && rate_now < row[0] - 1e-9;
            if (d < nearest) {
                nearest = d;
                nearest_row = count;
            }
            ++count;
        }
        result = Py_BuildValue("(llld)", count, violated, nearest_row,
                               nearest_row < 0 ? influence : nearest);
        free(posed);
    }
    release(b, 7);
    return result;
}

/* ------------------------------------------------------------------------ */
/* The force loop: ft_cond's and force_ctrl's steps, task-frame rows.        */

/* ft_cond's layouts (wrench_conditioner.py): memory = bias (6), filtered
 * (6); params = mass, com (3, m), filter_hz, deadband_n, deadband_nm,
 * timeout_s, tare_at_s (< 0: none). */
enum { FT_OK = 0, FT_STALE = 1, FT_NOT_FINITE = 2, FT_TARING = 3 };
#define FT_MEMORY 12
#define FT_PARAMS 9
static const double STANDARD_GRAVITY = 9.81; /* Drake's default, m/s² */

static void cross3(const double *a, const double *b, double *out)
{
    double c[3] = {a[1] * b[2] - a[2] * b[1], a[2] * b[0] - a[0] * b[2],
                   a[0] * b[1] - a[1] * b[0]};
    memcpy(out, c, sizeof c);
}

/* out = a b, 3 × 3 row-major. */
static void multiply3(const double *a, const double *b, double *out)
{
    double m[9];
    for (int r = 0; r < 3; ++r) {
        for (int c = 0; c < 3; ++c) {
            m[3 * r + c] = a[3 * r] * b[c] + a[3 * r + 1] * b[3 + c] +
                           a[3 * r + 2] * b[6 + c];
        }
    }
    memcpy(out, m, sizeof m);
}

/* The tool's weight on the sensor (6, sensor frame S): mass at com (S),
 * R_WS = R_WT R_TS. */
static void gravity_wrench(const double *params, const double *R_WT,
                           const double *R_TS, double *out)
{
    double mass = params[0];
    for (int j = 0; j < 3; ++j) {
        /* F_S = R_WSᵀ (0, 0, −g m): the world z row of R_WS. */
        out[j] = -STANDARD_GRAVITY * mass *
                 (R_WT[6] * R_TS[j] + R_WT[7] * R_TS[3 + j] +
                  R_WT[8] * R_TS[6 + j]);
    }
    cross3(params + 1, out, out + 3);
}

/* ft_cond's step from the reading raw: memory (in place), the status, the
 * compensated reading (held while stale or taring) and the wrench (the
 * filtered one through the deadband, zero unless OK). */
static void condition(const double *raw, double age, double t, double period,
                      const double *frame, const double *R_TS,
                      const double *p, double *memory, double *status,
                      double *compensated, double *wrench)
{
    double *bias = memory, *filtered = memory + 6;
    double timeout = p[7], tare_at = p[8], filter_hz = p[4];
    if (!all_finite_values(raw, 6)) {
        *status = FT_NOT_FINITE;
        memcpy(compensated, raw, 6 * sizeof(double));
    } else if (age > timeout) {
        *status = FT_STALE;
    } else {
        double gravity[6];
        gravity_wrench(p, frame, R_TS, gravity);
        if (tare_at >= 0 && fabs(t - tare_at) < 0.5 * period) {
            for (int j = 0; j < 6; ++j) {
                bias[j] = raw[j] - gravity[j];
            }
        }
        if (tare_at >= 0 && t < tare_at - 0.5 * period) {
            *status = FT_TARING;
        } else {
            /* A fresh start after a gap keeps no memory of old readings. */
            int fresh = *status != FT_OK || filter_hz == 0.0;
            double alpha = 1.0 - exp(-6.283185307179586 * filter_hz * period);
            for (int j = 0; j < 6; ++j) {
                compensated[j] = raw[j] - bias[j] - gravity[j];
                filtered[j] = fresh ? compensated[j]
                    : filtered[j] + alpha * (compensated[j] - filtered[j]);
            }
            *status = FT_OK;
        }
    }
    for (int j = 0; j < 6; ++j) {
        double shrunk = fabs(filtered[j]) - (j < 3 ? p[5] : p[6]);
        wrench[j] = *status != FT_OK || shrunk <= 0.0 ? 0.0
                    : copysign(shrunk, filtered[j]);
    }
}

/* wrench_step(raw, age, t, period, frame, R_TS, params, memory, status,
 * compensated, wrench): ft_cond's periodic update, each state group
 * written in place (the Python docstring says what). */
static PyObject *wrench_step(PyObject *self, PyObject *const *args,
                             Py_ssize_t nargs)
{
    if (check_count(nargs, 11, "wrench_step") < 0) {
        return NULL;
    }
    Buffer b[8] = {{{0}}};
    PyObject *result = NULL;
    const double *raw = vector(args[0], &b[0], 0, 6, "wrench", NULL);
    double age = raw ? PyFloat_AsDouble(args[1]) : 0.0;
    double t = raw ? PyFloat_AsDouble(args[2]) : 0.0;
    double period = raw ? PyFloat_AsDouble(args[3]) : 0.0;
    const double *frame = raw && !PyErr_Occurred()
        ? vector(args[4], &b[1], 0, 12, "frame", NULL) : NULL;
    const double *R_TS = frame ? vector(args[5], &b[2], 0, 9, "R_TS", NULL)
                               : NULL;
    const double *p = R_TS ? vector(args[6], &b[3], 0, FT_PARAMS, "params",
                                    NULL) : NULL;
    double *memory = p ? vector(args[7], &b[4], 1, FT_MEMORY, "memory", NULL)
                       : NULL;
    double *status = memory ? vector(args[8], &b[5], 1, 1, "status", NULL)
                            : NULL;
    double *compensated = status
        ? vector(args[9], &b[6], 1, 6, "compensated", NULL) : NULL;
    double *wrench = compensated
        ? vector(args[10], &b[7], 1, 6, "wrench_out", NULL) : NULL;
    if (wrench != NULL) {
        condition(raw, age, t, period, frame, R_TS, p, memory, status,
                  compensated, wrench);
        Py_INCREF(Py_None);
        result = Py_None;
    }
    release(b, 8);
    return result;
}

/* force_ctrl's layouts (admittance_controller.py): params = mass (6),
 * damping (6), stiffness (6), reference (6), max speed (mm/s), max angular
 * speed, max acceleration (mm/s²), max angular acceleration, approach axis
 * (< 0: none), its sign, approach speed (mm/s), contact force (N); memory =
 * v (6, m/s and rad/s, control frame), anchor (12), anchored. */
#define AD_PARAMS 32
#define AD_MEMORY 19

/* The sensor's wrench (6, about the flange origin, frame S) about the tool
 * point, in the control frame (R_CS = R_TS in the tool frame, R_WT R_TS in
 * the world's). */
static void control_wrench(const double *wrench_S, const double *frame,
                           const double *R_TS, const double *p_ST,
                           int tool_frame, double *out)
{
    double torque_T[3], moment[3], R_CS[9];
    cross3(p_ST, wrench_S, moment);
    for (int j = 0; j < 3; ++j) {
        torque_T[j] = wrench_S[3 + j] - moment[j];
    }
    if (tool_frame) {
        memcpy(R_CS, R_TS, sizeof R_CS);
    } else {
        multiply3(frame, R_TS, R_CS);
    }
    for (int r = 0; r < 3; ++r) {
        out[r] = out[3 + r] = 0.0;
        for (int k = 0; k < 3; ++k) {
            out[r] += R_CS[3 * r + k] * wrench_S[k];
            out[3 + r] += R_CS[3 * r + k] * torque_T[k];
        }
    }
}

/* v (3) scaled down to |v| <= limit. */
static void cap_norm(double *v, double limit)
{
    double norm = sqrt(v[0] * v[0] + v[1] * v[1] + v[2] * v[2]);
    if (norm > limit) {
        for (int j = 0; j < 3; ++j) {
            v[j] *= limit / norm;
        }
    }
}

/* The displacement (6: m, and the rotation vector) of the hand frame from
 * the anchor, in the axes of R_WC. */
static void displacement(const double *frame, const double *anchor,
                         const double *R_WC, double *x)
{
    double R[9], w[3];
    for (int r = 0; r < 3; ++r) {
        for (int c = 0; c < 3; ++c) {
            /* R = R_WT R_WAᵀ */
            R[3 * r + c] = frame[3 * r] * anchor[3 * c] +
                           frame[3 * r + 1] * anchor[3 * c + 1] +
                           frame[3 * r + 2] * anchor[3 * c + 2];
        }
    }
    rotation_log(R, w);
    for (int r = 0; r < 3; ++r) {
        x[r] = x[3 + r] = 0.0;
        for (int k = 0; k < 3; ++k) {
            x[r] += R_WC[3 * k + r] * (frame[9 + k] - anchor[9 + k]) / 1000.0;
            x[3 + r] += R_WC[3 * k + r] * w[k];
        }
    }
}

/* The admittance's velocity over one step, the wrench F_C and the
 * displacement x held: exact for M dv/dt + D v = F − F_ref − K x, then the
 * approach (contact latched at t), the acceleration caps and the speed
 * caps. */
static void admittance_velocity(const double *p, const double *F,
                                const double *x, double dt, double t,
                                double *v, double *contact_time)
{
    double v_new[6];
    for (int j = 0; j < 6; ++j) {
        double M = p[j], D = p[6 + j], K = p[12 + j];
        double steady = (F[j] - p[18 + j] - K * x[j]) / D;
        v_new[j] = steady + (v[j] - steady) * exp(-dt * D / M);
    }
    int axis = (int)p[28];
    if (axis >= 0 && isnan(*contact_time)) {
        double sign = p[29];
        /* The surface pushes back against the pressing direction. */
        if (-sign * F[axis] >= p[31]) {
            *contact_time = t;
        } else {
            v_new[axis] = sign * p[30] / 1000.0;
        }
    }
    for (int block = 0; block < 2; ++block) {
        double change[3];
        for (int j = 0; j < 3; ++j) {
            change[j] = v_new[3 * block + j] - v[3 * block + j];
        }
        cap_norm(change, (block ? p[27] : p[26] / 1000.0) * dt);
        for (int j = 0; j < 3; ++j) {
            v[3 * block + j] += change[j];
        }
        cap_norm(v + 3 * block, block ? p[25] : p[24] / 1000.0);
    }
}

/* admittance_step(wrench, status, frame, R_TS, p_ST, params, tool_frame,
 * period, t, memory, contact_time, vel): force_ctrl's periodic update, each
 * state group written in place; vel = [R_WC v (mm/s); R_WC ω]. */
static PyObject *admittance_step(PyObject *self, PyObject *const *args,
                                 Py_ssize_t nargs)
{
    if (check_count(nargs, 12, "admittance_step") < 0) {
        return NULL;
    }
    Buffer b[8] = {{{0}}};
    PyObject *result = NULL;
    const double *wrench = vector(args[0], &b[0], 0, 6, "wrench", NULL);
    double status = wrench ? PyFloat_AsDouble(args[1]) : 0.0;
    const double *frame = wrench && !PyErr_Occurred()
        ? vector(args[2], &b[1], 0, 12, "frame", NULL) : NULL;
    const double *R_TS = frame ? vector(args[3], &b[2], 0, 9, "R_TS", NULL)
                               : NULL;
    const double *p_ST = R_TS ? vector(args[4], &b[3], 0, 3, "p_ST", NULL)
                              : NULL;
    const double *p = p_ST ? vector(args[5], &b[4], 0, AD_PARAMS, "params",
                                    NULL) : NULL;
    int tool_frame = p ? PyObject_IsTrue(args[6]) : 0;
    double dt = p ? PyFloat_AsDouble(args[7]) : 0.0;
    double t = p ? PyFloat_AsDouble(args[8]) : 0.0;
    double *memory = p && !PyErr_Occurred()
        ? vector(args[9], &b[5], 1, AD_MEMORY, "memory", NULL) : NULL;
    double *contact_time = memory
        ? vector(args[10], &b[6], 1, 1, "contact_time", NULL) : NULL;
    double *vel = contact_time ? vector(args[11], &b[7], 1, 6, "vel", NULL)
                               : NULL;
    if (vel == NULL) {
        goto done;
    }
    static const double identity[9] = {1, 0, 0, 0, 1, 0, 0, 0, 1};
    const double *R_WC = tool_frame ? frame : identity;
    double *v = memory, *anchor = memory + 6;
    if (status != FT_OK) {
        memset(v, 0, 6 * sizeof(double));
    } else {
        if (memory[18] == 0.0) {
            memcpy(anchor, frame, 12 * sizeof(double));
            memory[18] = 1.0;
        }
        double F[6], x[6];
        displacement(frame, anchor, R_WC, x);
        control_wrench(wrench, frame, R_TS, p_ST, tool_frame, F);
        admittance_velocity(p, F, x, dt, t, v, contact_time);
    }
    for (int r = 0; r < 3; ++r) {
        vel[r] = vel[3 + r] = 0.0;
        for (int k = 0; k < 3; ++k) {
            vel[r] += R_WC[3 * r + k] * v[k] * 1000.0;
            vel[3 + r] += R_WC[3 * r + k] * v[3 + k];
        }
    }
    Py_INCREF(Py_None);
    result = Py_None;
done:
    release(b, 8);
    return result;
}

/* stop_step(wrench, limits, t, state): force_stop's periodic update in
 * place on state = [reason, when, value]: while running (reason 0), a
 * force |F| above limits[0] latches reason 1, a torque |τ| above limits[1]
 * reason 2 (a reading that is not finite compares false: no stop). */
static PyObject *stop_step(PyObject *self, PyObject *const *args,
                           Py_ssize_t nargs)
{
    if (check_count(nargs, 4, "stop_step") < 0) {
        return NULL;
    }
    Buffer b[3] = {{{0}}};
    PyObject *result = NULL;
    const double *w = vector(args[0], &b[0], 0, 6, "wrench", NULL);
    const double *limits = w ? vector(args[1], &b[1], 0, 2, "limits", NULL)
                             : NULL;
    double t = limits ? PyFloat_AsDouble(args[2]) : 0.0;
    double *state = limits && !PyErr_Occurred()
        ? vector(args[3], &b[2], 1, 3, "state", NULL) : NULL;
    if (state != NULL) {
        double force = sqrt(w[0] * w[0] + w[1] * w[1] + w[2] * w[2]);
        double torque = sqrt(w[3] * w[3] + w[4] * w[4] + w[5] * w[5]);
        if (state[0] == 0.0 && force > limits[0]) {
            state[0] = 1.0, state[1] = t, state[2] = force;
        } else if (state[0] == 0.0 && torque > limits[1]) {
            state[0] = 2.0, state[1] = t, state[2] = torque;
        }
        Py_INCREF(Py_None);
        result = Py_None;
    }
    release(b, 3);
    return result;
}

/* task_frame_rows(y_jacob, frame, out): the 6 rows [b_i, A_i] (8 columns)
 * of a world-frame hand sequence in the axes of frame's rotation R_WC
 * (R_WCᵀ on the linear rows and on the angular rows). */
static PyObject *task_frame_rows(PyObject *self, PyObject *const *args,
                                 Py_ssize_t nargs)
{
    if (check_count(nargs, 3, "task_frame_rows") < 0) {
        return NULL;
    }
    Buffer b[3] = {{{0}}};
    PyObject *result = NULL;
    const double *in = vector(args[0], &b[0], 0, 48, "y_jacob", NULL);
    const double *R = in ? vector(args[1], &b[1], 0, 12, "frame", NULL)
                         : NULL;
    double *out = R ? vector(args[2], &b[2], 1, 48, "out", NULL) : NULL;
    if (out != NULL) {
        double rows[48];
        for (int block = 0; block < 2; ++block) {
            for (int r = 0; r < 3; ++r) {
                for (int c = 0; c < 8; ++c) {
                    double sum = 0.0;
                    for (int k = 0; k < 3; ++k) {
                        sum += R[3 * k + r] * in[(3 * block + k) * 8 + c];
                    }
                    rows[(3 * block + r) * 8 + c] = sum;
                }
            }
        }
        memcpy(out, rows, sizeof rows);
        Py_INCREF(Py_None);
        result = Py_None;
    }
    release(b, 3);
    return result;
}

/* predicate(values) -> bool, for one vector argument. */
static PyObject *test_values(PyObject *const *args, Py_ssize_t nargs,
                             const char *name,
                             int (*predicate)(const double *, Py_ssize_t))
{
    if (check_count(nargs, 1, name) < 0) {
        return NULL;
    }
    Buffer b[1] = {{{0}}};
    Py_ssize_t n = 0;
    const double *x = vector(args[0], &b[0], 0, -1, "values", &n);
    PyObject *result = x ? PyBool_FromLong(predicate(x, n)) : NULL;
    release(b, 1);
    return result;
}

static PyObject *all_finite(PyObject *self, PyObject *const *args,
                            Py_ssize_t nargs)
{
    return test_values(args, nargs, "all_finite", all_finite_values);
}

static PyObject *any_nonzero(PyObject *self, PyObject *const *args,
                             Py_ssize_t nargs)
{
    return test_values(args, nargs, "any_nonzero", any_nonzero_values);
}

static PyMethodDef methods[] = {
    {"any_nonzero", (PyCFunction)(void (*)(void))any_nonzero, METH_FASTCALL,
     "any_nonzero(values) -> True if a value is not zero."},
    {"all_finite", (PyCFunction)(void (*)(void))all_finite, METH_FASTCALL,
     "all_finite(values) -> True if every value is finite."},
    {"frame_control", (PyCFunction)(void (*)(void))frame_control,
     METH_FASTCALL,
     "frame_control(ref, cur, params, tolerance, vel_out) -> state"},
    {"compose_frame", (PyCFunction)(void (*)(void))compose_frame,
     METH_FASTCALL, "compose_frame(T, frame_in, out): out = T o frame_in."},
    {"jacobian_rows", (PyCFunction)(void (*)(void))jacobian_rows,
     METH_FASTCALL, "jacobian_rows(T, vel, jacob, out)"},
    {"tool_kinematics", (PyCFunction)(void (*)(void))tool_kinematics,
     METH_FASTCALL, "tool_kinematics(X_BF, J_BT, tool, frame_out, jacob_out)"},
    {"weight_rows", (PyCFunction)(void (*)(void))weight_rows, METH_FASTCALL,
     "weight_rows(out, first_row, columns, weights, rows_in)"},
    {"integrate_joints", (PyCFunction)(void (*)(void))integrate_joints,
     METH_FASTCALL, "integrate_joints(q, v_applied, vel, q_max, v_max, a_max, dt, q_next, "
     "v_next)"},
    {"jinv_solve", (PyCFunction)(void (*)(void))jinv_solve, METH_FASTCALL,
     "jinv_solve(table, row_scale, inverse_limits, inverse_threshold_sq, "
     "max_damping_sq, primary_rows, qdot_out, spectrum_out, th, "
     "position_limits, limit_time_constant) -> (scale, count, clamped)"},
    {"clearance_rows", (PyCFunction)(void (*)(void))clearance_rows,
     METH_FASTCALL,
     "clearance_rows(chain, th, shapes, pairs, influence, safety, rate, vel, "
     "rows_out, witness_out) -> (count, violated, nearest, min_distance)"},
    {"wrench_step", (PyCFunction)(void (*)(void))wrench_step, METH_FASTCALL,
     "wrench_step(wrench, age, t, period, frame, R_TS, params, memory, "
     "status, compensated, wrench_out)"},
    {"admittance_step", (PyCFunction)(void (*)(void))admittance_step,
     METH_FASTCALL,
     "admittance_step(wrench, status, frame, R_TS, p_ST, params, "
     "tool_frame, period, t, memory, contact_time, vel)"},
    {"stop_step", (PyCFunction)(void (*)(void))stop_step, METH_FASTCALL,
     "stop_step(wrench, limits, t, state)"},
    {"task_frame_rows", (PyCFunction)(void (*)(void))task_frame_rows,
     METH_FASTCALL, "task_frame_rows(y_jacob, frame, out)"},
    {NULL, NULL, 0, NULL},
};

static struct PyModuleDef module = {
    PyModuleDef_HEAD_INIT, "pa10drake._kernels",
    "The per-step arithmetic of the RMRC systems, compiled.", -1, methods,
};

PyMODINIT_FUNC PyInit__kernels(void)
{
    return PyModule_Create(&module);
}
