/* The signed distances of the collision guard's pairs. Every arm shape is a
 * capsule (a segment swept by a ball), so each pair is a segment or point
 * (radius r) against a segment or point (closest points of two segments), a
 * box (the convex squared distance minimised piece by piece; when they
 * cross, the deepest point) or a cylinder (golden-section search of the
 * convex signed distance along the segment). Lengths in metres.
 *
 * Tested by tests/test_kernels.py::
 * test_clearance_rows_against_sampling_drake_and_its_jacobians (distances
 * against 20,001 sampled points and against SceneGraph's signed distances,
 * witness points on the surfaces, over random worlds with boxes, spheres and
 * cylinders) and tests/test_collision.py (the guard in closed loop). */

#include "distance.h"

#include "frames.h"

#include <math.h>
#include <string.h>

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

/* ------------------------------------------------------------------------ */
/* Segment against segment                                                   */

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

/* The cores of A and B (spheres or capsules): their closest points c, q,
 * the unit normal n from q toward c, and their distance. */
static double between_cores(const Posed *A, const Posed *B, double *c,
                            double *q, double *n)
{
    closest_on_segments(A->start, A->axis, B->start, B->axis, c, q);
    double v[3] = {c[0] - q[0], c[1] - q[1], c[2] - q[2]};
    double length = sqrt(dot3(v, v));
    if (length > 1e-12) {
        for (int i = 0; i < 3; ++i) {
            n[i] = v[i] / length;
        }
        return length;
    }
    /* The cores meet: any direction across both. */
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
    return length;
}

/* ------------------------------------------------------------------------ */
/* Segment against box                                                       */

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

/* The t in [0, 1], ascending, where p0 + t u crosses a face's plane, with
 * 0 and 1: the squared distance to the box is convex and quadratic between
 * them. Returns how many (at most 8). */
static int box_breaks(const double *p0, const double *u, const double *h,
                      double *breaks)
{
    breaks[0] = 0.0;
    breaks[1] = 1.0;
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
    return count;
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

/* Where a segment crosses the box: the t of its deepest point, where the
 * convex piecewise-linear depth is least, at an end or where two of
 * ±x_i(t) − h_i meet; its depth into *deepest. */
static double deepest_in_box(const double *p0, const double *u,
                             const double *h, double *deepest)
{
    double t_deep = 0.0;
    *deepest = box_depth(p0, u, h, 0.0);
    double at_end = box_depth(p0, u, h, 1.0);
    if (at_end < *deepest) {
        *deepest = at_end;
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
                if (depth < *deepest) {
                    *deepest = depth;
                    t_deep = t;
                }
            }
        }
    }
    return t_deep;
}

/* The point c inside the box, its nearest face's point q and that face's
 * outward normal n. */
