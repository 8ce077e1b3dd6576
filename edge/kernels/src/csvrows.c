/* The replay CSV's usual rows, formatted in one call (edge/commands/replay.py, CsvWriter).
 *
 * Unlike the ctypes kernels this is a Python-level function (it reads the estimate objects'
 * attributes), called with the GIL held. Each float is formatted by PyOS_double_to_string with the
 * arguments float.__repr__ passes it ('r', Py_DTSF_ADD_DOT_0), so the text is repr()'s text by
 * construction; a NaN is an empty field; an exact int is written in decimal, as str() writes it.
 * The two text fields of a row (the class, and the quality bits with their names) come from the
 * caller's dict keyed by (adhesion_class, quality), exactly as the Python writer caches them.
 *
 * A row it cannot write this way (a field not an exact float or int, an int out of long long's
 * range, a (class, quality) pair not in the dict yet) stops the call: it returns the rows written so
 * far and that row's index, and Python writes the row and calls again from the next one. */
#define PY_SSIZE_T_CLEAN
#include <Python.h>

#include <stdint.h>
#include <string.h>

#include "pyfuncs.h"

typedef struct {
    char *buf;
    size_t len, cap;
} Buffer;

static int reserve(Buffer *b, size_t more) {
    if (b->len + more <= b->cap) {
        return 0;
    }
    size_t cap = b->cap ? b->cap : 4096;
    while (cap < b->len + more) {
        cap *= 2;
    }
    char *p = PyMem_Realloc(b->buf, cap);
    if (p == NULL) {
        PyErr_NoMemory();
        return -1;
    }
    b->buf = p;
    b->cap = cap;
    return 0;
}

static int put(Buffer *b, const char *s, size_t n) {
    if (reserve(b, n) < 0) {
        return -1;
    }
    memcpy(b->buf + b->len, s, n);
    b->len += n;
    return 0;
}

/* The last text of one column: consecutive rows often repeat a value (a tick's time and speed for
 * every wheelset), and the shortest round-trip conversion is most of a row's cost. Keyed by the
 * double's bits, so -0.0 and 0.0 are told apart. */
typedef struct {
    uint64_t bits;
    int valid;
    size_t len;
    char text[40];
} LastText;

/* repr(x), or nothing for a NaN (x != x), then the separator */
static int put_float(Buffer *b, double x, char sep, LastText *last) {
    if (x == x) {
        uint64_t bits;
        memcpy(&bits, &x, sizeof bits);
        if (!(last->valid && last->bits == bits)) {
            char *s = PyOS_double_to_string(x, 'r', 0, Py_DTSF_ADD_DOT_0, NULL);
            if (s == NULL) {
                return -1;
            }
            size_t n = strlen(s); /* at most 24 characters: "-2.2250738585072014e-308" */
            memcpy(last->text, s, n);
            PyMem_Free(s);
            last->len = n;
            last->bits = bits;
            last->valid = 1;
        }
        if (put(b, last->text, last->len) < 0) {
            return -1;
        }
    }
    return put(b, &sep, 1);
}

static int put_text(Buffer *b, PyObject *text) {
    Py_ssize_t n;
    const char *s = PyUnicode_AsUTF8AndSize(text, &n);
    if (s == NULL) {
        return -1;
    }
    return put(b, s, (size_t)n);
}

