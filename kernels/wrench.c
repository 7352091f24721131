/* The force loop's steps: ft_cond's conditioning of the wrist sensor's
 * wrench (wrench_step: gravity compensation, tare, filter, deadband, stale
 * and non-finite readings), force_ctrl's admittance (admittance_step: the
 * mass-damper-spring velocity, the approach until contact, acceleration and
 * speed caps), force_stop's latch (stop_step), the task frame's rows
 * (task_frame_rows), and the two rules the Python side shares with these
 * steps: the tool's weight (tool_weight, ft_cond's tare) and the wrench
 * about the tool point (tool_point_wrench, force_ctrl's wrench output);
 * ft_cond's status values are the module's FT_OK ... FT_TARING.
 *
 * Tested by tests/test_force.py:
 *   test_admittance_step_response_matches_the_mass_damper_spring_model,
 *   test_gravity_compensation_of_a_1_kg_tool_through_its_orientations,
 *   test_conditioning_compensates_filters_and_deadbands_as_specified,
 *   test_stale_and_nan_wrenches_stop_the_force_loop_within_two_periods,
 *   test_force_above_the_limit_stops_the_arm_and_latches_until_reset,
 *   test_the_mixer_hands_axes_to_the_force_rows_in_the_tool_frame (the
 *   task frame's rows), and
 *   test_press_and_slide_on_the_table_holds_10_n_while_sliding_200_mm.
 */

#include "arguments.h"
#include "frames.h"
#include "methods.h"
#include "parameters.h"

#include <math.h>
#include <string.h>

/* ft_cond's layouts (wrench_conditioner.py): memory = bias (6), filtered
 * (6); params as parameters.h has them (FT_*). */
enum { FT_OK = 0, FT_STALE = 1, FT_NOT_FINITE = 2, FT_TARING = 3 };

int add_wrench_constants(PyObject *module)
{
    return (PyModule_AddIntConstant(module, "FT_OK", FT_OK) < 0 ||
            PyModule_AddIntConstant(module, "FT_STALE", FT_STALE) < 0 ||
            PyModule_AddIntConstant(module, "FT_NOT_FINITE",
                                    FT_NOT_FINITE) < 0 ||
            PyModule_AddIntConstant(module, "FT_TARING", FT_TARING) < 0)
        ? -1 : 0;
}
#define FT_MEMORY 12
static const double STANDARD_GRAVITY = 9.81; /* Drake's default, m/s² */

/* The tool's weight on the sensor (6, sensor frame S): mass at com (S),
 * R_WS = R_WT R_TS. */
static void gravity_wrench(const double *params, const double *R_WT,
                           const double *R_TS, double *out)
{
    double mass = params[FT_MASS_KG];
    for (int j = 0; j < 3; ++j) {
        /* F_S = R_WSᵀ (0, 0, −g m): the world z row of R_WS. */
        out[j] = -STANDARD_GRAVITY * mass *
                 (R_WT[6] * R_TS[j] + R_WT[7] * R_TS[3 + j] +
                  R_WT[8] * R_TS[6 + j]);
    }
    cross3(params + FT_COM, out, out + 3);
}

/* ft_cond's step from the reading raw: memory (in place), the status, the
 * compensated reading (held while stale or taring) and the wrench (the
 * filtered one through the deadband, zero unless OK). */
