"""ft_cond: the wrist sensor's readings made fit for the force loop."""

import numpy as np

from pydrake.systems.framework import BasicVector, EventStatus, LeafSystem

from pa10drake import _kernels
from pa10drake.frames import IDENTITY_FRAME, transform_from_frame
from pa10drake.force.wrench_sensor import checked_wrench
from pa10drake.parameter_table import Parameter, ParameterTable

# status: what the force loop may do with the reading (the compiled step's
# values, defined there once).
OK, STALE, NOT_FINITE, TARING = (_kernels.FT_OK, _kernels.FT_STALE,
                                 _kernels.FT_NOT_FINITE, _kernels.FT_TARING)
STATUS_TEXT = {OK: "ok", STALE: "stale", NOT_FINITE: "not finite",
               TARING: "taring"}

# The numeric parameter vector, the compiled step's too.
PARAMETERS = ParameterTable("ft_cond", "FT", [
    Parameter("mass_kg", "kg", 0.0, ">= 0"),
    Parameter("com", "m, sensor frame", (0.0, 0.0, 0.0), "finite", size=3),
    Parameter("filter_hz", "Hz", 30.0, ">= 0"),
    Parameter("deadband_n", "N", 0.0, ">= 0"),
    Parameter("deadband_nm", "N·m", 0.0, ">= 0"),
    Parameter("timeout_s", "s", 0.05, "> 0"),
    Parameter("tare_at_s", "s", -1.0, ">= 0 (< 0: none)"),
])
_COM, _TARE_AT = PARAMETERS.index("com"), PARAMETERS.index("tare_at_s")
# The memory's layout (a discrete state group): the bias, the filtered
# wrench. The status, the compensated reading and the conditioned wrench are
# groups of their own, the output ports' (no callback reads them out).
_BIAS = slice(0, 6)  # then the filtered wrench (6)


