/* The collision guard's constraint rows (clearance_rows): the serial chain's
 * joint frames at the angles, every shape posed, and for each checked pair
 * within the influence distance its signed distance, witness points and the
 * velocity-damper row on its rate, ḋ = n̂ · (v_A − v_B) at the witness
 * points. Lengths arrive in metres (Drake's) and leave in mm.
 *
 * Tested by tests/test_kernels.py::
 * test_clearance_rows_against_sampling_drake_and_its_jacobians (rows against
 * Drake's Jacobians of the witness points, the counts, the nearest pair) and
 * test_kernels_refuse_wrong_buffers_by_name (the refusals, non-finite
 * angles), and by tests/test_collision.py (the guard in closed loop: the
 * tool above the table, the wrist and elbow stopped at the safety distance,
 * random worlds). */

#include "arguments.h"
#include "distance.h"
#include "frames.h"
#include "methods.h"

#include <math.h>
#include <stdlib.h>
#include <string.h>

enum {
    CHAIN_JOINT = 27,   /* X_PF (12), axis in F (3), X_MC (12) */
    MAX_JOINTS = 16,
    MAX_SHAPES = 256,
    WITNESS_VALUES = 8, /* pair, d, p_A (3), p_B (3) */
};

/* clearance_rows' checked arguments. */
typedef struct {
    const double *chain, *th, *shapes, *pairs, *vel;
    double *rows, *witness;
    Py_ssize_t n, m, k;  /* joints, shapes, pairs */
    double influence, safety, rate;
} Clearance;

/* The chain at the angles: per joint, its child body's pose in the world,
 * and its axis and origin (world). */
typedef struct {
    double body[MAX_JOINTS][12], axis[MAX_JOINTS][3], origin[MAX_JOINTS][3];
} Chain;

/* The shapes' carriers and kinds in range, and each pair's shapes in range
 * with a sphere or capsule first; NULL (and an error) otherwise. */
static const double *checked_pairs(const Clearance *c)
{
    for (Py_ssize_t i = 0; i < c->m; ++i) {
        const double *s = c->shapes + i * SHAPE_VALUES;
        if (s[0] >= (double)c->n || s[13] < SHAPE_SPHERE ||
            s[13] > SHAPE_CYLINDER) {
            PyErr_Format(PyExc_ValueError, "shapes: row %zd: carrier or kind "
                         "out of range", i);
            return NULL;
        }
    }
    for (Py_ssize_t i = 0; i < c->k; ++i) {
        const double *pair = c->pairs + 2 * i;
        int in_range = pair[0] >= 0 && pair[0] < (double)c->m &&
                       pair[1] >= 0 && pair[1] < (double)c->m;
        int kind_a = in_range ? (int)c->shapes[(Py_ssize_t)pair[0] *
                                               SHAPE_VALUES + 13] : -1;
        if (kind_a != SHAPE_SPHERE && kind_a != SHAPE_CAPSULE) {
            PyErr_Format(PyExc_ValueError, "pairs: pair %zd: a shape index "
                         "out of range, or its first not a sphere or "
                         "capsule", i);
            return NULL;
        }
    }
    return c->pairs;
}