static void nearest_face(const double *c, const double *h, double *q,
                         double *n)
{
    int face = 0;
    double most = -INFINITY;
    for (int i = 0; i < 3; ++i) {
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
}

/* Segment p0 + t u, t in [0, 1] (the box's frame) against the box |x| <= h:
 * the segment's point c and the box's q nearest each other, the normal n
 * from the box toward the segment; returns the signed distance (the
 * deepest point's depth when they cross). */
static double segment_box(const double *p0, const double *u, const double *h,
                          double *c, double *q, double *n)
{
    double breaks[8];
    int count = box_breaks(p0, u, h, breaks);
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
    double deepest;
    double t_deep = deepest_in_box(p0, u, h, &deepest);
    for (int i = 0; i < 3; ++i) {
        c[i] = p0[i] + t_deep * u[i];
    }
    nearest_face(c, h, q, n);
    return deepest;
}

/* ------------------------------------------------------------------------ */
/* Segment against cylinder                                                  */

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

/* The signed distance to the cylinder of the segment's point at t (x: its
 * room; q, n: point_cylinder's). */
static double cylinder_at(const double *p0, const double *u, double t,
                          double radius, double half, double *x, double *q,
                          double *n)
{
    for (int i = 0; i < 3; ++i) {
        x[i] = p0[i] + t * u[i];
    }
    return point_cylinder(x, radius, half, q, n);
}

/* The t in [0, 1] near which the convex signed distance of p0 + t u to the
 * cylinder is least, by golden-section search to 1e-12. */
static double golden_section_minimum(const double *p0, const double *u,
                                     double radius, double half)
{
    const double ratio = 0.6180339887498949;
    double lo = 0.0, hi = 1.0, x[3], q[3], n[3];
    double t1 = hi - ratio * (hi - lo), t2 = lo + ratio * (hi - lo);
    double f1 = cylinder_at(p0, u, t1, radius, half, x, q, n);
    double f2 = cylinder_at(p0, u, t2, radius, half, x, q, n);
    while (hi - lo > 1e-12) {
        if (f1 <= f2) {
            hi = t2;
            t2 = t1;
            f2 = f1;
            t1 = hi - ratio * (hi - lo);
            f1 = cylinder_at(p0, u, t1, radius, half, x, q, n);
        } else {
            lo = t1;
            t1 = t2;
            f1 = f2;
            t2 = lo + ratio * (hi - lo);
            f2 = cylinder_at(p0, u, t2, radius, half, x, q, n);
        }
    }
    return 0.5 * (lo + hi);
}

/* Segment p0 + t u against the cylinder (its frame): the least signed
 * distance of its points, at the search's minimum or an end; c, q and n
 * as segment_box's. */
static double segment_cylinder(const double *p0, const double *u,
                               double radius, double half, double *c,
                               double *q, double *n)
{
    double t = golden_section_minimum(p0, u, radius, half), best = INFINITY;
    const double candidates[3] = {0.0, t, 1.0};
    for (int k = 0; k < 3; ++k) {
        double qk[3], nk[3], xk[3];
        double f = cylinder_at(p0, u, candidates[k], radius, half, xk, qk,
                               nk);
        if (f < best) {
            best = f;
            memcpy(c, xk, sizeof xk);
            memcpy(q, qk, sizeof qk);
            memcpy(n, nk, sizeof nk);
        }
    }
    return best;
}

/* ------------------------------------------------------------------------ */
/* Posed shapes                                                              */

void pose_shape(const double *values, const double (*body)[12], Posed *s)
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

/* A's core against the box or cylinder B, in B's frame: the core's point c
 * and B's q nearest each other (world) and the normal n from B toward A. */
static double core_against_solid(const Posed *A, const Posed *B, double *c,
                                 double *q, double *n)
{
    double p0[3], end[3], u[3], local_c[3], local_q[3], local_n[3];
    double finish[3] = {A->start[0] + A->axis[0], A->start[1] + A->axis[1],
                        A->start[2] + A->axis[2]};
    inverse_transform_point(B->X, A->start, p0);
    inverse_transform_point(B->X, finish, end);
    for (int i = 0; i < 3; ++i) {
        u[i] = end[i] - p0[i];
    }
    const double *v = B->values + 14;
    double d = (int)B->values[13] == SHAPE_BOX
        ? segment_box(p0, u, v, local_c, local_q, local_n)
        : segment_cylinder(p0, u, v[0], v[1], local_c, local_q, local_n);
    transform_point(B->X, local_c, c);
    transform_point(B->X, local_q, q);
    rotate(B->X, local_n, n);
    return d;
}

double signed_distance(const Posed *A, const Posed *B, double *pa,
                       double *pb, double *n)
{
    int kind = (int)B->values[13];
    int cores = kind == SHAPE_SPHERE || kind == SHAPE_CAPSULE;
    double c[3], q[3];
    double d = cores ? between_cores(A, B, c, q, n)
                     : core_against_solid(A, B, c, q, n);
    double rb = cores ? B->radius : 0.0;
    for (int i = 0; i < 3; ++i) {
        pa[i] = c[i] - A->radius * n[i];
        pb[i] = q[i] + rb * n[i];
    }
    return d - A->radius - rb;
}