class WrenchConditioner(LeafSystem):
    """Tare, tool gravity compensation, low-pass and deadband; a reading
    that is stale or not finite is never passed on.

    .. pydrake_system::

        name: ft_cond
        input_ports:
        - wrench
        - sample_time
        - frame
        output_ports:
        - wrench
        - compensated
        - status

    ``wrench`` in (6, N and N·m, sensor frame) is the sensor's reading,
    taken at ``sample_time`` (1, s); ``frame`` (12, mm) the tool frame in
    the world, which with the tool's pose in the sensor (flange) frame
    ``tool`` turns the sensor in the world. Every ``period``:

    * ``status`` (1): OK (0), STALE (1: the reading is older than
      ``timeout_s``), NOT_FINITE (2) or TARING (3: before the tare at
      ``tare_at_s``);
    * ``compensated`` (6): the reading less the bias and less the tool's
      weight at its orientation (``mass_kg`` at ``com_mm``, sensor frame):
      the external wrench on the tool, about the flange origin, in the
      flange frame (unfiltered; held while stale or taring, the reading
      itself when not finite);
    * ``wrench`` (6): ``compensated`` through a first-order low-pass
      (cutoff ``filter_hz``; 0: none) and a deadband (``deadband_n`` on
      each force, ``deadband_nm`` on each torque: zero inside, shifted
      outside so that it stays continuous); zero unless OK.

    All three are discrete state, the update's (computed in one compiled
    call, _kernels.wrench_step; the tare takes the tool's weight from the
    same rule, _kernels.tool_weight). The bias
    is discrete state too: ``tare`` (a service, with the arm at rest)
    sets it from the reading now, less the tool's weight; with
    ``tare_at_s`` (not None) that happens once, at that time. The other
    values are numeric parameters (``set_param``), refused with the field
    named when bad.
    """

    def __init__(self, *, tool=IDENTITY_FRAME,
                 mass_kg=PARAMETERS.default("mass_kg"),
                 com_mm=(0.0, 0.0, 0.0),
                 filter_hz=PARAMETERS.default("filter_hz"),
                 deadband_n=PARAMETERS.default("deadband_n"),
                 deadband_nm=PARAMETERS.default("deadband_nm"),
                 timeout_s=PARAMETERS.default("timeout_s"), tare_at_s=None,
                 period=1e-3):
        super().__init__()
        self.set_name("ft_cond")
        if not (np.isfinite(period) and period > 0):
            raise ValueError(f"ft_cond: period must be > 0, got {period}")
        self._period = float(period)
        # The sensor's orientation in the tool frame (row-major).
        self._R_TS = transform_from_frame(
            tool, "ft_cond tool").rotation().inverse().matrix().reshape(-1)
        self._params = self.DeclareNumericParameter(BasicVector(
            self._checked(PARAMETERS.vector(), mass_kg=mass_kg, com_mm=com_mm,
                          filter_hz=filter_hz, deadband_n=deadband_n,
                          deadband_nm=deadband_nm, timeout_s=timeout_s,
                          tare_at_s=tare_at_s)))
        self._memory = self.DeclareDiscreteState(12)
        self._groups = [self._memory] + [
            self.DeclareDiscreteState(BasicVector(initial))
            # No reading yet: taring when a tare is due, else stale.
            for initial in ([STALE if tare_at_s is None else TARING],
                            np.zeros(6), np.zeros(6))]
        self._wrench = self.DeclareVectorInputPort("wrench", 6)
        self._sample_time = self.DeclareVectorInputPort("sample_time", 1)
        self._frame = self.DeclareVectorInputPort("frame", 12)
        self.DeclarePeriodicDiscreteUpdateEvent(period, 0.0, self._update)
        for name, group in zip(("status", "compensated", "wrench"),
                               self._groups[1:]):
            self.DeclareStateOutputPort(name, group)

    @staticmethod
    def _checked(values, **fields) -> np.ndarray:
        values = np.array(values, dtype=float)
        for name, value in fields.items():
            if value is None and name != "tare_at_s":
                continue
            if name == "com_mm":
                com = np.asarray(value, dtype=float)
                if com.shape != (3,) or not np.all(np.isfinite(com)):
                    raise ValueError(f"ft_cond: com_mm must be 3 finite "
                                     f"numbers, got {value}")
                values[_COM] = com / 1000.0
                continue
            if name == "tare_at_s":
                if value is not None and not (np.isfinite(value)
                                              and value >= 0):
                    raise ValueError(f"ft_cond: tare_at_s must be >= 0 or "
                                     f"None, got {value}")
                values[_TARE_AT] = -1.0 if value is None else value
                continue
            if name not in PARAMETERS:
                raise ValueError(f"ft_cond: unknown parameter {name!r}")
            values[PARAMETERS.index(name)] = PARAMETERS.check(name, value)
        return values

    def set_param(self, context, **fields):
        """Sets any of mass_kg, com_mm, filter_hz, deadband_n, deadband_nm,
        timeout_s, tare_at_s in ``context``; ValueError naming the field
        (every value kept) when one is bad."""
        parameter = context.get_mutable_numeric_parameter(self._params)
        parameter.SetFromVector(self._checked(parameter.CopyToVector(),
                                              **fields))

    def get_param(self, context) -> dict:
        values = PARAMETERS.read(
            context.get_numeric_parameter(self._params).CopyToVector())
        values["com"] = values["com"] * 1000.0
        if values["tare_at_s"] < 0:
            values["tare_at_s"] = None
        return {"com_mm" if name == "com" else name: value
                for name, value in values.items()}

    def tare(self, context):
        """Takes the reading now, less the tool's weight, as the bias (the
        arm at rest). ValueError (bias kept) if the reading is not finite."""
        raw = self._wrench.Eval(context)
        if not np.all(np.isfinite(raw)):
            raise ValueError(f"ft_cond.tare: the reading is not finite "
                             f"({raw}); bias kept")
        memory = context.get_mutable_discrete_state(self._memory)
        values = memory.CopyToVector()
        values[_BIAS] = raw - self._gravity(context)
        memory.SetFromVector(values)

    def set_bias(self, context, bias):
        values = context.get_discrete_state(self._memory).CopyToVector()
        values[_BIAS] = checked_wrench(bias, "ft_cond.set_bias: bias")
        context.get_mutable_discrete_state(self._memory).SetFromVector(values)

    def get_bias(self, context) -> np.ndarray:
        return context.get_discrete_state(self._memory).CopyToVector()[_BIAS]

    def _gravity(self, context) -> np.ndarray:
        weight = np.zeros(6)
        _kernels.tool_weight(
            context.get_numeric_parameter(self._params).get_value(),
            self._frame.Eval(context)[:9], self._R_TS, weight)
        return weight

    def _update(self, context, discrete_state):
        # Every group starts as the context's; the step writes them.
        t = context.get_time()
        _kernels.wrench_step(
            self._wrench.Eval(context),
            t - self._sample_time.Eval(context)[0], t, self._period,
            self._frame.Eval(context), self._R_TS,
            context.get_numeric_parameter(self._params).get_value(),
            *(discrete_state.get_mutable_value(group)
              for group in self._groups))
        return EventStatus.Succeeded()
