/* The fused estimator's rows as AdhesionEstimate objects, in one call (edge/estimate/vehicle.py,
 * _FusedBlock._estimates).
 *
 * A Python-level function (GIL held). Each object is made as the Python code there makes it: the
 * class's object.__new__, then its __dict__ filled with the twelve fields in the dataclass's order
 * (t, wheelset, lateral_force, yaw_moment, lateral_force_rms, yaw_moment_rms, measure, mu,
 * adhesion_class, confidence, quality, speed), the floats as PyFloat (what ndarray.tolist gives),
 * the ints as PyLong, the class the code's entry of the caller's tuple. The caller uses it only
 * where that is what the class's __init__ makes (vehicle._direct_estimates_ok). */
#define PY_SSIZE_T_CLEAN
#include <Python.h>

#include <stdint.h>
#include <string.h>

#include "pyfuncs.h"

/* where each field (pyfuncs.h's order) comes from: >= 0 a float column, -1 - k the int column k */
static const int EST_SOURCE[AE_N_ESTIMATE_FIELDS] = {0, -1, 1, 2, 3, 4, 5, 6, -2, 7, -3, 8};

/* A C-contiguous buffer of 8-byte items of one of the formats in `formats`, holding >= need items */
static int view_of(PyObject *obj, Py_buffer *view, const char *formats, Py_ssize_t need, const char *what) {
    if (PyObject_GetBuffer(obj, view, PyBUF_C_CONTIGUOUS | PyBUF_FORMAT) < 0) {
        return -1;
    }
    const char *fmt = view->format ? view->format : "B";
    if (view->itemsize != 8 || strlen(fmt) != 1 || strchr(formats, fmt[0]) == NULL || view->len < need * 8) {
        PyErr_Format(PyExc_TypeError, "estimates_from_rows: %s must be a C-contiguous 8-byte array of >= %zd items",
                     what, need);
        PyBuffer_Release(view);
        return -1;
    }
    return 0;
}

PyObject *ae_estimates_from_rows(PyObject *self, PyObject *const *args, Py_ssize_t nargs) {
    (void)self;
    if (nargs != 5 || !PyType_Check(args[0]) || !PyTuple_Check(args[1]) || !PyLong_Check(args[4])) {
        PyErr_SetString(PyExc_TypeError,
                        "estimates_from_rows(cls: type, codes: tuple, floats, ints, rows: int)");
        return NULL;
    }
    PyTypeObject *cls = (PyTypeObject *)args[0];
    if (cls->tp_new != PyBaseObject_Type.tp_new || cls->tp_dictoffset == 0) {
        /* made by object.__new__ with a __dict__, as the dataclass's objects are */
        PyErr_SetString(PyExc_TypeError, "estimates_from_rows: cls must be a plain class with a __dict__");
        return NULL;
    }
    PyObject *codes = args[1];
    Py_ssize_t rows = PyLong_AsSsize_t(args[4]);
    if (rows == -1 && PyErr_Occurred()) {
        return NULL;
    }
    if (rows < 0 || rows > PY_SSIZE_T_MAX / (9 * 8)) {
        PyErr_SetString(PyExc_ValueError, "rows must be >= 0 and fit the arrays' sizes");
        return NULL;
    }
    Py_buffer fv, iv;
    if (view_of(args[2], &fv, "d", 9 * rows, "floats") < 0) {
        return NULL;
    }
    if (view_of(args[3], &iv, "lq", 3 * rows, "ints") < 0) { /* (8-byte items: l only where it is 8) */
        PyBuffer_Release(&fv);
        return NULL;
    }
    const double *fl = (const double *)fv.buf;
    const int64_t *ints = (const int64_t *)iv.buf;
    PyObject *out = PyList_New(rows);
    PyObject *empty = PyTuple_New(0);
    if (out == NULL || empty == NULL) {
        goto fail;
    }
    for (Py_ssize_t r = 0; r < rows; r++) {
        const double *f = fl + 9 * r;
        const int64_t *il = ints + 3 * r;
        if (il[1] < 0 || il[1] >= PyTuple_GET_SIZE(codes)) {
            PyErr_Format(PyExc_IndexError, "estimates_from_rows: class code %lld not in codes", (long long)il[1]);
            goto fail;
        }
        PyObject *e = PyBaseObject_Type.tp_new(cls, empty, NULL);
        if (e == NULL) {
            goto fail;
        }
        PyList_SET_ITEM(out, r, e);
        PyObject *d = PyObject_GenericGetDict(e, NULL);
        if (d == NULL) {
            goto fail;
        }
        for (int k = 0; k < AE_N_ESTIMATE_FIELDS; k++) {
            int src = EST_SOURCE[k];
            PyObject *v;
            if (k == AE_F_CLS) {
                v = PyTuple_GET_ITEM(codes, il[1]);
                Py_INCREF(v);
            } else if (src >= 0) {
                v = PyFloat_FromDouble(f[src]);
            } else {
                v = PyLong_FromLongLong((long long)il[-1 - src]);
            }
            if (v == NULL || PyDict_SetItem(d, ae_estimate_field_names[k], v) < 0) {
                Py_XDECREF(v);
                Py_DECREF(d);
                goto fail;
            }
            Py_DECREF(v);
        }
        Py_DECREF(d);
    }
    Py_DECREF(empty);
    PyBuffer_Release(&fv);
    PyBuffer_Release(&iv);
    return out;
fail:
    Py_XDECREF(out);
    Py_XDECREF(empty);
    PyBuffer_Release(&fv);
    PyBuffer_Release(&iv);
    return NULL;
}
