/* The compiled systems' parameter offsets, written by
 * `python -m pa10drake.parameter_table kernels/parameters.h`
 * from pa10drake/parameter_table.py: edit the tables there. */
#ifndef PA10DRAKE_PARAMETERS_H
#define PA10DRAKE_PARAMETERS_H

/* frm_ctrl's parameters. */
#define FC_K_PV 0 /* > 0, s */
#define FC_V_M 1 /* > 0, mm/s */
#define FC_K_PR 2 /* > 0, mm */
#define FC_ARRIVAL_WEIGHTS 3 /* >= 0 (6 values) */
#define FC_ARRIVAL_IN_TOOL 9 /* 0 world axes, 1 the hand's */
#define FC_PARAMS 10

/* ft_cond's parameters. */
#define FT_MASS_KG 0 /* >= 0, kg */
#define FT_COM 1 /* finite, m, sensor frame (3 values) */
#define FT_FILTER_HZ 4 /* >= 0, Hz */
#define FT_DEADBAND_N 5 /* >= 0, N */
#define FT_DEADBAND_NM 6 /* >= 0, N·m */
#define FT_TIMEOUT_S 7 /* > 0, s */
#define FT_TARE_AT_S 8 /* >= 0 (< 0: none), s */
#define FT_PARAMS 9

/* force_ctrl's parameters. */
#define AD_MASS 0 /* > 0, kg, kg·m² (6 values) */
#define AD_DAMPING 6 /* > 0, N·s/m, N·m·s/rad (6 values) */
#define AD_STIFFNESS 12 /* >= 0, N/m, N·m/rad (6 values) */
#define AD_WRENCH_REF 18 /* finite, N, N·m (6 values) */
#define AD_MAX_SPEED_MM_S 24 /* > 0, mm/s */
#define AD_MAX_ANGULAR_SPEED 25 /* > 0, rad/s */
#define AD_MAX_ACCELERATION_MM_S2 26 /* > 0, mm/s² */
#define AD_MAX_ANGULAR_ACCELERATION 27 /* > 0, rad/s² */
#define AD_APPROACH_AXIS 28 /* 0 x, 1 y, 2 z (< 0: none) */
#define AD_APPROACH_SIGN 29 /* +1 or -1 */
#define AD_APPROACH_SPEED 30 /* >= 0, mm/s */
#define AD_CONTACT_N 31 /* >= 0, N */
#define AD_INTEGRAL_GAIN 32 /* >= 0, 1/s (6 values) */
#define AD_TOOL_MASS 38 /* >= 0, kg */
#define AD_PARAMS 39

#endif