static void condition(const double *raw, double age, double t, double period,
                      const double *frame, const double *R_TS,
                      const double *p, double *memory, double *status,
                      double *compensated, double *wrench)
{
    double *bias = memory, *filtered = memory + 6;
    double timeout = p[FT_TIMEOUT_S], tare_at = p[FT_TARE_AT_S],
           filter_hz = p[FT_FILTER_HZ];
    if (!all_finite_values(raw, 6)) {
        *status = FT_NOT_FINITE;
        memcpy(compensated, raw, 6 * sizeof(double));
    } else if (age > timeout) {
        *status = FT_STALE;
    } else {
        double gravity[6];
        gravity_wrench(p, frame, R_TS, gravity);
        if (tare_at >= 0 && fabs(t - tare_at) < 0.5 * period) {
            for (int j = 0; j < 6; ++j) {
                bias[j] = raw[j] - gravity[j];
            }
        }
        if (tare_at >= 0 && t < tare_at - 0.5 * period) {
            *status = FT_TARING;
        } else {
            /* A fresh start after a gap keeps no memory of old readings. */
            int fresh = *status != FT_OK || filter_hz == 0.0;
            double alpha = 1.0 - exp(-6.283185307179586 * filter_hz * period);
            for (int j = 0; j < 6; ++j) {
                compensated[j] = raw[j] - bias[j] - gravity[j];
                filtered[j] = fresh ? compensated[j]
                    : filtered[j] + alpha * (compensated[j] - filtered[j]);
            }
            *status = FT_OK;
        }
    }
    for (int j = 0; j < 6; ++j) {
        double shrunk = fabs(filtered[j]) -
                        (j < 3 ? p[FT_DEADBAND_N] : p[FT_DEADBAND_NM]);
        wrench[j] = *status != FT_OK || shrunk <= 0.0 ? 0.0
                    : copysign(shrunk, filtered[j]);
    }
}

/* wrench_step(raw, age, t, period, frame, R_TS, params, memory, status,
 * compensated, wrench): ft_cond's periodic update, each state group
 * written in place (the Python docstring says what). */
PyObject *wrench_step(PyObject *self, PyObject *const *args,
                      Py_ssize_t nargs)
{
    if (check_count(nargs, 11, "wrench_step") < 0) {
        return NULL;
    }
    Buffer b[8] = {{{0}}};
    PyObject *result = NULL;
    const double *raw = vector(args[0], &b[0], 0, 6, "wrench", NULL);
    double age = raw ? PyFloat_AsDouble(args[1]) : 0.0;
    double t = raw ? PyFloat_AsDouble(args[2]) : 0.0;
    double period = raw ? PyFloat_AsDouble(args[3]) : 0.0;
    const double *frame = raw && !PyErr_Occurred()
        ? vector(args[4], &b[1], 0, 12, "frame", NULL) : NULL;
    const double *R_TS = frame ? vector(args[5], &b[2], 0, 9, "R_TS", NULL)
                               : NULL;
    const double *p = R_TS ? vector(args[6], &b[3], 0, FT_PARAMS, "params",
                                    NULL) : NULL;
    double *memory = p ? vector(args[7], &b[4], 1, FT_MEMORY, "memory", NULL)
                       : NULL;
    double *status = memory ? vector(args[8], &b[5], 1, 1, "status", NULL)
                            : NULL;
    double *compensated = status
        ? vector(args[9], &b[6], 1, 6, "compensated", NULL) : NULL;
    double *wrench = compensated
        ? vector(args[10], &b[7], 1, 6, "wrench_out", NULL) : NULL;
    if (wrench != NULL) {
        condition(raw, age, t, period, frame, R_TS, p, memory, status,
                  compensated, wrench);
        Py_INCREF(Py_None);
        result = Py_None;
    }
    release(b, 8);
    return result;
}

/* force_ctrl's layouts (admittance_controller.py): params as parameters.h
 * has them (AD_*); memory = v (6, m/s and rad/s, control frame), anchor
 * (12), anchored, the integral of the force error (6, N·s, N·m·s). */
#define AD_MEMORY 25
#define AD_INTEGRAL 19

/* The sensor's wrench (6, about the flange origin, frame S) about the tool
 * point, in the control frame (R_CS = R_TS in the tool frame, R_WT R_TS in
 * the world's). */
static void control_wrench(const double *wrench_S, const double *frame,
                           const double *R_TS, const double *p_ST,
                           int tool_frame, double *out)
{
    double torque_T[3], moment[3], R_CS[9];
    cross3(p_ST, wrench_S, moment);
    for (int j = 0; j < 3; ++j) {
        torque_T[j] = wrench_S[3 + j] - moment[j];
    }
    if (tool_frame) {
        memcpy(R_CS, R_TS, sizeof R_CS);
    } else {
        multiply3(frame, R_TS, R_CS);
    }
    for (int r = 0; r < 3; ++r) {
        out[r] = out[3 + r] = 0.0;
        for (int k = 0; k < 3; ++k) {
            out[r] += R_CS[3 * r + k] * wrench_S[k];
            out[3 + r] += R_CS[3 * r + k] * torque_T[k];
        }
    }
}