/* One row into b: 1 written, 0 not this way (b unchanged), -1 a Python error. */
static int write_row(Buffer *b, PyObject *e, PyObject *tails, LastText *last) {
    PyObject *v[AE_N_ESTIMATE_FIELDS] = {NULL};
    int rc = 0;
    size_t mark = b->len;
    for (int k = 0; k < AE_N_ESTIMATE_FIELDS; k++) {
        v[k] = PyObject_GetAttr(e, ae_estimate_field_names[k]);
        if (v[k] == NULL) {
            PyErr_Clear(); /* Python's own writer names the missing attribute */
            goto done;
        }
        if (k == AE_F_CLS) {
            continue;
        }
        if (k == AE_F_WS || k == AE_F_Q) {
            if (!PyLong_CheckExact(v[k])) {
                goto done;
            }
        } else if (!PyFloat_CheckExact(v[k])) {
            goto done;
        }
    }
    int64_t ws;
    if (!ae_int64_of(v[AE_F_WS], &ws)) {
        goto done;
    }
    PyObject *key = PyTuple_Pack(2, v[AE_F_CLS], v[AE_F_Q]);
    if (key == NULL) {
        rc = -1;
        goto done;
    }
    PyObject *tail = PyDict_GetItemWithError(tails, key); /* borrowed */
    Py_DECREF(key);
    if (tail == NULL) {
        if (PyErr_Occurred()) {
            PyErr_Clear(); /* an unhashable class: the Python writer */
        }
        goto done;
    }
    if (!PyTuple_CheckExact(tail) || PyTuple_GET_SIZE(tail) != 2 || !PyUnicode_Check(PyTuple_GET_ITEM(tail, 0)) ||
        !PyUnicode_Check(PyTuple_GET_ITEM(tail, 1))) {
        goto done;
    }
    char num[32];
    int n = snprintf(num, sizeof num, "%lld,", (long long)ws);
#define FLOAT_FIELD(k, sep) put_float(b, PyFloat_AS_DOUBLE(v[k]), sep, &last[k])
    if (FLOAT_FIELD(AE_F_T, ',') < 0 || put(b, num, (size_t)n) < 0 || FLOAT_FIELD(AE_F_LF, ',') < 0 ||
        FLOAT_FIELD(AE_F_YM, ',') < 0 || FLOAT_FIELD(AE_F_LFR, ',') < 0 || FLOAT_FIELD(AE_F_YMR, ',') < 0 ||
        FLOAT_FIELD(AE_F_ME, ',') < 0 || FLOAT_FIELD(AE_F_MU, ',') < 0 || put_text(b, PyTuple_GET_ITEM(tail, 0)) < 0 ||
        put(b, ",", 1) < 0 || FLOAT_FIELD(AE_F_CONF, ',') < 0 || put_text(b, PyTuple_GET_ITEM(tail, 1)) < 0 ||
        put(b, ",", 1) < 0 || FLOAT_FIELD(AE_F_SP, '\r') < 0 || put(b, "\n", 1) < 0) {
#undef FLOAT_FIELD
        rc = -1; /* (the caller frees the whole buffer) */
        goto done;
    }
    rc = 1;
done:
    if (rc == 0) {
        b->len = mark;
    }
    for (int k = 0; k < AE_N_ESTIMATE_FIELDS; k++) {
        Py_XDECREF(v[k]);
    }
    return rc;
}

PyObject *ae_csv_rows(PyObject *self, PyObject *const *args, Py_ssize_t nargs) {
    (void)self;
    if (nargs != 3 || !PyList_Check(args[0]) || !PyLong_Check(args[1]) || !PyDict_Check(args[2])) {
        PyErr_SetString(PyExc_TypeError, "csv_rows(estimates: list, start: int, tails: dict)");
        return NULL;
    }
    PyObject *rows = args[0], *tails = args[2];
    Py_ssize_t start = PyLong_AsSsize_t(args[1]);
    if (start == -1 && PyErr_Occurred()) {
        return NULL;
    }
    if (start < 0) {
        PyErr_SetString(PyExc_ValueError, "start must be >= 0");
        return NULL;
    }
    Buffer b = {NULL, 0, 0};
    LastText last[AE_N_ESTIMATE_FIELDS];
    memset(last, 0, sizeof last);
    Py_ssize_t k = start;
    for (; k < PyList_GET_SIZE(rows); k++) {
        PyObject *e = PyList_GET_ITEM(rows, k);
        Py_INCREF(e); /* a getattr may run Python code that changes the list */
        int rc = write_row(&b, e, tails, last);
        Py_DECREF(e);
        if (rc < 0) {
            PyMem_Free(b.buf);
            return NULL;
        }
        if (rc == 0) {
            break;
        }
    }
    PyObject *text = PyUnicode_DecodeUTF8(b.buf ? b.buf : "", (Py_ssize_t)b.len, "strict");
    PyMem_Free(b.buf);
    if (text == NULL) {
        return NULL;
    }
    PyObject *out = Py_BuildValue("(Nn)", text, k);
    return out;
}
