/* jinv's solve: the damped least-squares, strictly prioritised solution of
 * a stacked task within the joint speed limits and, optionally, the joint
 * position limits. Pure arithmetic on doubles; jinv.c reads the arguments.
 * See solve.c. */

#ifndef PA10DRAKE_KERNELS_SOLVE_H
#define PA10DRAKE_KERNELS_SOLVE_H

#include <stddef.h>

typedef struct {
    const double *table;           /* rows × (n+1), row i = [b_i, A_i] */
    const double *row_scale;       /* rows: each row's weight */
    const double *inverse_limits;  /* n: 1 / speed limit (0: no limit) */
    int rows, n;
    int primary_rows;              /* rows before it: the primary task */
    double inverse_threshold_sq;   /* 1 / σ₀²: damping below σ₀ */
    double max_damping_sq;         /* λ_max², the damping at σ = 0 */
    const double *th;              /* n angles, or NULL: no position limits */
    const double *position_limits; /* n, with th: the limits ±q_max */
    double limit_time_constant;    /* with th: > 0 */
} Task;

/* How many doubles of work solve_jinv needs. */
size_t task_work_size(int rows, int n);

/* q̇ (n) for the task, written into qdot; spectrum (2n, or NULL) receives
 * the squared singular values then the squared dampings of the last
 * primary solve before saturating at the speed limits, descending,
 * zero-padded. Returns their count; *velocity_scale is the scale the speed
 * limits gave the primary part and *clamped how many joints were held at a
 * bound (a position limit's, or when saturating any bound). The table and
 * th must be finite. */
int solve_jinv(const Task *task, double *work, double *qdot,
               double *spectrum, double *velocity_scale, int *clamped);

/* The lowest and highest speed each joint may have (n each): its speed
 * limit and, with th, no faster toward a position limit than closes the
 * distance left in limit_time_constant (never a push away from a start
 * beyond it). The bounds solve_jinv keeps. */
void joint_velocity_bounds(const Task *task, double *low, double *high);

#endif
