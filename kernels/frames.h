/* Rigid frames as 12 values (the rotation row-major, then the position) and
 * the 3-vector arithmetic on them that kinematics, distances and the force
 * loop share. See frames.c. */

#ifndef PA10DRAKE_KERNELS_FRAMES_H
#define PA10DRAKE_KERNELS_FRAMES_H

/* 1 when f is finite and its rotation is one (orthonormal to 1e-6, det > 0). */
int frame_is_valid(const double *f);

/* The axis-angle vector w of R (row-major 3 × 3), angle in [0, π]. */
void rotation_log(const double *R, double *w);

/* out = a ∘ b; out may be a or b. */
void compose(const double *a, const double *b, double *out);

/* out = X p (out may be p); out = Xᵀ (p − origin); out = R_X v. */
void transform_point(const double *X, const double *p, double *out);
void inverse_transform_point(const double *X, const double *p, double *out);
void rotate(const double *X, const double *v, double *out);

/* out = a b, 3 × 3 row-major (out may be a or b); out = a × b (out may be
 * a or b). */
void multiply3(const double *a, const double *b, double *out);
void cross3(const double *a, const double *b, double *out);

static inline double dot3(const double *a, const double *b)
{
    return a[0] * b[0] + a[1] * b[1] + a[2] * b[2];
}

#endif
