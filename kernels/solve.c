/* jinv's solve. Damped least squares through the eigen decomposition of the
 * Gram matrix of the task's smaller side (or, away from singularities, the
 * plain minimum-norm solution by Cholesky); strict priority by solving the
 * secondary rows in the primary task's null space; joints that would
 * approach a position limit too fast held at their bound and the task solved
 * again without them; finally the speed limits: saturation in the null space
 * where the primary task is solved exactly (joints held at their limits, the
 * task scaled only by what no joint can take), else the whole vector scaled,
 * the secondary part yielding first.
 *
 * Tested by tests/test_kernels.py (test_jinv_solve_matches_numpy_svd against
 * numpy's SVD over sizes, ranks and priorities,
 * test_jinv_solve_near_singular_is_accurate_and_damped,
 * test_jinv_solve_nonfinite_table_gives_zero_and_a_fault,
 * test_jacobian_inverse_uses_the_strict_kernel_path), tests/test_priority.py
 * (the diagnostics against an independent SVD, strict priority and its speed
 * limits), tests/test_joint_limits.py (holding joints at their limits),
 * tests/test_saturation.py (saturation in the null space against the
 * largest task scale a linear program finds) and tests/test_components.py
 * (the test_jinv_* tests). */

#include "solve.h"

#include "arguments.h"

#include <math.h>
#include <string.h>

/* ------------------------------------------------------------------------ */
/* Linear algebra on small dense row-major matrices                          */

/* True when the off-diagonal part of the k × k a is negligible. */
static int off_diagonal_negligible(const double *a, int k)
{
    double off = 0.0, diagonal = 0.0;
    for (int p = 0; p < k; ++p) {
        diagonal += a[p * k + p] * a[p * k + p];
        for (int q = p + 1; q < k; ++q) {
            off += a[p * k + q] * a[p * k + q];
        }
    }
    return off <= 1e-30 * diagonal || off == 0.0;
}

/* One Jacobi rotation zeroing a[p][q] (and a[q][p]), accumulated into the
 * eigenvectors v. */