/* The arguments into c, each refused by name; -1 and an error otherwise. */
static int read_arguments(PyObject *const *args, Buffer *b, Clearance *c)
{
    Py_ssize_t chain_size = 0, shape_size = 0, pair_size = 0;
    c->chain = vector(args[0], &b[0], 0, -1, "chain", &chain_size);
    c->n = chain_size / CHAIN_JOINT;
    if (c->chain != NULL && (c->n < 1 || c->n > MAX_JOINTS ||
                             chain_size % CHAIN_JOINT)) {
        PyErr_Format(PyExc_ValueError, "chain: expected n x %d values, got "
                     "%zd", CHAIN_JOINT, chain_size);
        return -1;
    }
    c->th = c->chain ? vector(args[1], &b[1], 0, c->n, "th", NULL) : NULL;
    c->shapes = c->th ? vector(args[2], &b[2], 0, -1, "shapes", &shape_size)
                      : NULL;
    c->m = shape_size / SHAPE_VALUES;
    if (c->shapes != NULL && (c->m > MAX_SHAPES ||
                              shape_size % SHAPE_VALUES)) {
        PyErr_Format(PyExc_ValueError, "shapes: expected m x %d values "
                     "(m <= %d), got %zd", SHAPE_VALUES, MAX_SHAPES,
                     shape_size);
        return -1;
    }
    c->pairs = c->shapes ? vector(args[3], &b[3], 0, -1, "pairs", &pair_size)
                         : NULL;
    c->k = pair_size / 2;
    if (c->pairs != NULL && pair_size % 2) {
        PyErr_SetString(PyExc_ValueError, "pairs: expected p x 2 values");
        return -1;
    }
    const double *pairs = c->pairs ? checked_pairs(c) : NULL;
    c->vel = pairs ? vector(args[7], &b[4], 0, c->n, "vel", NULL) : NULL;
    c->rows = c->vel ? vector(args[8], &b[5], 1, c->k * (c->n + 1),
                              "rows_out", NULL) : NULL;
    c->witness = c->rows ? vector(args[9], &b[6], 1, c->k * WITNESS_VALUES,
                                  "witness_out", NULL) : NULL;
    return c->witness ? 0 : -1;
}

/* Each joint's frames at angle th[j]: F = parent ∘ X_PF, the child body
 * F ∘ R(u, q) ∘ X_MC; the axis and origin in the world from F. */
static void chain_kinematics(const double *chain, const double *th,
                             Py_ssize_t n, Chain *out)
{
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
            out->axis[j][r] = F[3 * r] * u[0] + F[3 * r + 1] * u[1] +
                              F[3 * r + 2] * u[2];
            out->origin[j][r] = F[9 + r];
        }
        compose(M, joint + 15, out->body[j]);
        memcpy(parent, out->body[j], sizeof parent);
    }
}

/* True when A and B are surely farther apart than reach (m): their
 * enclosing balls, and for a box or cylinder (tighter) A's ball against the
 * shape's slabs in its own frame. */
static int beyond_reach(const Posed *A, const Posed *B, double reach)
{
    double centre_a[3] = {A->start[0] + 0.5 * A->axis[0],
                          A->start[1] + 0.5 * A->axis[1],
                          A->start[2] + 0.5 * A->axis[2]};
    double gap[3] = {centre_a[0] - B->X[9], centre_a[1] - B->X[10],
                     centre_a[2] - B->X[11]};
    if (sqrt(dot3(gap, gap)) - A->bound - B->bound > reach) {
        return 1;
    }
    int kind_b = (int)B->values[13];
    if (kind_b != SHAPE_BOX && kind_b != SHAPE_CYLINDER) {
        return 0;
    }
    double c[3];
    const double *h = B->values + 14;
    inverse_transform_point(B->X, centre_a, c);
    double outside = kind_b == SHAPE_BOX
        ? fmax(fmax(fabs(c[0]) - h[0], fabs(c[1]) - h[1]), fabs(c[2]) - h[2])
        : fmax(hypot(c[0], c[1]) - h[0], fabs(c[2]) - h[1]);
    return outside - A->bound > reach;
}

/* The damper row [−(d − safety) · rate, ∂ḋ/∂q̇] (mm/s, mm per rad) of a
 * pair d (mm) apart: a witness point p on the child body of joint j moves
 * at Σ_{i ≤ j} a_i × (p − o_i) q̇_i, so joint i adds n̂ · (a_i × r). */
static void damper_row(const Clearance *c, const Chain *chain,
                       const Posed *A, const Posed *B, const double *pa,
                       const double *pb, const double *normal, double d,
                       double *row)
{
    memset(row, 0, (size_t)(c->n + 1) * sizeof(double));
    row[0] = -(d - c->safety) * c->rate;
    const Posed *sides[2] = {A, B};
    const double *points[2] = {pa, pb};
    for (int side = 0; side < 2; ++side) {
        Py_ssize_t last = (Py_ssize_t)sides[side]->values[0];
        double sign = side == 0 ? 1000.0 : -1000.0;
        const double *p = points[side];
        for (Py_ssize_t j = 0; j <= last; ++j) {
            double r0 = p[0] - chain->origin[j][0],
                   r1 = p[1] - chain->origin[j][1],
                   r2 = p[2] - chain->origin[j][2];
            const double *a = chain->axis[j];
            row[1 + j] += sign * (normal[0] * (a[1] * r2 - a[2] * r1) +
                                  normal[1] * (a[2] * r0 - a[0] * r2) +
                                  normal[2] * (a[0] * r1 - a[1] * r0));
        }
    }
}

