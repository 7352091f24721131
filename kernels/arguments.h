/* The argument plumbing every kernel shares: float64 buffers taken from
 * numpy arrays and BasicVector views (held in a Buffer until released),
 * strided matrices copied row-major, the argument count, and the value
 * predicates the kernels and Python both use. See arguments.c. */

#ifndef PA10DRAKE_KERNELS_ARGUMENTS_H
#define PA10DRAKE_KERNELS_ARGUMENTS_H

#define PY_SSIZE_T_CLEAN
#include <Python.h>

/* A buffer view a kernel holds; release() frees the held ones. */
typedef struct {
    Py_buffer view;
    int held;
} Buffer;

void release(Buffer *buffers, int count);

/* A contiguous (writable if asked) vector of doubles of size values, or any
 * size when size < 0 (then *size_out, if given, receives it); NULL and a
 * TypeError or ValueError naming `what` otherwise. */
double *vector(PyObject *obj, Buffer *buffer, int writable, Py_ssize_t size,
               const char *what, Py_ssize_t *size_out);

/* A rows × cols matrix of doubles with any strides, copied row-major into
 * dst; -1 and an error naming `what` otherwise. */
int matrix(PyObject *obj, Py_ssize_t rows, Py_ssize_t cols, double *dst,
           const char *what);

/* A 6 × n Jacobian's n from its size; -1 (and an error) if not 6 × n. */
Py_ssize_t jacobian_columns(Py_ssize_t size, const char *what);

/* -1 and a TypeError when nargs is not expected. */
int check_count(Py_ssize_t nargs, Py_ssize_t expected, const char *name);

int all_finite_values(const double *x, Py_ssize_t n);
int any_nonzero_values(const double *x, Py_ssize_t n);

#endif
