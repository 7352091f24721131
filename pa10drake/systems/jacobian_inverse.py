"""jinv: joint velocities from a stacked Jacobian sequence, through SVD."""

import numpy as np

from pydrake.systems.framework import BasicVector, LeafSystem

from pa10drake.pa10 import NUM_JOINTS, VELOCITY_LIMITS

try:
    # numpy's LAPACK kernel behind np.linalg.eigh, without the wrapper's
    # checks: about twice as fast on a 6×6 (the input is checked finite).
    from numpy.linalg._umath_linalg import eigh_lo as _symmetric_eigen
except ImportError:  # a numpy that moved it: the public function
    _symmetric_eigen = np.linalg.eigh

# Rows in radians are scaled by this length (mm per rad, frm_ctrl's k_pr) so
# that 1 rad/s of hand or joint rotation weighs as much as 200 mm/s.
DEFAULT_LENGTH_SCALE = 200.0
# A direction is damped when its singular value (mm per rad, after row
# scaling) falls below this; its damping reaches DEFAULT_MAX_DAMPING at zero.
DEFAULT_SINGULAR_THRESHOLD = 20.0
DEFAULT_MAX_DAMPING = 20.0


# The diagnostics output: singular values σ_1 ≥ … ≥ σ_7 (zero-padded; of
# the weighted, row-scaled matrix the solver inverts, the primary rows in
# strict mode), then the condition number σ_max/σ_min, the manipulability
# Π σ_i, the damping λ applied at the smallest singular value, the velocity
# scale applied by the speed limits (1 when none), and 1 on a fault
# (NaN/inf input; the output is then zero).
DIAGNOSTICS_SIZE = NUM_JOINTS + 5
_CONDITION, _MANIPULABILITY, _DAMPING, _SCALE, _FAULT = range(
    NUM_JOINTS, NUM_JOINTS + 5)
DIAGNOSTICS_NAMES = [f"sigma_{i + 1}" for i in range(NUM_JOINTS)] + [
    "condition", "manipulability", "damping", "velocity_scale", "fault"]
