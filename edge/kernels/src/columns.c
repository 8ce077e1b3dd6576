/* The live reader's frame columns as arrays: edge.decode.batch.arrays_from_columns in one call.
 *
 * Unlike the other kernels this is a CPython extension function (METH_FASTCALL, the GIL held for
 * the whole call): its inputs are the Python lists the reader thread appends to (edge.sources.bus
 * FrameColumns: times, ids, FLAG_* bits, payloads), and reading them item by item from C is what
 * saves the ~10 numpy calls of the reference. Its outputs are numpy arrays the caller allocated,
 * taken through the buffer protocol, so no Python object is created here.
 *
 * Only the types the reader produces are read: exact float times, exact int ids and flags that fit
 * int64, bytes or bytearray payloads, lists of one length. Anything else returns None without an
 * exception, and the caller runs the numpy reference, which then converts or raises exactly as it
 * always has. An output array of the wrong kind raises (a caller's bug, not the data's). */
#define PY_SSIZE_T_CLEAN
#include <Python.h>

#include <stdint.h>
#include <string.h>

#include "pyfuncs.h"

enum { OUT_TS, OUT_KEY, OUT_LENGTH, OUT_DATA, OUT_ERROR, OUT_REMOTE, N_OUT };

static const char *const OUT_NAME[N_OUT] = {"ts", "key", "length", "data", "error", "remote"};

/* The buffer of output `which` (C-contiguous, writable, `itemsize`-byte items of a format in
 * `formats`, `len` bytes; data: any multiple of its row). 0 = ok, -1 = exception set. */
static int out_buffer(PyObject *obj, int which, Py_buffer *view, Py_ssize_t itemsize, const char *formats,
                      Py_ssize_t len) {
    if (PyObject_GetBuffer(obj, view, PyBUF_WRITABLE | PyBUF_C_CONTIGUOUS | PyBUF_FORMAT) < 0) {
        return -1;
    }
    const char *f = view->format != NULL ? view->format : "B";
    if (f[0] == '=' || f[0] == '<' || f[0] == '@') {
        f++;
    }
    if (view->itemsize != itemsize || f[0] == '\0' || f[1] != '\0' || strchr(formats, f[0]) == NULL ||
        (which != OUT_DATA && view->len != len)) {
        PyErr_Format(PyExc_TypeError, "columns_fill: output %s must be a C-contiguous writable array of %zd "
                     "bytes of format %s, got format %s and %zd bytes", OUT_NAME[which], len, formats,
                     view->format != NULL ? view->format : "B", view->len);
        PyBuffer_Release(view);
        return -1;
    }
    return 0;
}

/* columns_fill(timestamp, arbitration_id, flags, data, flag_extended, flag_error, flag_remote,
 *              extended_key, ts, key, length, payload, error, remote) -> int | None
 *
 * The four lists as arrays: ts[n] float64, key[n] int64 (the id | extended_key where
 * flags & flag_extended), length[n] int64 (len of the payload), payload[n, width] uint8 zero-padded,
 * error[n] / remote[n] bool (flags & flag_error / flag_remote). width = max(8, longest payload).
 * Returns width; the arrays are filled only when `payload` holds n * width bytes, so a caller that
 * passed another width allocates (n, returned width) and calls again. None: the lists hold
 * something else than the reader makes (see above); outputs partly written, to be discarded. */
