/* The module pa10drake._kernels: the per-step arithmetic of the RMRC
 * systems, compiled. Each system's Python callback reads its ports and
 * parameters and hands the buffers to one function here, which writes the
 * output in place. On arrays of 7 to 104 doubles a numpy call costs about a
 * microsecond whatever it does; these loops cost tens of nanoseconds.
 * Arguments are float64 buffers (numpy arrays, BasicVector views); matrices
 * may have any strides.
 *
 * This file holds only the method table; each kernel lives in the file of
 * its concern (methods.h says which), with what tests it at its top:
 *   arguments.c   buffer plumbing and checks, all_finite, any_nonzero
 *   frames.c      12-value frames: compose, rotation log, points
 *   kinematics.c  frame_control, compose_frame, jacobian_rows,
 *                 tool_kinematics, weight_rows
 *   joints.c      integrate_joints, servo_step
 *   jinv.c        jinv_solve's arguments; solve.c its arithmetic
 *   clearance.c   clearance_rows; distance.c the shapes' signed distances
 *   wrench.c      wrench_step, admittance_step, stop_step, task_frame_rows
 * The module as a whole is tested by tests/test_kernels.py, and its build
 * (one cp311-abi3 wheel for every supported CPython) by
 * tests/test_model.py::test_model_loads_from_an_installed_wheel and
 * test_wheel_built_here_runs_the_loop_on_another_python. */

#include "methods.h"

static PyMethodDef methods[] = {
    {"any_nonzero", (PyCFunction)(void (*)(void))any_nonzero, METH_FASTCALL,
     "any_nonzero(values) -> True if a value is not zero."},
    {"all_finite", (PyCFunction)(void (*)(void))all_finite, METH_FASTCALL,
     "all_finite(values) -> True if every value is finite."},
    {"frame_control", (PyCFunction)(void (*)(void))frame_control,
     METH_FASTCALL,
     "frame_control(ref, cur, params, tolerance, vel_out) -> state"},
    {"compose_frame", (PyCFunction)(void (*)(void))compose_frame,
     METH_FASTCALL, "compose_frame(T, frame_in, out): out = T o frame_in."},
    {"jacobian_rows", (PyCFunction)(void (*)(void))jacobian_rows,
     METH_FASTCALL, "jacobian_rows(T, vel, jacob, out)"},
    {"tool_kinematics", (PyCFunction)(void (*)(void))tool_kinematics,
     METH_FASTCALL, "tool_kinematics(X_BF, J_BT, tool, frame_out, jacob_out)"},
    {"weight_rows", (PyCFunction)(void (*)(void))weight_rows, METH_FASTCALL,
     "weight_rows(out, first_row, columns, weights, rows_in)"},
    {"integrate_joints", (PyCFunction)(void (*)(void))integrate_joints,
     METH_FASTCALL, "integrate_joints(q, v_applied, vel, q_max, v_max, a_max, dt, q_next, "
     "v_next)"},
    {"servo_step", (PyCFunction)(void (*)(void))servo_step, METH_FASTCALL,
     "servo_step(command, measured, servo, tau, dt, integral_gain, limits, "
     "desired, acceleration)"},
    {"jinv_solve", (PyCFunction)(void (*)(void))jinv_solve, METH_FASTCALL,
     "jinv_solve(table, row_scale, inverse_limits, inverse_threshold_sq, "
     "max_damping_sq, primary_rows, qdot_out, spectrum_out, th, "
     "position_limits, limit_time_constant) -> (scale, count, clamped)"},
    {"joint_bounds", (PyCFunction)(void (*)(void))joint_bounds,
     METH_FASTCALL,
     "joint_bounds(inverse_limits, th, position_limits, "
     "limit_time_constant, low_out, high_out): the speeds jinv_solve keeps"},
    {"clearance_rows", (PyCFunction)(void (*)(void))clearance_rows,
     METH_FASTCALL,
     "clearance_rows(chain, th, shapes, pairs, influence, safety, rate, vel, "
     "rows_out, witness_out) -> (count, violated, nearest, min_distance)"},
    {"wrench_step", (PyCFunction)(void (*)(void))wrench_step, METH_FASTCALL,
     "wrench_step(wrench, age, t, period, frame, R_TS, params, memory, "
     "status, compensated, wrench_out)"},
    {"admittance_step", (PyCFunction)(void (*)(void))admittance_step,
     METH_FASTCALL,
     "admittance_step(wrench, status, frame, R_TS, p_ST, params, "
     "tool_frame, period, t, memory, contact_time, vel)"},
    {"stop_step", (PyCFunction)(void (*)(void))stop_step, METH_FASTCALL,
     "stop_step(wrench, limits, t, state)"},
    {"task_frame_rows", (PyCFunction)(void (*)(void))task_frame_rows,
     METH_FASTCALL, "task_frame_rows(y_jacob, frame, out)"},
    {"tool_weight", (PyCFunction)(void (*)(void))tool_weight, METH_FASTCALL,
     "tool_weight(params, R_WT, R_TS, out): the tool's weight on the sensor"},
    {"tool_point_wrench", (PyCFunction)(void (*)(void))tool_point_wrench,
     METH_FASTCALL, "tool_point_wrench(wrench_S, frame, R_TS, p_ST, "
     "tool_frame, out)"},
    {NULL, NULL, 0, NULL},
};

static struct PyModuleDef module = {
    PyModuleDef_HEAD_INIT, "pa10drake._kernels",
    "The per-step arithmetic of the RMRC systems, compiled.", -1, methods,
};

PyMODINIT_FUNC PyInit__kernels(void)
{
    PyObject *m = PyModule_Create(&module);
    if (m != NULL && add_wrench_constants(m) < 0) {
        Py_DECREF(m);
        return NULL;
    }
    return m;
}