static void jacobi_rotation(double *a, double *v, int k, int p, int q)
{
    double apq = a[p * k + q];
    if (apq == 0.0) {
        return;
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
    for (int sweep = 0; sweep < 50 && !off_diagonal_negligible(a, k);
         ++sweep) {
        for (int p = 0; p < k - 1; ++p) {
            for (int q = p + 1; q < k; ++q) {
                jacobi_rotation(a, v, k, p, q);
            }
        }
    }
    for (int i = 0; i < k; ++i) {
        w[i] = a[i * k + i];
    }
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

/* ------------------------------------------------------------------------ */
/* One damped least-squares solve                                            */

typedef struct {
    double inverse_threshold_sq;
    double max_damping_sq;
    double *scratch;  /* room for the Gram matrix, its eigenvectors and
                         three vectors, at n = the larger side */
    int damped;       /* set by a solve that damped some direction */
    int exact_primary;  /* the primary rows damped only where rank is lost */
} Damping;

/* σ² below which, relative to the sum of the squared entries of the rows
 * (the largest σ² at most), a primary solve with exact_primary damps: a
 * direction the joints no longer move. */
#define RANK_LOSS 1e-12

/* λ² for a direction of squared singular value σ²: λ_max² (1 − σ²/σ₀²)
 * below σ₀, none above. */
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

/* The row space after a Cholesky solve, L the factor of the k × k Gram
 * matrix: the columns of Aᵀ L⁻ᵀ are orthonormal, since L⁻¹ A Aᵀ L⁻ᵀ = I;
 * with m > n it is all of Rⁿ. x: room for k values. */
static void cholesky_row_space(Rows t, const double *L, int k, double *x,
                               double *basis)
{
    int m = t.rows, n = t.n;
    for (int j = 0; j < k; ++j) {
        for (int i = 0; i < k; ++i) {
            x[i] = i == j ? 1.0 : 0.0;
        }
        if (m <= n) {
            solve_upper(L, k, x);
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
    cholesky_row_space(t, G, k, x, basis);
    *rank = k;
    return 1;
}

/* A Aᵀ = U Σ² Uᵀ: q̇ = Aᵀ U coef; or AᵀA = V Σ² Vᵀ: q̇ = V coef; E holds U
 * or V (k × k), coef = diag(1/(σ² + λ²)) times the right-hand side in the
 * eigenbasis. */
static void qdot_from_eigenbasis(Rows t, const double *E, int k,
                                 const double *coef, double *qdot)
{
    int m = t.rows, n = t.n;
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
}

/* The row space from the eigen decomposition: the directions of σ² above
 * 1e-12 of the largest (Aᵀ u / σ, or the v themselves), as the columns of
 * basis (n × rank); returns the rank. */
static int eigen_row_space(Rows t, const double *E, const double *w, int k,
                           double largest, double *basis)
{
    int m = t.rows, n = t.n;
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
    return r;
}

/* The squared singular values w (k, sorted in place) and their dampings,
 * descending, into sigma_sq and damping; by selection, k ≤ n being small. */
static void descending_spectrum(const Damping *d, double *w, int k,
                                double *sigma_sq, double *damping)
{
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

/* q̇ minimising |A q̇ − b|² + Σ λ_i² along each singular direction; the
 * squared singular values and dampings, descending, into sigma_sq and
 * damping (min(m, n) each, when not NULL); with basis, its columns (n × r,
 * r into *rank) an orthonormal basis of A's row space. */
static void damped_solve(Damping *d, Rows t, double *qdot,
                         double *sigma_sq, double *damping, double *basis,
                         int *rank)
{
    if (sigma_sq == NULL && undamped_solve(d, t, qdot, basis, rank)) {
        return;
    }
    int n = t.n;
    double *G = d->scratch, *E = G + n * n, *w = E + n * n;
    double *coef = w + n, *y = coef + n;
    int k = gram(t, G, y);
    symmetric_eigen(G, k, w, E);
    /* Rounding can leave a zero eigenvalue slightly negative. */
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
        double lambda_sq = damping_sq(d, w[j]);
        coef[j] = s / (w[j] + lambda_sq);
        d->damped |= lambda_sq > 0.0;
    }
    qdot_from_eigenbasis(t, E, k, coef, qdot);
    if (basis != NULL) {
        *rank = eigen_row_space(t, E, w, k, largest, basis);
    }
    if (sigma_sq != NULL) {
        descending_spectrum(d, w, k, sigma_sq, damping);
    }
}

/* ------------------------------------------------------------------------ */
/* Strict priority                                                           */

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

/* The secondary rows in place: their targets less what the primary motion
 * qdot already does, their A projected onto N = I − V Vᵀ (V: basis, n ×
 * rank). residual: room for rank values. */
static void project_secondary_rows(double *rows, int count, int n,
                                   const double *qdot, const double *basis,
                                   int rank, double *residual)
{
    for (int i = 0; i < count; ++i) {
        double *row = rows + (size_t)i * (n + 1);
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
}

/* qdot += N z, N = I − V Vᵀ: the secondary solution, kept out of what the
 * primary task sees. residual: room for rank values. */
static void add_in_null_space(const double *z, const double *basis, int rank,
                              int n, double *residual, double *qdot)
{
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
    d->damped = 0;
    if (first.rows == 0) {
        return 0;
    }
    int rank = 0;
    double inverse_threshold_sq = d->inverse_threshold_sq;
    if (d->exact_primary) {
        double size_sq = 0.0;
        for (int i = 0; i < first.rows; ++i) {
            for (int c = 0; c < n; ++c) {
                size_sq += ROW_A(first, i)[c] * ROW_A(first, i)[c];
            }
        }
        d->inverse_threshold_sq = 1.0 / fmax(RANK_LOSS * size_sq, 1e-300);
    }
    damped_solve(d, first, qdot, spectrum, spectrum ? spectrum + n : NULL,
                 rest.rows > 0 ? basis : NULL, &rank);
    d->inverse_threshold_sq = inverse_threshold_sq;
    /* Whether the primary task is solved exactly: no direction damped and
     * no more rows than joints. */
    d->damped |= first.rows > n;
    memcpy(qdot_primary, qdot, sizeof(double) * n);
    if (rest.rows > 0) {
        int primary_damped = d->damped;
        project_secondary_rows(secondary, rest.rows, n, qdot, basis, rank,
                               residual);
        damped_solve(d, rest, z, NULL, NULL, NULL, NULL);
        add_in_null_space(z, basis, rank, n, residual, qdot);
        d->damped = primary_damped;
    }
    return first.rows < n ? first.rows : n;
}

/* ------------------------------------------------------------------------ */
/* Limits                                                                    */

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

/* The speed each joint may have toward each limit: what closes the distance
 * left in limit_time_constant; never a push away from a start beyond the
 * limit, only no further out. */
static void position_limit_bounds(const Task *task, double *bound_low,
                                  double *bound_high)
{
    const double *th = task->th, *q_max = task->position_limits;
    for (int c = 0; c < task->n; ++c) {
        bound_high[c] = fmax((q_max[c] - th[c]) / task->limit_time_constant,
                             0.0);
        bound_low[c] = fmin((-q_max[c] - th[c]) / task->limit_time_constant,
                            0.0);
    }
}

void joint_velocity_bounds(const Task *task, double *low, double *high)
{
    double *bound_low = NULL, *bound_high = NULL;
    if (task->th != NULL) {
        position_limit_bounds(task, low, high);
        bound_low = low;
        bound_high = high;
    }
    for (int c = 0; c < task->n; ++c) {
        double l = joint_bound(task->inverse_limits, bound_low, c, -1.0);
        high[c] = joint_bound(task->inverse_limits, bound_high, c, 1.0);
        low[c] = l;
    }
}

/* The joint not yet held furthest past its bound (relative to its speed
 * limit), or -1 when none is past. */
static int furthest_past_bound(const Task *task, const double *qdot,
                               const double *held, const double *bound_low,
                               const double *bound_high)
{
    int worst = -1;
    double worst_excess = 0.0;
    for (int c = 0; c < task->n; ++c) {
        if (held[c] != 0.0) {
            continue;
        }
        double excess = fmax(qdot[c] - bound_high[c],
                             bound_low[c] - qdot[c]) *
                        task->inverse_limits[c];
        if (excess > worst_excess * (1.0 + 1e-12) + 1e-12) {
            worst = c;
            worst_excess = excess;
        }
    }
    return worst;
}

/* The table (task->rows × (n+1)) with the primary rows' targets times
 * primary_scale, the held joints' columns taken out and what they do at
 * their held speeds moved to the right-hand side. */
static void without_held_joints(const Task *task, const double *table,
                                double primary_scale, const double *held,
                                const double *held_speed, double *reduced)
{
    int n = task->n;
    memcpy(reduced, table, sizeof(double) * task->rows * (n + 1));
    for (int r = 0; r < task->rows; ++r) {
        double *row = reduced + (size_t)r * (n + 1);
        if (r < task->primary_rows) {
            row[0] *= primary_scale;
        }
        for (int c = 0; c < n; ++c) {
            if (held[c] != 0.0) {
                row[0] -= row[1 + c] * held_speed[c];
                row[1 + c] = 0.0;
            }
        }
    }
}

/* solve_jinv's work, carved from one allocation. */
typedef struct {
    double *solve;         /* solve_task's */
    double *reduced;       /* the table without the held joints' columns */
    double *held, *held_speed;       /* per joint: held (1) and at what */
    double *bound_low, *bound_high;  /* the position-limit speed bounds */
    double *qdot_primary;  /* the primary task's part of q̇ */
    double *primary_table; /* the table with only its primary rows */
    double *compensation;  /* q̇ of the held joints' motion alone */
    double *best_held, *best_speed;  /* the best scale's held joints */
    double *low, *high;    /* each joint's bounds: speed and position */
    double *scaled_whole;  /* q̇ scaled whole, to fall back on */
} Workspace;

/* solve_task's work: two tables, the basis, three vectors and the scratch,
 * sized at the larger side. */
static size_t solve_task_work_size(int rows, int n)
{
    size_t big = (size_t)(rows > n ? rows : n);
    size_t table_size = (size_t)rows * (n + 1);
    return 2 * table_size + 2 * big * big + 6 * big + 2 * (size_t)n * n;
}

size_t task_work_size(int rows, int n)
{
    /* solve_task's, then two tables and eleven vectors. */
    return solve_task_work_size(rows, n) + 2 * (size_t)rows * (n + 1) +
           11 * (size_t)n;
}

static Workspace carve(double *work, int rows, int n)
{
    Workspace w;
    w.solve = work;
    w.reduced = work + solve_task_work_size(rows, n);
    w.held = w.reduced + (size_t)rows * (n + 1);
    w.held_speed = w.held + n;
    w.bound_low = w.held_speed + n;
    w.bound_high = w.bound_low + n;
    w.qdot_primary = w.bound_high + n;
    w.primary_table = w.qdot_primary + n;
    w.compensation = w.primary_table + (size_t)rows * (n + 1);
    w.best_held = w.compensation + n;
    w.best_speed = w.best_held + n;
    w.low = w.best_speed + n;
    w.high = w.low + n;
    w.scaled_whole = w.high + n;
    return w;
}

/* Where the last solve drives a joint past its position-limit bound, the
 * furthest such joint is held at the bound and the task solved again with
 * the others, up to n times. Returns the last solve's count; *clamped is
 * how many joints are held. */
static int hold_at_position_limits(const Task *task, Damping *d,
                                   const Workspace *w, int count,
                                   double *qdot, double *spectrum,
                                   int *clamped)
{
    int n = task->n;
    for (int c = 0; c < n; ++c) {
        w->held[c] = 0.0;
    }
    for (int round = 0; round < n; ++round) {
        int worst = furthest_past_bound(task, qdot, w->held, w->bound_low,
                                        w->bound_high);
        if (worst < 0) {
            break;
        }
        w->held[worst] = 1.0;
        w->held_speed[worst] = qdot[worst] > w->bound_high[worst]
            ? w->bound_high[worst] : w->bound_low[worst];
        ++*clamped;
        without_held_joints(task, task->table, 1.0, w->held, w->held_speed,
                            w->reduced);
        count = solve_task(d, w->reduced, task->row_scale, task->rows, n,
                           task->primary_rows, qdot, w->qdot_primary,
                           spectrum, w->solve);
        for (int c = 0; c < n; ++c) {
            if (w->held[c] != 0.0) {
                qdot[c] = w->qdot_primary[c] = w->held_speed[c];
            }
        }
    }
    return count;
}

/* ------------------------------------------------------------------------ */
/* Saturation in the null space (Flacco, De Luca, Khatib, "Control of        */
/* redundant robots under hard joint constraints: saturation in the null     */
/* space", IEEE T-RO 2015): a joint the task drives past its bound is held   */
/* there and the task solved again with the others, before any scaling.     */

/* Each joint's bounds: its speed limit, within the position-limit bounds
 * when there are joint limits. */
static void joint_bounds(const Task *task, const Workspace *w)
{
    for (int c = 0; c < task->n; ++c) {
        const double *lows = task->th ? w->bound_low : NULL;
        const double *highs = task->th ? w->bound_high : NULL;
        w->low[c] = joint_bound(task->inverse_limits, lows, c, -1.0);
        w->high[c] = joint_bound(task->inverse_limits, highs, c, 1.0);
    }
}

/* True when every joint's speed is within its limit. */
static int within_speed_limit_values(const Task *task, const double *qdot)
{
    for (int c = 0; c < task->n; ++c) {
        if (fabs(qdot[c]) * task->inverse_limits[c] > 1.0) {
            return 0;
        }
    }
    return 1;
}

/* The largest s in [0, 1] with compensation + s (qdot − compensation)
 * within every free joint's bounds (each joint allows an interval of s,
 * which need not hold 0); *critical is the joint that sets it (-1: s = 1).
 * Returns -1 when no s in [0, 1] is within them all. */
static double largest_task_scale(const Task *task, const Workspace *w,
                                 const double *qdot, int *critical)
{
    double lowest = 0.0, highest = 1.0;
    *critical = -1;
    for (int c = 0; c < task->n; ++c) {
        if (w->held[c] != 0.0) {
            continue;
        }
        double q0 = w->compensation[c], dq = qdot[c] - q0;
        double slack = 1e-12 * (1.0 + w->high[c] - w->low[c]);
        double low = w->low[c] - slack, high = w->high[c] + slack;
        if (dq == 0.0) {
            if (q0 < low || q0 > high) {
                return -1.0;
            }
            continue;
        }
        double to_low = (low - q0) / dq, to_high = (high - q0) / dq;
        double enter = fmin(to_low, to_high), leave = fmax(to_low, to_high);
        lowest = fmax(lowest, enter);
        if (leave < highest) {
            highest = leave;
            *critical = c;
        }
    }
    if (lowest > highest) {
        *critical = -1;
        return -1.0;
    }
    return highest;
}

/* Solves table (the primary rows scaled by primary_scale) with the held
 * joints at their speeds into qdot (qdot_primary its primary part), the
 * held joints' entries set to their speeds. */
static void solve_holding(const Task *task, Damping *d, const Workspace *w,
                          const double *table, double primary_scale,
                          double *qdot)
{
    without_held_joints(task, table, primary_scale, w->held, w->held_speed,
                        w->reduced);
    solve_task(d, w->reduced, task->row_scale, task->rows, task->n,
               task->primary_rows, qdot, w->qdot_primary, NULL, w->solve);
    for (int c = 0; c < task->n; ++c) {
        if (w->held[c] != 0.0) {
            qdot[c] = w->qdot_primary[c] = w->held_speed[c];
        }
    }
}

/* The primary task alone (w->primary_table), saturation in the null space:
 * from the joints already held (at a joint limit, their speeds brought
 * within the bounds), round by round the joint that limits the task's
 * scale most is held at its bound and the task solved again, while the
 * solves stay exact (no damping, so the held joints' share is truly moved
 * to the others). The first round that needs no scaling ends it; else the
 * round of the largest scale is kept. Leaves that round's held joints in
 * w->held (speeds in w->held_speed) and returns its scale, -1 when no
 * round has one (joints held at a position limit that no scale of the
 * task keeps within the others' bounds). */
static double saturate_primary(const Task *task, Damping *d,
                               const Workspace *w, double *qdot)
{
    int n = task->n;
    double best = -1.0;
    for (int c = 0; c < n; ++c) {
        if (w->held[c] != 0.0) {
            w->held_speed[c] = fmin(fmax(w->held_speed[c], w->low[c]),
                                    w->high[c]);
        }
    }
    memcpy(w->best_held, w->held, sizeof(double) * n);
    memcpy(w->best_speed, w->held_speed, sizeof(double) * n);
    for (int round = 0; round <= n; ++round) {
        solve_holding(task, d, w, w->primary_table, 0.0, w->compensation);
        solve_holding(task, d, w, w->primary_table, 1.0, qdot);
        if (d->damped) {
            break;  /* too few joints left for the task */
        }
        int critical;
        double scale = largest_task_scale(task, w, qdot, &critical);
        if (scale > best) {
            best = scale;
            memcpy(w->best_held, w->held, sizeof(double) * n);
            memcpy(w->best_speed, w->held_speed, sizeof(double) * n);
        }
        if (critical < 0) {
            break;  /* the whole task (scale 1), or no scale at all */
        }
        w->held[critical] = 1.0;
        w->held_speed[critical] = qdot[critical] > w->compensation[critical]
            ? w->high[critical] : w->low[critical];
    }
    memcpy(w->held, w->best_held, sizeof(double) * n);
    memcpy(w->held_speed, w->best_speed, sizeof(double) * n);
    return best;
}

/* qdot_primary + alpha (qdot − qdot_primary) with the largest alpha in
 * [0, 1] every joint's bounds allow: the secondary part yields. */
static void yield_secondary(const Task *task, const Workspace *w,
                            double *qdot)
{
    double alpha = 1.0;
    for (int c = 0; c < task->n; ++c) {
        double p = w->qdot_primary[c], secondary = qdot[c] - p;
        if (secondary > 0.0 && p + secondary > w->high[c]) {
            alpha = fmin(alpha, fmax(w->high[c] - p, 0.0) / secondary);
        } else if (secondary < 0.0 && p + secondary < w->low[c]) {
            alpha = fmin(alpha, fmin(w->low[c] - p, 0.0) / secondary);
        }
    }
    for (int c = 0; c < task->n; ++c) {
        double p = w->qdot_primary[c];
        qdot[c] = fmin(fmax(p + alpha * (qdot[c] - p), w->low[c]),
                       w->high[c]);
    }
}

/* Saturation in the null space: the primary task's joints saturated (at
 * the best scale), then the whole task solved with them held, the primary
 * rows at that scale, the secondary part yielding to the bounds; where
 * that scale is no larger than scaling the whole vector gives, the whole
 * vector scaled instead. *velocity_scale is the primary task's scale,
 * *clamped the joints at a bound. */
static void saturate_in_null_space(const Task *task, Damping *d,
                                   const Workspace *w, double *qdot,
                                   double *velocity_scale, int *clamped)
{
    /* What scaling the whole vector gives: kept when saturating does no
     * better (joints held at a position limit may leave it less room). */
    memcpy(w->scaled_whole, qdot, sizeof(double) * task->n);
    double whole = within_speed_limits(
        w->scaled_whole, w->qdot_primary, task->inverse_limits,
        task->th ? w->bound_low : NULL, task->th ? w->bound_high : NULL,
        task->n);
    int n = task->n;
    size_t row = (size_t)(n + 1);
    memcpy(w->primary_table, task->table,
           sizeof(double) * task->primary_rows * row);
    memset(w->primary_table + task->primary_rows * row, 0,
           sizeof(double) * (task->rows - task->primary_rows) * row);
    /* With joints held the reduced primary task is solved exactly unless
     * it lost rank (Flacco's stopping rule), whatever its conditioning: its
     * scale keeps it within the bounds. */
    d->exact_primary = 1;
    double scale = saturate_primary(task, d, w, qdot);
    if (scale <= whole) {
        d->exact_primary = 0;
        memcpy(qdot, w->scaled_whole, sizeof(double) * task->n);
        *velocity_scale = whole;
        return;  /* *clamped: the position-limit holds, as it was */
    }
    solve_holding(task, d, w, task->table, scale, qdot);
    d->exact_primary = 0;
    yield_secondary(task, w, qdot);
    *velocity_scale = scale;
    /* The joints at a bound: those held, and the one that set the scale. */
    *clamped = 0;
    for (int c = 0; c < n; ++c) {
        *clamped += w->held[c] != 0.0 || fabs(qdot[c] - w->low[c]) <= 1e-12 ||
                    fabs(qdot[c] - w->high[c]) <= 1e-12;
    }
}

/* ------------------------------------------------------------------------ */
/* The whole solve                                                           */

int solve_jinv(const Task *task, double *work, double *qdot,
               double *spectrum, double *velocity_scale, int *clamped)
{
    Damping d = {task->inverse_threshold_sq, task->max_damping_sq, NULL, 0,
                 0};
    Workspace w = carve(work, task->rows, task->n);
    int count = solve_task(&d, task->table, task->row_scale, task->rows,
                           task->n, task->primary_rows, qdot, w.qdot_primary,
                           spectrum, w.solve);
    *clamped = 0;
    memset(w.held, 0, sizeof(double) * task->n);
    if (task->th != NULL) {
        position_limit_bounds(task, w.bound_low, w.bound_high);
        count = hold_at_position_limits(task, &d, &w, count, qdot, spectrum,
                                        clamped);
    }
    /* Too fast where the primary task is solved exactly: its joints are
     * saturated at their speed limits first (the spectrum stays the last
     * solve's); near a singularity (damped) it is scaled down whole. */
    if (!d.damped && !within_speed_limit_values(task, qdot)) {
        joint_bounds(task, &w);
        saturate_in_null_space(task, &d, &w, qdot, velocity_scale, clamped);
        return count;
    }
    *velocity_scale = within_speed_limits(
        qdot, w.qdot_primary, task->inverse_limits,
        task->th ? w.bound_low : NULL, task->th ? w.bound_high : NULL,
        task->n);
    return count;
}
