/* The module's functions, one per kernel, each defined in the file of its
 * concern; module.c lists them in the method table. All are METH_FASTCALL:
 * (self, args, nargs). */

#ifndef PA10DRAKE_KERNELS_METHODS_H
#define PA10DRAKE_KERNELS_METHODS_H

#define PY_SSIZE_T_CLEAN
#include <Python.h>

#define KERNEL(name) \
    PyObject *name(PyObject *self, PyObject *const *args, Py_ssize_t nargs)

/* arguments.c */
KERNEL(all_finite);
KERNEL(any_nonzero);
/* kinematics.c */
KERNEL(frame_control);
KERNEL(compose_frame);
KERNEL(jacobian_rows);
KERNEL(tool_kinematics);
KERNEL(weight_rows);
/* joints.c */
KERNEL(integrate_joints);
KERNEL(servo_step);
/* jinv.c */
KERNEL(jinv_solve);
KERNEL(joint_bounds);
/* clearance.c */
KERNEL(clearance_rows);
/* wrench.c */
KERNEL(wrench_step);
KERNEL(admittance_step);
KERNEL(stop_step);
KERNEL(task_frame_rows);
KERNEL(tool_weight);
KERNEL(tool_point_wrench);

#undef KERNEL

/* wrench.c: ft_cond's status values, the module's FT_OK ... FT_TARING. */
int add_wrench_constants(PyObject *module);

#endif
