"""jinv: joint velocities from a stacked Jacobian sequence, through SVD."""

import numpy as np

from pydrake.systems.framework import LeafSystem

from pa10drake import _kernels
from pa10drake.pa10 import NUM_JOINTS, VELOCITY_LIMITS

# Rows in radians are scaled by this length (mm per rad, frm_ctrl's k_pr) so
# that 1 rad/s of hand or joint rotation weighs as much as 200 mm/s.
DEFAULT_LENGTH_SCALE = 200.0
# A direction is damped when its singular value (mm per rad, after row
# scaling) falls below this; its damping reaches DEFAULT_MAX_DAMPING at zero.
DEFAULT_SINGULAR_THRESHOLD = 20.0
DEFAULT_MAX_DAMPING = 20.0
# s: a joint may approach its limit at most as fast as closes the distance
# left in this time (with position limits).
DEFAULT_LIMIT_TIME_CONSTANT = 0.2


# The diagnostics output, for n joints: singular values σ_1 ≥ … ≥ σ_n
# (zero-padded; of the weighted, row-scaled matrix the solver inverts, the
# primary rows in strict mode), then the condition number σ_max/σ_min, the
# manipulability Π σ_i, the damping λ applied at the smallest singular
# value, the velocity scale the speed limits applied (1 when none; with strict
# priority, to the primary part, the secondary yielding first), 1 on
# a fault (NaN/inf input; the output is then zero), and the number of
# joints held at a limit bound (with position limits).
_CONDITION, _MANIPULABILITY, _DAMPING, _SCALE, _FAULT, _HELD = range(6)


def DiagnosticsNames(n_size=NUM_JOINTS):
    """The names of the ``diagnostics`` entries of a jinv of n_size joints."""
    return [f"sigma_{i + 1}" for i in range(n_size)] + [
        "condition", "manipulability", "damping", "velocity_scale", "fault",
        "limit_held"]


DIAGNOSTICS_NAMES = DiagnosticsNames()  # the PA10's
DIAGNOSTICS_SIZE = len(DIAGNOSTICS_NAMES)
PRIORITIES = ("weighted", "strict")


def default_row_scale(rows, length_scale=DEFAULT_LENGTH_SCALE):
    """The mixer layout's row units: the first three rows are hand
    translation (mm), every later row is in radians and is scaled."""
    scale = np.full(rows, float(length_scale))
    scale[:min(3, rows)] = 1.0
    return scale