/* v (3) scaled down to |v| <= limit; 1 if it was. */
static int cap_norm(double *v, double limit)
{
    double norm = sqrt(v[0] * v[0] + v[1] * v[1] + v[2] * v[2]);
    if (norm > limit) {
        for (int j = 0; j < 3; ++j) {
            v[j] *= limit / norm;
        }
        return 1;
    }
    return 0;
}

/* The displacement (6: m, and the rotation vector) of the hand frame from
 * the anchor, in the axes of R_WC. */
static void displacement(const double *frame, const double *anchor,
                         const double *R_WC, double *x)
{
    double R[9], w[3];
    for (int r = 0; r < 3; ++r) {
        for (int c = 0; c < 3; ++c) {
            /* R = R_WT R_WAᵀ */
            R[3 * r + c] = frame[3 * r] * anchor[3 * c] +
                           frame[3 * r + 1] * anchor[3 * c + 1] +
                           frame[3 * r + 2] * anchor[3 * c + 2];
        }
    }
    rotation_log(R, w);
    for (int r = 0; r < 3; ++r) {
        x[r] = x[3 + r] = 0.0;
        for (int k = 0; k < 3; ++k) {
            x[r] += R_WC[3 * k + r] * (frame[9 + k] - anchor[9 + k]) / 1000.0;
            x[3 + r] += R_WC[3 * k + r] * w[k];
        }
    }
}

/* The admittance's velocity over one step, the wrench F_C and the
 * displacement x held: exact for M dv/dt + D v = F − F_ref − K x, then the
 * approach (contact latched at t), the acceleration caps and the speed
 * caps. */
static void admittance_velocity(const double *p, const double *F,
                                const double *x, double dt, double t,
                                double *v, double *contact_time,
                                double *integral)
{
    double v_new[6], error[6];
    int axis = (int)p[AD_APPROACH_AXIS];
    /* Out of contact the integral holds. */
    int in_contact = axis < 0 || !isnan(*contact_time);
    for (int j = 0; j < 6; ++j) {
        /* The sensor feels the tool's inertia as part of the push: with
         * tool_mass, that much is taken off the linear axes' mass. */
        double M = p[AD_MASS + j] - (j < 3 ? p[AD_TOOL_MASS] : 0.0),
               D = p[AD_DAMPING + j], K = p[AD_STIFFNESS + j];
        error[j] = F[j] - p[AD_WRENCH_REF + j] - K * x[j];
        double steady = (error[j] + p[AD_INTEGRAL_GAIN + j] * integral[j]) / D;
        v_new[j] = steady + (v[j] - steady) * exp(-dt * D / M);
    }
    if (axis >= 0 && isnan(*contact_time)) {
        double sign = p[AD_APPROACH_SIGN];
        /* The surface pushes back against the pressing direction. */
        if (-sign * F[axis] >= p[AD_CONTACT_N]) {
            *contact_time = t;
        } else {
            v_new[axis] = sign * p[AD_APPROACH_SPEED] / 1000.0;
        }
    }
    for (int block = 0; block < 2; ++block) {
        double change[3];
        for (int j = 0; j < 3; ++j) {
            change[j] = v_new[3 * block + j] - v[3 * block + j];
        }
        int capped = cap_norm(
            change, (block ? p[AD_MAX_ANGULAR_ACCELERATION]
                           : p[AD_MAX_ACCELERATION_MM_S2] / 1000.0) * dt);
        for (int j = 0; j < 3; ++j) {
            v[3 * block + j] += change[j];
        }
        capped |= cap_norm(v + 3 * block, block ? p[AD_MAX_ANGULAR_SPEED]
                                                : p[AD_MAX_SPEED_MM_S] / 1000.0);
        /* Anti-windup: the integral holds at the caps (and out of
         * contact). */
        for (int j = 3 * block; j < 3 * block + 3; ++j) {
            if (in_contact && !capped && p[AD_INTEGRAL_GAIN + j] > 0.0) {
                integral[j] += error[j] * dt;
            }
        }
    }
}

/* admittance_step(wrench, status, frame, R_TS, p_ST, params, tool_frame,
 * period, t, memory, contact_time, vel): force_ctrl's periodic update, each
 * state group written in place; vel = [R_WC v (mm/s); R_WC ω]. */
