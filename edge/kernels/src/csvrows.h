/* Python-level functions of the compiled module (GIL held; see csvrows.c). */
#ifndef ADHESION_EDGE_CSVROWS_H
#define ADHESION_EDGE_CSVROWS_H

#define PY_SSIZE_T_CLEAN
#include <Python.h>

PyObject *ae_csv_rows(PyObject *self, PyObject *const *args, Py_ssize_t nargs);

#endif
