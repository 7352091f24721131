"""The compiled systems' parameter tables: the C header written from them,
the systems' defaults and accessors read through them."""

from pathlib import Path

import numpy as np
import pytest

from pa10drake.force.admittance_controller import AdmittanceController
from pa10drake.force.wrench_conditioner import WrenchConditioner
from pa10drake.parameter_table import KernelHeader, Tables
from pa10drake.rmrc.frame_controller import FrameController

HEADER = Path(__file__).resolve().parents[1] / "kernels" / "parameters.h"


def test_the_kernels_header_is_the_one_the_tables_write():
    assert HEADER.read_text(encoding="utf-8") == KernelHeader(), (
        "kernels/parameters.h is out of date: run `python -m "
        "pa10drake.parameter_table kernels/parameters.h` and rebuild")


def test_each_table_lays_its_entries_end_to_end():
    for table in Tables():
        offsets = []
        for parameter in table.parameters:
            index = table.index(parameter.name)
            start = index if parameter.size == 1 else index.start
            offsets.append((start, parameter.size))
            assert np.size(parameter.default) == parameter.size, \
                parameter.name
        ends = [0] + [start + size for start, size in offsets]
        assert [start for start, _ in offsets] == ends[:-1], table.system
        assert ends[-1] == table.size


def test_the_systems_defaults_are_the_tables():
    frm_ctrl = FrameController()
    context = frm_ctrl.CreateDefaultContext()
    table = Tables()[0]
    assert frm_ctrl.get_param(context) == tuple(
        table.default(name) for name in ("k_pv", "v_m", "k_pr")) == (
            1.0, 200.0, 200.0)
    np.testing.assert_array_equal(frm_ctrl.get_arrival_weights(context),
                                  table.default("arrival_weights"))
    for system, table, renamed in (
            (WrenchConditioner(), Tables()[1], {"com": "com_mm"}),
            (AdmittanceController(), Tables()[2], {})):
        got = system.get_param(system.CreateDefaultContext())
        for parameter in table.parameters:
            name = renamed.get(parameter.name, parameter.name)
            if name in ("approach_axis", "approach_sign", "tare_at_s"):
                continue  # given as an axis name, or None: not numbers
            np.testing.assert_array_equal(got[name], parameter.default,
                                          err_msg=name)


@pytest.mark.parametrize("system, name, value, words", [
    (WrenchConditioner, "timeout_s", 0.0, "ft_cond: timeout_s must be > 0"),
    (WrenchConditioner, "filter_hz", -1.0, "ft_cond: filter_hz must be >= 0"),
    (AdmittanceController, "max_speed_mm_s", 0.0,
     "force_ctrl: max_speed_mm_s must be > 0"),
    (AdmittanceController, "contact_n", np.nan,
     "force_ctrl: contact_n must be >= 0"),
    (AdmittanceController, "damping", (1.0,) * 5 + (0.0,),
     "force_ctrl: damping must be 6 numbers > 0"),
])
def test_a_bad_value_names_the_table_bound_and_keeps_the_old(
        system, name, value, words):
    system = system()
    context = system.CreateDefaultContext()
    before = system.get_param(context)
    with pytest.raises(ValueError, match=words):
        system.set_param(context, **{name: value})
    after = system.get_param(context)
    for key in before:
        np.testing.assert_array_equal(after[key], before[key])


def test_the_approach_is_not_a_settable_number():
    controller = AdmittanceController()
    with pytest.raises(ValueError, match="unknown parameter 'approach_axis'"):
        controller.set_param(controller.CreateDefaultContext(),
                             approach_axis=2.0)