PyObject *admittance_step(PyObject *self, PyObject *const *args,
                          Py_ssize_t nargs)
{
    if (check_count(nargs, 12, "admittance_step") < 0) {
        return NULL;
    }
    Buffer b[8] = {{{0}}};
    PyObject *result = NULL;
    const double *wrench = vector(args[0], &b[0], 0, 6, "wrench", NULL);
    double status = wrench ? PyFloat_AsDouble(args[1]) : 0.0;
    const double *frame = wrench && !PyErr_Occurred()
        ? vector(args[2], &b[1], 0, 12, "frame", NULL) : NULL;
    const double *R_TS = frame ? vector(args[3], &b[2], 0, 9, "R_TS", NULL)
                               : NULL;
    const double *p_ST = R_TS ? vector(args[4], &b[3], 0, 3, "p_ST", NULL)
                              : NULL;
    const double *p = p_ST ? vector(args[5], &b[4], 0, AD_PARAMS, "params",
                                    NULL) : NULL;
    int tool_frame = p ? PyObject_IsTrue(args[6]) : 0;
    double dt = p ? PyFloat_AsDouble(args[7]) : 0.0;
    double t = p ? PyFloat_AsDouble(args[8]) : 0.0;
    double *memory = p && !PyErr_Occurred()
        ? vector(args[9], &b[5], 1, AD_MEMORY, "memory", NULL) : NULL;
    double *contact_time = memory
        ? vector(args[10], &b[6], 1, 1, "contact_time", NULL) : NULL;
    double *vel = contact_time ? vector(args[11], &b[7], 1, 6, "vel", NULL)
                               : NULL;
    if (vel == NULL) {
        goto done;
    }
    static const double identity[9] = {1, 0, 0, 0, 1, 0, 0, 0, 1};
    const double *R_WC = tool_frame ? frame : identity;
    double *v = memory, *anchor = memory + 6;
    if (status != FT_OK) {
        memset(v, 0, 6 * sizeof(double));
    } else {
        if (memory[18] == 0.0) {
            memcpy(anchor, frame, 12 * sizeof(double));
            memory[18] = 1.0;
        }
        double F[6], x[6];
        displacement(frame, anchor, R_WC, x);
        control_wrench(wrench, frame, R_TS, p_ST, tool_frame, F);
        admittance_velocity(p, F, x, dt, t, v, contact_time,
                            memory + AD_INTEGRAL);
    }
    for (int r = 0; r < 3; ++r) {
        vel[r] = vel[3 + r] = 0.0;
        for (int k = 0; k < 3; ++k) {
            vel[r] += R_WC[3 * r + k] * v[k] * 1000.0;
            vel[3 + r] += R_WC[3 * r + k] * v[3 + k];
        }
    }
    Py_INCREF(Py_None);
    result = Py_None;
done:
    release(b, 8);
    return result;
}

/* tool_weight(params, R_WT, R_TS, out): the tool's weight on the sensor
 * (6, sensor frame) for ft_cond's params, the one rule ft_cond's tare and
 * its step both use. */
PyObject *tool_weight(PyObject *self, PyObject *const *args, Py_ssize_t nargs)
{
    if (check_count(nargs, 4, "tool_weight") < 0) {
        return NULL;
    }
    Buffer b[4] = {{{0}}};
    PyObject *result = NULL;
    const double *p = vector(args[0], &b[0], 0, FT_PARAMS, "params", NULL);
    const double *R_WT = p ? vector(args[1], &b[1], 0, 9, "R_WT", NULL) : NULL;
    const double *R_TS = R_WT ? vector(args[2], &b[2], 0, 9, "R_TS", NULL)
                              : NULL;
    double *out = R_TS ? vector(args[3], &b[3], 1, 6, "out", NULL) : NULL;
    if (out != NULL) {
        gravity_wrench(p, R_WT, R_TS, out);
        Py_INCREF(Py_None);
        result = Py_None;
    }
    release(b, 4);
    return result;
}

/* tool_point_wrench(wrench_S, frame, R_TS, p_ST, tool_frame, out): the
 * sensor's wrench about the tool point in force_ctrl's control frame, the
 * one rule its output port and its step both use. */
