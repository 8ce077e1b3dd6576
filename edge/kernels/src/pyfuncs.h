/* The Python-level functions of the compiled module (GIL held), unlike the ctypes kernels of
 * kernels.h: each reads or makes Python objects. */
#ifndef ADHESION_EDGE_PYFUNCS_H
#define ADHESION_EDGE_PYFUNCS_H

#define PY_SSIZE_T_CLEAN
#include <Python.h>

/* csvrows.c: the replay CSV's usual rows */
PyObject *ae_csv_rows(PyObject *self, PyObject *const *args, Py_ssize_t nargs);
/* columns.c: the live reader's lists into arrays */
PyObject *ae_columns_fill(PyObject *self, PyObject *const *args, Py_ssize_t nargs);
/* estimates.c: the fused estimator's rows as AdhesionEstimate objects */
PyObject *ae_estimates_from_rows(PyObject *self, PyObject *const *args, Py_ssize_t nargs);

#endif
