/* Signed distances of the collision guard's shape pairs: a sphere or
 * capsule (a segment swept by a ball) against a sphere, capsule, box or
 * cylinder, posed in the world. Lengths in metres, as Drake's. See
 * distance.c. */

#ifndef PA10DRAKE_KERNELS_DISTANCE_H
#define PA10DRAKE_KERNELS_DISTANCE_H

/* A shape's row in clearance_rows' shapes: carrier joint (-1: none), X (12),
 * kind, a, b, c. */
enum { SHAPE_VALUES = 17 };
enum { SHAPE_SPHERE, SHAPE_CAPSULE, SHAPE_BOX, SHAPE_CYLINDER };

/* A shape posed in the world: X_WG and, for a sphere or capsule, its core
 * segment start + t·axis and radius. */
typedef struct {
    const double *values;  /* the SHAPE_VALUES row */
    double X[12];
    double start[3], axis[3];
    double radius;        /* of the core's ball; bounding radius otherwise */
    double bound;         /* a ball about X's origin enclosing the shape */
} Posed;

/* s posed from its row of values, body[j] the pose of joint j's child
 * body in the world. */
void pose_shape(const double *values, const double (*body)[12], Posed *s);

/* The signed distance between A (a sphere or capsule) and B, its witness
 * points pa, pb (world) and the unit normal n from B toward A: pa − pb =
 * d n. Where they overlap, the depth of the deepest point of A's core less
 * its radius. */
double signed_distance(const Posed *A, const Posed *B, double *pa,
                       double *pb, double *n);

#endif
