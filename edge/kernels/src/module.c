/* The Python module shell of the compiled kernels. The kernels themselves are plain C functions
 * called through ctypes (edge/kernels/__init__.py); this shell makes the shared object an importable
 * extension module, which is what setuptools builds, and holds the few Python-level functions
 * (pyfuncs.h). */
#define PY_SSIZE_T_CLEAN
#include <Python.h>

#include "pyfuncs.h"
#include "kernels.h"

static const char *const ESTIMATE_FIELD_NAMES[AE_N_ESTIMATE_FIELDS] = {
    "t", "wheelset", "lateral_force", "yaw_moment", "lateral_force_rms", "yaw_moment_rms",
    "measure", "mu", "adhesion_class", "confidence", "quality", "speed",
};

PyObject *ae_estimate_field_names[AE_N_ESTIMATE_FIELDS];

int ae_pyfuncs_init(void) {
    for (int k = 0; k < AE_N_ESTIMATE_FIELDS; k++) {
        if (ae_estimate_field_names[k] == NULL) {
            ae_estimate_field_names[k] = PyUnicode_InternFromString(ESTIMATE_FIELD_NAMES[k]);
            if (ae_estimate_field_names[k] == NULL) {
                return -1;
            }
        }
    }
    return 0;
}

static PyObject *abi_version(PyObject *self, PyObject *args) {
    (void)self;
    (void)args;
    return PyLong_FromLong(ae_abi_version());
}

static PyMethodDef methods[] = {
    {"abi_version", abi_version, METH_NOARGS, "The kernels' ABI version (edge.kernels.ABI_VERSION)."},
    {"csv_rows", (PyCFunction)(void (*)(void))ae_csv_rows, METH_FASTCALL,
     "csv_rows(estimates, start, tails) -> (text, stop): the replay CSV's usual rows (csvrows.c)."},
    {"columns_fill", (PyCFunction)(void (*)(void))ae_columns_fill, METH_FASTCALL,
     "The live reader's frame columns into caller-owned arrays (edge.decode.batch.arrays_from_columns)."},
    {"estimates_from_rows", (PyCFunction)(void (*)(void))ae_estimates_from_rows, METH_FASTCALL,
     "estimates_from_rows(cls, codes, floats, ints, rows): the fused estimator's rows as objects (estimates.c)."},
    {NULL, NULL, 0, NULL},
};

static struct PyModuleDef module = {PyModuleDef_HEAD_INIT, "_compiled", NULL, -1, methods};

PyMODINIT_FUNC PyInit__compiled(void) {
    if (ae_pyfuncs_init() < 0) {
        return NULL;
    }
    return PyModule_Create(&module);
}