class JacobianInverse(LeafSystem):
    """Joint velocities minimising the weighted task error, for a redundant
    arm, through a damped SVD.

    .. pydrake_system::

        name: jinv
        input_ports:
        - y_jacob
        - th (with position_limits)
        output_ports:
        - vel
        - diagnostics

    ``y_jacob`` holds ``rows`` rows of [b_i, A_i] (A_i of n_size entries);
    ``vel`` (n_size, rad/s) minimises |S (A q̇ − b)| with S the row scale
    (rad rows × length_scale, mm per rad: 200 by default, frm_ctrl's default
    k_pr; MakeRmrcDiagram passes the scenario's k_pr; ``row_scale`` sets
    every row's instead), minimum norm in the redundant directions.

    Near a singularity the inverse is damped, direction by direction: for
    each singular value σ_i of S A, λ_i² = λ_max² (1 − (σ_i / σ_0)²) when
    σ_i < σ_0, else 0, and q̇ = V diag(σ_i / (σ_i² + λ_i²)) Uᵀ S b. The damping
    grows as a singular value falls and is continuous in it, so the output
    stays bounded and smooth through the singularity, while well-conditioned
    directions are solved exactly. A joint task of weight w resolves the
    redundancy through a direction of singular value about length_scale · w:
    from w = σ₀ / length_scale (0.1 by default) it is solved exactly, below
    that it is damped like a near-singular direction. Rows that are all
    zero (weight 0, or an unconnected mixer input) change nothing.
    When the solution drives a joint past its speed limit, jinv saturates
    in the null space (Flacco, De Luca, Khatib, "Control of redundant
    robots under hard joint constraints: saturation in the null space",
    IEEE T-RO 2015): the joint that limits the task most is held at its
    limit and the task solved again with the others, joint after joint
    while the remaining joints keep the task's rank, and only what no
    joint can take is scaled: the task (its direction kept) by the largest
    scale the held set allows, never by more than scaling the whole vector
    would. Near a singularity (a damped solve), and under weighted mixing
    with more active rows than joints, the whole vector is scaled down
    instead, its direction kept. Within the limits nothing of this runs:
    the solution is the unlimited one, to the bit. A sequence holding NaN
    or inf gives zero velocity.

    ``priority="strict"`` solves the first ``primary_rows`` rows (the
    Cartesian task) as above, then the remaining rows (joint, posture,
    elbow tasks) by damped least squares within the null space of the
    primary rows, so a secondary task never changes the hand's velocity,
    speed limits included: the primary task alone is saturated as above,
    and the secondary part, solved with the same joints held, yields to the
    limits first (the largest share of it every joint allows). The default
    ``"weighted"`` is the specification's weighted mixing.

    With ``position_limits`` (rad, per joint: the range ±limit) jinv knows
    the joint limits, and has an input ``th`` (n_size, rad) for the angles:
    a joint may approach a limit at most as fast as would close the distance
    left in ``limit_time_constant`` seconds (0.2 by default), so it slows
    exponentially and never reaches the limit. When the solution would drive
    a joint faster than that, the joint is held at that speed and the task
    solved again with the others, joint after joint (saturation in the null
    space): the redundant joints take over the motion a joint at its limit
    can no longer make, instead of the arm stopping against the limit. A
    start beyond a limit is never pushed back, only kept from moving
    further out. Without ``position_limits`` (the specification's jinv) the
    limits are the arm's business.

    ``diagnostics`` (n_size + 6, 13 for the PA10; see DiagnosticsNames):
    the singular values, the condition number, the manipulability, the
    damping at the smallest singular value, the velocity scale applied by
    the speed limits (to the primary part under strict priority), a fault
    flag, and how many joints were held at a bound (a joint limit's, or
    their speed limit when saturating). It is computed only when evaluated.

    The arithmetic is compiled (``pa10drake._kernels.jinv_solve``): the
    singular values come from the Jacobi eigen decomposition of the Gram
    matrix of the smaller side (A Aᵀ up to n_size rows, AᵀA beyond); when
    every singular value is at least σ₀, so nothing is damped, the same
    solution is found by Cholesky, several times faster.
    """

    def __init__(self, n_size=NUM_JOINTS, rows=13, m_max=100, *,
                 velocity_limits=None, row_scale=None,
                 length_scale=DEFAULT_LENGTH_SCALE,
                 singular_threshold=DEFAULT_SINGULAR_THRESHOLD,
                 max_damping=DEFAULT_MAX_DAMPING, priority="weighted",
                 primary_rows=6, position_limits=None,
                 limit_time_constant=DEFAULT_LIMIT_TIME_CONSTANT):
        super().__init__()
        self.set_name("jinv")
        if priority not in PRIORITIES:
            raise ValueError(f"jinv: priority must be one of {PRIORITIES}, "
                             f"got {priority!r}")
        if int(n_size) != n_size or n_size < 1:
            raise ValueError(f"jinv: n_size must be an integer >= 1, got "
                             f"{n_size}")
        if int(m_max) != m_max or m_max < 1:
            raise ValueError(f"jinv: m_max must be an integer >= 1, got "
                             f"{m_max}")
        if int(rows) != rows or not 1 <= rows <= m_max:
            raise ValueError(f"jinv: rows must be an integer in [1, m_max="
                             f"{m_max}], got {rows}")
        self._n = int(n_size)
        self._rows = int(rows)
        if velocity_limits is None:
            if self._n != NUM_JOINTS:
                raise ValueError(f"jinv: velocity_limits are needed for "
                                 f"n_size {n_size} (the PA10's are for 7)")
            velocity_limits = VELOCITY_LIMITS
        velocity_limits = np.asarray(velocity_limits, dtype=float)
        if velocity_limits.shape != (self._n,) or np.any(
                ~np.isfinite(velocity_limits)) or np.any(velocity_limits <= 0):
            raise ValueError(f"jinv: velocity_limits must be {self._n} "
                             f"finite values > 0, got {velocity_limits}")
        if not (np.isfinite(length_scale) and length_scale > 0):
            raise ValueError(f"jinv: length_scale must be finite and > 0, "
                             f"got {length_scale}")
        row_scale = (default_row_scale(self._rows, length_scale)
                     if row_scale is None
                     else np.asarray(row_scale, dtype=float))
        if row_scale.shape != (self._rows,) or np.any(
                ~np.isfinite(row_scale)) or np.any(row_scale <= 0):
            raise ValueError(f"jinv: row_scale must be {self._rows} finite "
                             f"values > 0, got {row_scale}")
        if not (singular_threshold > 0 and max_damping > 0):
            raise ValueError("jinv: singular_threshold and max_damping must "
                             "be > 0")
        self._velocity_limits = velocity_limits
        self._inverse_velocity_limits = 1.0 / velocity_limits
        self._row_scale = row_scale
        self._inverse_threshold_sq = 1.0 / float(singular_threshold) ** 2
        self._max_damping_sq = float(max_damping) ** 2
        if priority == "strict" and not (
                int(primary_rows) == primary_rows
                and 1 <= primary_rows < self._rows):
            raise ValueError(f"jinv: primary_rows must be an integer in [1, "
                             f"rows={self._rows}), got {primary_rows}")
        self._priority = priority
        self._primary_rows = int(primary_rows)
        self._y_jacob = self.DeclareVectorInputPort(
            "y_jacob", self._rows * (self._n + 1))
        input_ticket = {self.input_port_ticket(self._y_jacob.get_index())}
        self._position_limits = None
        self._th = None
        if position_limits is not None:
            limits = np.asarray(position_limits, dtype=float)
            if limits.shape != (self._n,) or np.any(
                    ~np.isfinite(limits)) or np.any(limits <= 0):
                raise ValueError(f"jinv: position_limits must be {self._n} "
                                 f"finite values > 0, got {position_limits}")
            if not (np.isfinite(limit_time_constant)
                    and limit_time_constant > 0):
                raise ValueError(f"jinv: limit_time_constant must be > 0, got "
                                 f"{limit_time_constant}")
            self._position_limits = limits
            self._th = self.DeclareVectorInputPort("th", self._n)
            input_ticket.add(self.input_port_ticket(self._th.get_index()))
        self._limit_time_constant = float(limit_time_constant)
        self._vel = self.DeclareVectorOutputPort(
            "vel", self._n, self._calc_vel,
            prerequisites_of_calc=input_ticket)
        # Computed only when evaluated (a logger, a plot): no cost otherwise.
        self._diagnostics = self.DeclareVectorOutputPort(
            "diagnostics", self._n + 6, self._calc_diagnostics,
            prerequisites_of_calc=input_ticket)

    def velocity_limits(self) -> np.ndarray:
        return self._velocity_limits.copy()

    def priority(self) -> str:
        return self._priority

    def position_limits(self):
        """The joint limits jinv keeps to (rad), or None."""
        return (None if self._position_limits is None
                else self._position_limits.copy())

    def solve(self, sequence, th=None) -> np.ndarray:
        """Joint velocities for one flat sequence (the output's arithmetic);
        with position limits, ``th`` (the joint angles) is required."""
        qdot = np.empty(self._n)
        self._solve(_flat(sequence), self._checked_angles(th), qdot, None)
        return qdot

    def solve_constrained(self, sequence, th, constraints) -> np.ndarray:
        """Joint velocities for one flat sequence with ``constraints`` (k
        rows of [bound, row]: row · q̇ = bound, in mm/s and mm per rad) met
        first: they are the primary task and the sequence's task rows (under
        strict priority its Cartesian rows alone) are solved in their null
        space, within the speed limits and, with position limits, the joint
        limits. The collision guard's re-solve."""
        n = self._n
        rows = np.asarray(constraints, dtype=float).reshape(-1, n + 1)
        task_rows = (self._primary_rows if self._priority == "strict"
                     else self._rows)
        table = np.concatenate([
            rows.ravel(), _flat(sequence)[:task_rows * (n + 1)]])
        row_scale = np.concatenate([np.ones(len(rows)),
                                    self._row_scale[:task_rows]])
        th = self._checked_angles(th)
        qdot = np.empty(n)
        _kernels.jinv_solve(
            table, row_scale, self._inverse_velocity_limits,
            self._inverse_threshold_sq, self._max_damping_sq, len(rows),
            qdot, None, th if self._position_limits is not None else None,
            self._position_limits, self._limit_time_constant)
        return qdot

    def joint_velocity_bounds(self, th=None) -> tuple[np.ndarray, np.ndarray]:
        """The lowest and highest speed (rad/s) each joint may have: its
        speed limit, and with position limits no faster toward a limit
        than closes the distance left in the limit time constant (never a
        push away from a start beyond it): the compiled solve's own."""
        th = self._checked_angles(th)
        low, high = np.empty(self._n), np.empty(self._n)
        _kernels.joint_bounds(
            self._inverse_velocity_limits,
            th if self._position_limits is not None else None,
            self._position_limits, self._limit_time_constant, low, high)
        return low, high

    def diagnostics(self, sequence, th=None) -> np.ndarray:
        """The ``diagnostics`` vector for one flat sequence."""
        out = np.empty(self._n + 6)
        self._diagnose(_flat(sequence), self._checked_angles(th), out)
        return out

    def _checked_angles(self, th):
        # A jinv with limits must not quietly solve without them.
        if th is None and self._position_limits is not None:
            raise ValueError("jinv: this jinv keeps to joint limits; pass th "
                             "(the joint angles)")
        return _flat(th)

    def _solve(self, sequence, th, qdot, spectrum):
        """Writes q̇ into ``qdot`` (and, with ``spectrum``, the squared
        singular values and dampings into it); returns (velocity scale,
        number of singular values, joints held at a limit bound), the number
        -1 on a non-finite sequence or angle."""
        return _kernels.jinv_solve(
            sequence, self._row_scale, self._inverse_velocity_limits,
            self._inverse_threshold_sq, self._max_damping_sq,
            self._primary_rows if self._priority == "strict" else self._rows,
            qdot, spectrum, th if self._position_limits is not None else None,
            self._position_limits, self._limit_time_constant)

    def _angles(self, context):
        return None if self._th is None else self._th.Eval(context)

    def _diagnose(self, sequence, th, out):
        n = self._n
        spectrum = np.empty(2 * n)
        scale, count, held = self._solve(sequence, th, np.empty(n), spectrum)
        out[:] = 0.0
        if count < 0:
            out[n + _FAULT] = 1.0
            return
        sigma = np.sqrt(spectrum[:count])
        out[:count] = sigma
        if count:
            out[n + _CONDITION] = (sigma[0] / sigma[-1] if sigma[-1] > 0
                                   else np.inf)
            out[n + _MANIPULABILITY] = np.prod(sigma)
            out[n + _DAMPING] = np.sqrt(spectrum[n + count - 1])
        out[n + _SCALE] = scale
        out[n + _HELD] = held

    def _calc_vel(self, context, output):
        self._solve(self._y_jacob.Eval(context), self._angles(context),
                    output.get_mutable_value(), None)

    def _calc_diagnostics(self, context, output):
        self._diagnose(self._y_jacob.Eval(context), self._angles(context),
                       output.get_mutable_value())


def _flat(values):
    return (None if values is None
            else np.ascontiguousarray(values, dtype=float).ravel())