PyObject *tool_point_wrench(PyObject *self, PyObject *const *args,
                            Py_ssize_t nargs)
{
    if (check_count(nargs, 6, "tool_point_wrench") < 0) {
        return NULL;
    }
    Buffer b[5] = {{{0}}};
    PyObject *result = NULL;
    const double *wrench = vector(args[0], &b[0], 0, 6, "wrench_S", NULL);
    const double *frame = wrench ? vector(args[1], &b[1], 0, 12, "frame",
                                          NULL) : NULL;
    const double *R_TS = frame ? vector(args[2], &b[2], 0, 9, "R_TS", NULL)
                               : NULL;
    const double *p_ST = R_TS ? vector(args[3], &b[3], 0, 3, "p_ST", NULL)
                              : NULL;
    int tool_frame = p_ST ? PyObject_IsTrue(args[4]) : 0;
    double *out = p_ST && tool_frame >= 0
        ? vector(args[5], &b[4], 1, 6, "out", NULL) : NULL;
    if (out != NULL) {
        control_wrench(wrench, frame, R_TS, p_ST, tool_frame, out);
        Py_INCREF(Py_None);
        result = Py_None;
    }
    release(b, 5);
    return result;
}

/* stop_step(wrench, limits, t, state): force_stop's periodic update in
 * place on state = [reason, when, value]: while running (reason 0), a
 * force |F| above limits[0] latches reason 1, a torque |τ| above limits[1]
 * reason 2 (a reading that is not finite compares false: no stop). */
PyObject *stop_step(PyObject *self, PyObject *const *args,
                    Py_ssize_t nargs)
{
    if (check_count(nargs, 4, "stop_step") < 0) {
        return NULL;
    }
    Buffer b[3] = {{{0}}};
    PyObject *result = NULL;
    const double *w = vector(args[0], &b[0], 0, 6, "wrench", NULL);
    const double *limits = w ? vector(args[1], &b[1], 0, 2, "limits", NULL)
                             : NULL;
    double t = limits ? PyFloat_AsDouble(args[2]) : 0.0;
    double *state = limits && !PyErr_Occurred()
        ? vector(args[3], &b[2], 1, 3, "state", NULL) : NULL;
    if (state != NULL) {
        double force = sqrt(w[0] * w[0] + w[1] * w[1] + w[2] * w[2]);
        double torque = sqrt(w[3] * w[3] + w[4] * w[4] + w[5] * w[5]);
        if (state[0] == 0.0 && force > limits[0]) {
            state[0] = 1.0, state[1] = t, state[2] = force;
        } else if (state[0] == 0.0 && torque > limits[1]) {
            state[0] = 2.0, state[1] = t, state[2] = torque;
        }
        Py_INCREF(Py_None);
        result = Py_None;
    }
    release(b, 3);
    return result;
}

/* task_frame_rows(y_jacob, frame, out): the 6 rows [b_i, A_i] (8 columns)
 * of a world-frame hand sequence in the axes of frame's rotation R_WC
 * (R_WCᵀ on the linear rows and on the angular rows). */
PyObject *task_frame_rows(PyObject *self, PyObject *const *args,
                          Py_ssize_t nargs)
{
    if (check_count(nargs, 3, "task_frame_rows") < 0) {
        return NULL;
    }
    Buffer b[3] = {{{0}}};
    PyObject *result = NULL;
    const double *in = vector(args[0], &b[0], 0, 48, "y_jacob", NULL);
    const double *R = in ? vector(args[1], &b[1], 0, 12, "frame", NULL)
                         : NULL;
    double *out = R ? vector(args[2], &b[2], 1, 48, "out", NULL) : NULL;
    if (out != NULL) {
        double rows[48];
        for (int block = 0; block < 2; ++block) {
            for (int r = 0; r < 3; ++r) {
                for (int c = 0; c < 8; ++c) {
                    double sum = 0.0;
                    for (int k = 0; k < 3; ++k) {
                        sum += R[3 * k + r] * in[(3 * block + k) * 8 + c];
                    }
                    rows[(3 * block + r) * 8 + c] = sum;
                }
            }
        }
        memcpy(out, rows, sizeof rows);
        Py_INCREF(Py_None);
        result = Py_None;
    }
    release(b, 3);
    return result;
}
