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
    zero (weight 0, or an unconnected mixer input) are left out of the SVD.
    The whole vector is then scaled down, its direction kept, until every
    joint is within its velocity limit. A sequence holding NaN or inf gives
    zero velocity.
    """

    def __init__(self, n_size=NUM_JOINTS, rows=13, m_max=100, *,
                 velocity_limits=None, row_scale=None,
                 singular_threshold=DEFAULT_SINGULAR_THRESHOLD,
                 max_damping=DEFAULT_MAX_DAMPING):
        super().__init__()
        self.set_name("jinv")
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
        self._y_jacob = self.DeclareVectorInputPort(
            "y_jacob", self._rows * (self._n + 1))
        self._vel = self.DeclareVectorOutputPort(
            "vel", self._n, self._calc_vel,
            prerequisites_of_calc={
                self.input_port_ticket(self._y_jacob.get_index())})

    def velocity_limits(self) -> np.ndarray:
        return self._velocity_limits.copy()

    def solve(self, sequence) -> np.ndarray:
        """Joint velocities for one flat sequence (the output's arithmetic)."""
        table = np.asarray(sequence, dtype=float).reshape(
            self._rows, self._n + 1)
        if not np.isfinite(table).all():
            return np.zeros(self._n)
        active = table.any(axis=1)
        if not active.all():
            if not active.any():
                return np.zeros(self._n)
            scaled = table[active] * self._row_scale[active, None]
        else:
            scaled = table * self._row_scale[:, None]
        b = scaled[:, 0]
        A = scaled[:, 1:]
        # The SVD A = U Σ Vᵀ through the eigen-decomposition of the smaller
        # Gram matrix (A Aᵀ = U Σ² Uᵀ, or AᵀA = V Σ² Vᵀ): the same singular
        # values and directions at a fraction of the cost on these sizes.
        if A.shape[0] <= self._n:
            sigma_sq, U = _symmetric_eigen(A @ A.T)
            gain = self._inverse_gain(sigma_sq)
            qdot = A.T @ (U @ (gain * (b @ U)))
        else:
            sigma_sq, V = _symmetric_eigen(A.T @ A)
            gain = self._inverse_gain(sigma_sq)
            qdot = V @ (gain * ((b @ A) @ V))
        ratio = (np.abs(qdot) * self._inverse_velocity_limits).max()
        if ratio > 1.0:
            qdot /= ratio
        return qdot

    def _inverse_gain(self, sigma_sq):
        """1 / (σ² + λ²), λ² = λ_max² (1 − σ²/σ₀²) below σ₀, else 0."""
        sigma_sq = np.maximum(sigma_sq, 0.0)
        damping_sq = self._max_damping_sq * np.maximum(
            0.0, 1.0 - sigma_sq * self._inverse_threshold_sq)
        return 1.0 / (sigma_sq + damping_sq)

    def _calc_vel(self, context, output):
        output.SetFromVector(self.solve(self._y_jacob.Eval(context)))