/* True when some joint moves the row's distance (|row| > 1e-6) and the
 * rate at vel is below the bound by more than 1e-9. */
static int violated_at(const double *row, const double *vel, Py_ssize_t n)
{
    double largest = 0.0, rate_now = 0.0;
    for (Py_ssize_t j = 0; j < n; ++j) {
        largest = fmax(largest, fabs(row[1 + j]));
        rate_now += row[1 + j] * vel[j];
    }
    return largest > 1e-6 && rate_now < row[0] - 1e-9;
}

/* The rows and witnesses of the pairs within the influence distance, in
 * order: (count, violated, nearest row, its d) as clearance_rows returns. */
static PyObject *pair_rows(const Clearance *c, const Chain *chain,
                           const Posed *posed)
{
    const double reach = c->influence / 1000.0;
    long count = 0, violated = 0, nearest_row = -1;
    double nearest = INFINITY;
    for (Py_ssize_t i = 0; i < c->k; ++i) {
        const Posed *A = &posed[(Py_ssize_t)c->pairs[2 * i]];
        const Posed *B = &posed[(Py_ssize_t)c->pairs[2 * i + 1]];
        if (beyond_reach(A, B, reach)) {
            continue;
        }
        double pa[3], pb[3], normal[3];
        double d = 1000.0 * signed_distance(A, B, pa, pb, normal);
        if (!(d <= c->influence)) {
            continue;
        }
        double *w = c->witness + count * WITNESS_VALUES;
        w[0] = (double)i;
        w[1] = d;
        for (int r = 0; r < 3; ++r) {
            w[2 + r] = 1000.0 * pa[r];
            w[5 + r] = 1000.0 * pb[r];
        }
        double *row = c->rows + count * (c->n + 1);
        damper_row(c, chain, A, B, pa, pb, normal, d, row);
        violated += violated_at(row, c->vel, c->n);
        if (d < nearest) {
            nearest = d;
            nearest_row = count;
        }
        ++count;
    }
    return Py_BuildValue("(llld)", count, violated, nearest_row,
                         nearest_row < 0 ? c->influence : nearest);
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
PyObject *clearance_rows(PyObject *self, PyObject *const *args,
                         Py_ssize_t nargs)
{
    if (check_count(nargs, 10, "clearance_rows") < 0) {
        return NULL;
    }
    Buffer b[7] = {{{0}}};
    PyObject *result = NULL;
    Posed *posed = NULL;
    Clearance c;
    c.influence = PyFloat_AsDouble(args[4]);
    c.safety = PyFloat_AsDouble(args[5]);
    c.rate = PyFloat_AsDouble(args[6]);
    if (PyErr_Occurred()) {
        return NULL;
    }
    if (read_arguments(args, b, &c) < 0) {
        goto done;
    }
    posed = malloc((size_t)(c.m > 0 ? c.m : 1) * sizeof *posed);
    if (posed == NULL) {
        PyErr_NoMemory();
        goto done;
    }
    if (!all_finite_values(c.th, c.n)) {
        result = Py_BuildValue("(iiid)", -1, 0, -1, NAN);
        goto done;
    }
    Chain chain;
    chain_kinematics(c.chain, c.th, c.n, &chain);
    for (Py_ssize_t i = 0; i < c.m; ++i) {
        pose_shape(c.shapes + i * SHAPE_VALUES,
                   (const double (*)[12])chain.body, &posed[i]);
    }
    result = pair_rows(&c, &chain, posed);
done:
    free(posed);
    release(b, 7);
    return result;
}
