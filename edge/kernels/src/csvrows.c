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

enum { F_T, F_WS, F_LF, F_YM, F_LFR, F_YMR, F_ME, F_MU, F_CLS, F_CONF, F_Q, F_SP, N_FIELDS };

static const char *const FIELD_NAMES[N_FIELDS] = {
    "t", "wheelset", "lateral_force", "yaw_moment", "lateral_force_rms", "yaw_moment_rms",
    "measure", "mu", "adhesion_class", "confidence", "quality", "speed",
};

static PyObject *field_names[N_FIELDS];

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
            size_t n = strlen(s);
            if (n >= sizeof last->text) { /* longer than any repr of a double: not cached */
                int rc = put(b, s, n);
                PyMem_Free(s);
                last->valid = 0;
                return rc < 0 ? -1 : put(b, &sep, 1);
            }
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

static int init_names(void) {
    if (field_names[0] != NULL) {
        return 0;
    }
    for (int k = 0; k < N_FIELDS; k++) {
        field_names[k] = PyUnicode_InternFromString(FIELD_NAMES[k]);
        if (field_names[k] == NULL) {
            return -1;
        }
    }
    return 0;
}

/* One row into b: 1 written, 0 not this way (b unchanged), -1 a Python error. */
static int write_row(Buffer *b, PyObject *e, PyObject *tails, LastText *last) {
    PyObject *v[N_FIELDS] = {NULL};
    int rc = 0;
    size_t mark = b->len;
    for (int k = 0; k < N_FIELDS; k++) {
        v[k] = PyObject_GetAttr(e, field_names[k]);
        if (v[k] == NULL) {
            PyErr_Clear(); /* Python's own writer names the missing attribute */
            goto done;
        }
        if (k == F_CLS) {
            continue;
        }
        if (k == F_WS || k == F_Q) {
            if (!PyLong_CheckExact(v[k])) {
                goto done;
            }
        } else if (!PyFloat_CheckExact(v[k])) {
            goto done;
        }
    }
    int overflow = 0;
    long long ws = PyLong_AsLongLongAndOverflow(v[F_WS], &overflow);
    if (overflow || (ws == -1 && PyErr_Occurred())) {
        PyErr_Clear();
        goto done;
    }
    PyObject *key = PyTuple_Pack(2, v[F_CLS], v[F_Q]);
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
    int n = snprintf(num, sizeof num, "%lld,", ws);
#define FLOAT_FIELD(k, sep) put_float(b, PyFloat_AS_DOUBLE(v[k]), sep, &last[k])
    if (FLOAT_FIELD(F_T, ',') < 0 || put(b, num, (size_t)n) < 0 || FLOAT_FIELD(F_LF, ',') < 0 ||
        FLOAT_FIELD(F_YM, ',') < 0 || FLOAT_FIELD(F_LFR, ',') < 0 || FLOAT_FIELD(F_YMR, ',') < 0 ||
        FLOAT_FIELD(F_ME, ',') < 0 || FLOAT_FIELD(F_MU, ',') < 0 || put_text(b, PyTuple_GET_ITEM(tail, 0)) < 0 ||
        put(b, ",", 1) < 0 || FLOAT_FIELD(F_CONF, ',') < 0 || put_text(b, PyTuple_GET_ITEM(tail, 1)) < 0 ||
        put(b, ",", 1) < 0 || FLOAT_FIELD(F_SP, '\r') < 0 || put(b, "\n", 1) < 0) {
#undef FLOAT_FIELD
        b->len = mark;
        rc = -1;
        goto done;
    }
    rc = 1;
done:
    if (rc == 0) {
        b->len = mark;
    }
    for (int k = 0; k < N_FIELDS; k++) {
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
    if (init_names() < 0) {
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
    LastText last[N_FIELDS];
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
