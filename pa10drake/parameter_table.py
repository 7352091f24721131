"""The numeric parameters of the compiled systems (and of path, whose step
is Python), one table each.

A compiled system (frm_ctrl, ft_cond, force_ctrl) keeps its parameters in
one numeric parameter vector of the Context, which its C step reads. Each
system's file describes that vector once, as a ParameterTable: every
entry's name, size, unit, default and bound, its offset following from the
order. The system's Python reads and writes by name (``index``, ``check``);
the C side's offsets are the header kernels/parameters.h, written from the
tables by

    python -m pa10drake.parameter_table kernels/parameters.h

(tests/test_parameter_table.py holds the header equal to the tables).
"""

import sys
from dataclasses import dataclass

import numpy as np


@dataclass(frozen=True)
class Parameter:
    """One entry: ``size`` values in ``unit`` (``default`` a tuple of
    them for more than one), ``bound`` in words (the error messages say
    it)."""

    name: str
    unit: str
    default: float | tuple
    bound: str
    size: int = 1


class ParameterTable:
    """The layout of one compiled system's parameter vector."""

    def __init__(self, system, c_prefix, parameters):
        self.system = system
        self.c_prefix = c_prefix
        self.parameters = tuple(parameters)
        self._parameters = {p.name: p for p in self.parameters}
        self._index = {}
        offset = 0
        for parameter in self.parameters:
            self._index[parameter.name] = (
                offset if parameter.size == 1
                else slice(offset, offset + parameter.size))
            offset += parameter.size
        self.size = offset

    def index(self, name):
        """The offset (size 1) or slice of the entry ``name``."""
        return self._index[name]

    def __contains__(self, name):
        return name in self._index

    def default(self, name):
        """The default of the entry ``name`` (a tuple of ``size`` values for
        more than one)."""
        return self._parameters[name].default

    def bound(self, name) -> str:
        return self._parameters[name].bound

    def vector(self, **values) -> np.ndarray:
        """The parameter vector: ``values`` by name, the defaults
        elsewhere (unchecked)."""
        vector = np.zeros(self.size)
        for parameter in self.parameters:
            vector[self.index(parameter.name)] = values.get(
                parameter.name, parameter.default)
        return vector

    def check(self, name, value) -> float:
        """``value`` for the one-value entry ``name`` with the bound "> 0"
        or ">= 0"; ValueError naming the system, the entry and the bound
        otherwise."""
        bound = self.bound(name)
        if not np.isfinite(value) or value < 0 or (bound == "> 0"
                                                   and value == 0):
            raise ValueError(f"{self.system}: {name} must be {bound}, got "
                             f"{value}")
        return float(value)

    def read(self, values) -> dict:
        """The entries of the vector ``values`` by name (arrays for the
        entries of more than one value)."""
        return {parameter.name: values[self.index(parameter.name)]
                for parameter in self.parameters}

    def c_defines(self) -> list[str]:
        lines = [f"/* {self.system}'s parameters. */"]
        for parameter in self.parameters:
            offset = self.index(parameter.name)
            start = offset if parameter.size == 1 else offset.start
            unit = f", {parameter.unit}" if parameter.unit else ""
            size = f" ({parameter.size} values)" if parameter.size > 1 else ""
            lines.append(f"#define {self.c_prefix}_{parameter.name.upper()} "
                         f"{start} /* {parameter.bound}{unit}{size} */")
        lines.append(f"#define {self.c_prefix}_PARAMS {self.size}")
        return lines


def Tables() -> tuple[ParameterTable, ...]:
    """The compiled systems' tables (each declared in its system's file)."""
    from pa10drake.force.admittance_controller import PARAMETERS as ad
    from pa10drake.force.wrench_conditioner import PARAMETERS as ft
    from pa10drake.rmrc.frame_controller import PARAMETERS as fc
    return fc, ft, ad


def KernelHeader() -> str:
    """kernels/parameters.h: every table's offsets as C defines."""
    lines = ["/* The compiled systems' parameter offsets, written by",
             " * `python -m pa10drake.parameter_table kernels/parameters.h`",
             " * from pa10drake/parameter_table.py: edit the tables there. */",
             "#ifndef PA10DRAKE_PARAMETERS_H",
             "#define PA10DRAKE_PARAMETERS_H", ""]
    for table in Tables():
        lines += table.c_defines() + [""]
    lines.append("#endif")
    return "\n".join(lines) + "\n"


if __name__ == "__main__":
    if len(sys.argv) != 2:
        sys.exit("usage: python -m pa10drake.parameter_table HEADER")
    with open(sys.argv[1], "w", encoding="utf-8") as header:
        header.write(KernelHeader())