PyObject *ae_columns_fill(PyObject *self, PyObject *const *args, Py_ssize_t nargs) {
    (void)self;
    if (nargs != 14) {
        PyErr_Format(PyExc_TypeError, "columns_fill expects 14 arguments, got %zd", nargs);
        return NULL;
    }
    PyObject *ts_list = args[0], *id_list = args[1], *flag_list = args[2], *data_list = args[3];
    int64_t bits[4];
    for (int k = 0; k < 4; k++) {
        if (!ae_int64_of(args[4 + k], &bits[k])) {
            PyErr_SetString(PyExc_TypeError, "columns_fill: the flag bits and the extended key bit must be ints");
            return NULL;
        }
    }
    const int64_t flag_extended = bits[0], flag_error = bits[1], flag_remote = bits[2], extended_key = bits[3];
    if (!PyList_CheckExact(ts_list) || !PyList_CheckExact(id_list) || !PyList_CheckExact(flag_list) ||
        !PyList_CheckExact(data_list)) {
        Py_RETURN_NONE;
    }
    const Py_ssize_t n = PyList_GET_SIZE(ts_list);
    if (PyList_GET_SIZE(id_list) != n || PyList_GET_SIZE(flag_list) != n || PyList_GET_SIZE(data_list) != n) {
        Py_RETURN_NONE;
    }
    /* first pass: the payloads' kinds and the row width */
    Py_ssize_t longest = 0;
    for (Py_ssize_t k = 0; k < n; k++) {
        PyObject *b = PyList_GET_ITEM(data_list, k);
        Py_ssize_t len;
        if (PyBytes_CheckExact(b)) {
            len = PyBytes_GET_SIZE(b);
        } else if (PyByteArray_CheckExact(b)) {
            len = PyByteArray_GET_SIZE(b);
        } else {
            Py_RETURN_NONE;
        }
        if (len > longest) {
            longest = len;
        }
    }
    const Py_ssize_t width = longest > 8 ? longest : 8;

    Py_buffer view[N_OUT];
    static const Py_ssize_t itemsize[N_OUT] = {8, 8, 8, 1, 1, 1};
    static const char *const formats[N_OUT] = {"d", "lq", "lq", "B", "?", "?"};
    int got = 0;
    for (; got < N_OUT; got++) {
        if (out_buffer(args[8 + got], got, &view[got], itemsize[got], formats[got], n * itemsize[got]) < 0) {
            for (int k = 0; k < got; k++) {
                PyBuffer_Release(&view[k]);
            }
            return NULL;
        }
    }
    PyObject *result = NULL;
    if (PyList_GET_SIZE(ts_list) != n || PyList_GET_SIZE(id_list) != n || PyList_GET_SIZE(flag_list) != n ||
        PyList_GET_SIZE(data_list) != n) {
        result = Py_None; /* (only Python code run by a buffer export could have changed them) */
        Py_INCREF(result);
        goto done;
    }
    if (view[OUT_DATA].len % width != 0 || view[OUT_DATA].len / width != n) {
        result = PyLong_FromSsize_t(width); /* the caller's row is another width: nothing written */
        goto done;
    }
    double *ts = (double *)view[OUT_TS].buf;
    int64_t *key = (int64_t *)view[OUT_KEY].buf;
    int64_t *length = (int64_t *)view[OUT_LENGTH].buf;
    uint8_t *payload = (uint8_t *)view[OUT_DATA].buf;
    uint8_t *error = (uint8_t *)view[OUT_ERROR].buf;
    uint8_t *remote = (uint8_t *)view[OUT_REMOTE].buf;
    for (Py_ssize_t k = 0; k < n; k++) {
        PyObject *t = PyList_GET_ITEM(ts_list, k);
        int64_t id, fl;
        if (!PyFloat_CheckExact(t) || !ae_int64_of(PyList_GET_ITEM(id_list, k), &id) ||
            !ae_int64_of(PyList_GET_ITEM(flag_list, k), &fl)) {
            result = Py_None;
            Py_INCREF(result);
            goto done;
        }
        ts[k] = PyFloat_AS_DOUBLE(t);
        key[k] = id | ((fl & flag_extended) != 0 ? extended_key : 0);
        error[k] = (fl & flag_error) != 0;
        remote[k] = (fl & flag_remote) != 0;
        PyObject *b = PyList_GET_ITEM(data_list, k);
        const char *src;
        Py_ssize_t len;
        if (PyBytes_CheckExact(b)) {
            src = PyBytes_AS_STRING(b);
            len = PyBytes_GET_SIZE(b);
        } else if (PyByteArray_CheckExact(b)) {
            src = PyByteArray_AS_STRING(b);
            len = PyByteArray_GET_SIZE(b);
        } else {
            len = -1;
        }
        if (len < 0 || len > width) { /* (changed since the first pass: see above) */
            result = Py_None;
            Py_INCREF(result);
            goto done;
        }
        length[k] = (int64_t)len;
        uint8_t *row = payload + k * width;
        memcpy(row, src, (size_t)len);
        memset(row + len, 0, (size_t)(width - len));
    }
    result = PyLong_FromSsize_t(width);
done:
    for (int k = 0; k < N_OUT; k++) {
        PyBuffer_Release(&view[k]);
    }
    return result;
}
