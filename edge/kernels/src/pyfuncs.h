/* The Python-level functions of the compiled module (GIL held), unlike the ctypes kernels of
 * kernels.h: each reads or makes Python objects. */
#ifndef ADHESION_EDGE_PYFUNCS_H
#define ADHESION_EDGE_PYFUNCS_H

#define PY_SSIZE_T_CLEAN
#include <Python.h>

#include <stdint.h>

/* The fields of an AdhesionEstimate in the dataclass's order (csvrows.c reads them, estimates.c
 * sets them), and their names as interned strings, made once at import (ae_pyfuncs_init, module.c) */
enum {
    AE_F_T, AE_F_WS, AE_F_LF, AE_F_YM, AE_F_LFR, AE_F_YMR, AE_F_ME, AE_F_MU, AE_F_CLS, AE_F_CONF, AE_F_Q,
    AE_F_SP, AE_N_ESTIMATE_FIELDS
};
extern PyObject *ae_estimate_field_names[AE_N_ESTIMATE_FIELDS];
int ae_pyfuncs_init(void);

/* An exact int that fits int64 into *v; 0 if it is not one (no exception left set) */
static inline int ae_int64_of(PyObject *o, int64_t *v) {
    if (!PyLong_CheckExact(o)) {
        return 0;
    }
    int overflow = 0;
    long long x = PyLong_AsLongLongAndOverflow(o, &overflow);
    if (overflow != 0 || (x == -1 && PyErr_Occurred())) {
        PyErr_Clear();
        return 0;
    }
    *v = (int64_t)x;
    return 1;
}

/* csvrows.c: the replay CSV's usual rows */
PyObject *ae_csv_rows(PyObject *self, PyObject *const *args, Py_ssize_t nargs);
/* columns.c: the live reader's lists into arrays */
PyObject *ae_columns_fill(PyObject *self, PyObject *const *args, Py_ssize_t nargs);
/* estimates.c: the fused estimator's rows as AdhesionEstimate objects */
PyObject *ae_estimates_from_rows(PyObject *self, PyObject *const *args, Py_ssize_t nargs);

#endif
