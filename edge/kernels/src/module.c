/* The Python module shell of the compiled kernels. The kernels themselves are plain C functions
 * called through ctypes (edge/kernels/__init__.py); this shell only makes the shared object an
 * importable extension module, which is what setuptools builds. */
#define PY_SSIZE_T_CLEAN
#include <Python.h>

#include "kernels.h"

static PyObject *abi_version(PyObject *self, PyObject *args) {
    (void)self;
    (void)args;
    return PyLong_FromLong(ae_abi_version());
}

/* columns.c: the one extension function that reads Python objects (the live reader's lists) */
PyObject *ae_columns_fill(PyObject *self, PyObject *const *args, Py_ssize_t nargs);

static PyMethodDef methods[] = {
    {"abi_version", abi_version, METH_NOARGS, "The kernels' ABI version (edge.kernels.ABI_VERSION)."},
    {"columns_fill", (PyCFunction)(void (*)(void))ae_columns_fill, METH_FASTCALL,
     "The live reader's frame columns into caller-owned arrays (edge.decode.batch.arrays_from_columns)."},
    {NULL, NULL, 0, NULL},
};

static struct PyModuleDef module = {PyModuleDef_HEAD_INIT, "_compiled", NULL, -1, methods};

PyMODINIT_FUNC PyInit__compiled(void) { return PyModule_Create(&module); }
