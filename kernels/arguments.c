/* The argument plumbing: float64 buffers from numpy arrays and BasicVector
 * views, strided matrices, argument counts, and the two value predicates
 * (all_finite, any_nonzero) that Python calls directly too.
 *
 * Tested by tests/test_kernels.py::test_kernels_refuse_wrong_buffers_by_name
 * (each refusal names its argument), and through every kernel's tests. */

#include "arguments.h"
#include "methods.h"

#include <math.h>

void release(Buffer *buffers, int count)
{
    for (int i = 0; i < count; ++i) {
        if (buffers[i].held) {
            PyBuffer_Release(&buffers[i].view);
            buffers[i].held = 0;
        }
    }
}

static int is_double(const Py_buffer *view)
{
    const char *f = view->format;
    if (view->itemsize != sizeof(double) || f == NULL) {
        return 0;
    }
    if (*f == '<' || *f == '=' || *f == '@') {
        ++f;
    }
    return f[0] == 'd' && f[1] == '\0';
}

double *vector(PyObject *obj, Buffer *buffer, int writable, Py_ssize_t size,
               const char *what, Py_ssize_t *size_out)
{
    int flags = PyBUF_C_CONTIGUOUS | PyBUF_FORMAT;
    if (writable) {
        flags |= PyBUF_WRITABLE;
    }
    if (PyObject_GetBuffer(obj, &buffer->view, flags) < 0) {
        PyErr_Format(PyExc_TypeError,
                     "%s: expected a contiguous%s float64 array", what,
                     writable ? " writable" : "");
        return NULL;
    }
    buffer->held = 1;
    if (!is_double(&buffer->view)) {
        PyErr_Format(PyExc_TypeError, "%s: expected float64 values", what);
        return NULL;
    }
    Py_ssize_t count = buffer->view.len / (Py_ssize_t)sizeof(double);
    if (size >= 0 && count != size) {
        PyErr_Format(PyExc_ValueError, "%s: expected %zd values, got %zd",
                     what, size, count);
        return NULL;
    }
    if (size_out != NULL) {
        *size_out = count;
    }
    return (double *)buffer->view.buf;
}

int matrix(PyObject *obj, Py_ssize_t rows, Py_ssize_t cols, double *dst,
           const char *what)
{
    Py_buffer view;
    if (PyObject_GetBuffer(obj, &view, PyBUF_RECORDS_RO) < 0) {
        PyErr_Format(PyExc_TypeError, "%s: expected a float64 matrix", what);
        return -1;
    }
    int ok = is_double(&view) && view.ndim == 2 && view.shape[0] == rows &&
             view.shape[1] == cols;
    if (!ok) {
        PyErr_Format(PyExc_ValueError, "%s: expected a %zd x %zd float64 "
                     "matrix", what, rows, cols);
        PyBuffer_Release(&view);
        return -1;
    }
    const char *base = (const char *)view.buf;
    for (Py_ssize_t i = 0; i < rows; ++i) {
        for (Py_ssize_t j = 0; j < cols; ++j) {
            dst[i * cols + j] = *(const double *)(
                base + i * view.strides[0] + j * view.strides[1]);
        }
    }
    PyBuffer_Release(&view);
    return 0;
}

int all_finite_values(const double *x, Py_ssize_t n)
{
    for (Py_ssize_t i = 0; i < n; ++i) {
        if (!isfinite(x[i])) {
            return 0;
        }
    }
    return 1;
}

int any_nonzero_values(const double *x, Py_ssize_t n)
{
    for (Py_ssize_t i = 0; i < n; ++i) {
        if (x[i] != 0.0) {
            return 1;
        }
    }
    return 0;
}

Py_ssize_t jacobian_columns(Py_ssize_t size, const char *what)
{
    if (size < 6 || size % 6 != 0) {
        PyErr_Format(PyExc_ValueError, "%s: expected 6 x n values, got %zd",
                     what, size);
        return -1;
    }
    return size / 6;
}

int check_count(Py_ssize_t nargs, Py_ssize_t expected, const char *name)
{
    if (nargs != expected) {
        PyErr_Format(PyExc_TypeError, "%s takes %zd arguments, got %zd",
                     name, expected, nargs);
        return -1;
    }
    return 0;
}

/* predicate(values) -> bool, for one vector argument. */
static PyObject *test_values(PyObject *const *args, Py_ssize_t nargs,
                             const char *name,
                             int (*predicate)(const double *, Py_ssize_t))
{
    if (check_count(nargs, 1, name) < 0) {
        return NULL;
    }
    Buffer b[1] = {{{0}}};
    Py_ssize_t n = 0;
    const double *x = vector(args[0], &b[0], 0, -1, "values", &n);
    PyObject *result = x ? PyBool_FromLong(predicate(x, n)) : NULL;
    release(b, 1);
    return result;
}

PyObject *all_finite(PyObject *self, PyObject *const *args, Py_ssize_t nargs)
{
    return test_values(args, nargs, "all_finite", all_finite_values);
}

PyObject *any_nonzero(PyObject *self, PyObject *const *args,
                      Py_ssize_t nargs)
{
    return test_values(args, nargs, "any_nonzero", any_nonzero_values);
}