PRIORITIES = ("weighted", "strict")
# Singular values below this fraction of the largest count as zero when the
# primary task's row space is taken for the null-space projection.
_RANK_TOLERANCE = 1e-12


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
        output_ports:
        - vel
        - diagnostics

    ``y_jacob`` holds ``rows`` rows of [b_i, A_i] (A_i of n_size entries);
    ``vel`` (n_size, rad/s) minimises |S (A q̇ − b)| with S the row scale
    (rad rows × length_scale), minimum norm in the redundant directions.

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
    The whole vector is then scaled down, its direction kept, until every
    joint is within its velocity limit. A sequence holding NaN or inf gives
    zero velocity.

    ``priority="strict"`` solves the first ``primary_rows`` rows (the
    Cartesian task) as above, then the remaining rows (joint, posture,
    elbow tasks) by damped least squares within the null space of the
    primary rows, so a secondary task never changes the hand's velocity.
    The default ``"weighted"`` is the specification's weighted mixing.

    ``diagnostics`` (12; see DIAGNOSTICS_NAMES): the singular values, the
    condition number, the manipulability, the damping at the smallest
    singular value, the velocity scale applied by the limits, and a fault
    flag. It is computed only when evaluated.
    """

    def __init__(self, n_size=NUM_JOINTS, rows=13, m_max=100, *,
                 velocity_limits=None, row_scale=None,
                 singular_threshold=DEFAULT_SINGULAR_THRESHOLD,
                 max_damping=DEFAULT_MAX_DAMPING, priority="weighted",
                 primary_rows=6):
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
        row_scale = (default_row_scale(self._rows) if row_scale is None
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
        self._vel = self.DeclareVectorOutputPort(
            "vel", self._n, self._calc_vel,
            prerequisites_of_calc=input_ticket)
        # Computed only when evaluated (a logger, a plot): no cost otherwise.
        self._diagnostics = self.DeclareVectorOutputPort(
            "diagnostics", DIAGNOSTICS_SIZE, self._calc_diagnostics,
            prerequisites_of_calc=input_ticket)

    def velocity_limits(self) -> np.ndarray:
        return self._velocity_limits.copy()

    def priority(self) -> str:
        return self._priority

    def solve(self, sequence) -> np.ndarray:
        """Joint velocities for one flat sequence (the output's arithmetic)."""
        return self._solve(sequence, with_diagnostics=False)

    def diagnostics(self, sequence) -> np.ndarray:
        """The ``diagnostics`` vector for one flat sequence."""
        return self._solve(sequence, with_diagnostics=True)

    def _solve(self, sequence, *, with_diagnostics):
        table = np.asarray(sequence, dtype=float).reshape(
            self._rows, self._n + 1)
        if not np.isfinite(table).all():
            return self._diagnostics_of_fault() if with_diagnostics else \
                np.zeros(self._n)
        scaled = table * self._row_scale[:, None]
        if self._priority == "strict":
            primary = _weighted_rows(scaled[:self._primary_rows])
            secondary = _weighted_rows(scaled[self._primary_rows:])
        elif with_diagnostics:
            # The singular values of the rows that carry weight.
            primary = _weighted_rows(scaled)
            secondary = None
        else:
            # All-zero rows add nothing to AᵀA nor to Aᵀb: the same solution
            # without sorting them out.
            primary = scaled
            secondary = None
        if primary is None:
            qdot, sigma_sq, damping_sq = (np.zeros(self._n), np.zeros(0),
                                          np.zeros(0))
        else:
            qdot, sigma_sq, damping_sq, V_r = self._damped_solve(
                primary[:, 1:], primary[:, 0],
                with_basis=secondary is not None)
            if secondary is not None:
                qdot = qdot + self._null_space_solve(secondary, qdot, V_r)
        ratio = (np.abs(qdot) * self._inverse_velocity_limits).max()
        scale = 1.0
        if ratio > 1.0:
            scale = 1.0 / ratio
            qdot *= scale
        if not with_diagnostics:
            return qdot
        return self._diagnostics_of(sigma_sq, damping_sq, scale)

    def _damped_solve(self, A, b, *, with_basis=False):
        """The damped least-squares solution of A q̇ = b, the squared
        singular values and dampings (descending), and an orthonormal basis
        (columns) of A's row space, for the null-space projection."""
        if A.shape[0] <= self._n:
            # A Aᵀ = U Σ² Uᵀ; q̇ = Aᵀ U diag(1/(σ² + λ²)) Uᵀ b = V Σ/(Σ²+λ²) Uᵀ b.
            sigma_sq, U = _symmetric_eigen(A @ A.T)
            sigma_sq = np.maximum(sigma_sq, 0.0)
            damping_sq = self._damping_sq(sigma_sq)
            qdot = A.T @ (U @ ((b @ U) / (sigma_sq + damping_sq)))
            if not with_basis:
                return qdot, sigma_sq[::-1], damping_sq[::-1], None
            keep = sigma_sq > _RANK_TOLERANCE * max(sigma_sq.max(), 1.0)
            V_r = (A.T @ U[:, keep]) / np.sqrt(sigma_sq[keep])
        else:
            # AᵀA = V Σ² Vᵀ; q̇ = V diag(1/(σ² + λ²)) Vᵀ Aᵀ b.
            sigma_sq, V = _symmetric_eigen(A.T @ A)
            sigma_sq = np.maximum(sigma_sq, 0.0)
            damping_sq = self._damping_sq(sigma_sq)
            qdot = V @ (((b @ A) @ V) / (sigma_sq + damping_sq))
            keep = sigma_sq > _RANK_TOLERANCE * max(sigma_sq.max(), 1.0)
            V_r = V[:, keep]
        return qdot, sigma_sq[::-1], damping_sq[::-1], V_r

    def _null_space_solve(self, secondary, qdot_primary, V_r):
        """The secondary rows solved, damped, within the primary task's null
        space N = I − V_r V_rᵀ, after what the primary motion already does."""
        A2 = secondary[:, 1:]
        residual = secondary[:, 0] - A2 @ qdot_primary
        A2N = A2 - (A2 @ V_r) @ V_r.T
        z, _, _, _ = self._damped_solve(A2N, residual)
        return z - V_r @ (V_r.T @ z)

    def _damping_sq(self, sigma_sq):
        """λ² = λ_max² (1 − σ²/σ₀²) below σ₀, else 0."""
        return self._max_damping_sq * np.maximum(
            0.0, 1.0 - sigma_sq * self._inverse_threshold_sq)

    def _diagnostics_of(self, sigma_sq, damping_sq, scale):
        out = np.zeros(DIAGNOSTICS_SIZE)
        sigma = np.sqrt(sigma_sq[:self._n])
        out[:sigma.size] = sigma
        if sigma.size:
            out[_CONDITION] = (sigma[0] / sigma[-1] if sigma[-1] > 0
                               else np.inf)
            out[_MANIPULABILITY] = np.prod(sigma)
            out[_DAMPING] = np.sqrt(damping_sq[sigma.size - 1])
        out[_SCALE] = scale
        return out

    def _diagnostics_of_fault(self):
        out = np.zeros(DIAGNOSTICS_SIZE)
        out[_SCALE] = 0.0
        out[_FAULT] = 1.0
        return out

    def _calc_vel(self, context, output):
        output.SetFromVector(self.solve(self._y_jacob.Eval(context)))

    def _calc_diagnostics(self, context, output):
        output.SetFromVector(self.diagnostics(self._y_jacob.Eval(context)))


def _weighted_rows(table):
    """The rows that carry weight (not all zero), or None."""
    active = table.any(axis=1)
    if active.all():
        return table
    return table[active] if active.any() else None
