/* The direct form of the coupling law for n-joint arms, as one compiled call.
 *
 * Solves [M_P; J_C] qdd = [-b_P; acc - (Jdot qd)_C] by LU with partial pivoting, returns the
 * scale-free singularity measure det(A) / prod ||A_i|| and writes qdd and tau = M_A qdd + b_A.
 * Written by hand because no library offers this small fused step without per-call overhead
 * that dominates at n ~ 6 (see passivearm/coupling.py for the NumPy path it mirrors).
 *
 * direct_form(M, b, J, Jdqd, acc, spec, tau_out, qdd_out, zero_row, zero_row_angular) -> measure
 *   J (6, n) and Jdqd (6,): the tip's spatial Jacobian and bias, linear rows then angular rows.
 *   spec: int32 buffer [n, k, r, passive[k], rows[r], active[r]] where rows[i] < 6 is a row of J
 *         and rows[i] >= 6 is joint rows[i] - 6. A controlled row of J shorter than zero_row
 *         (linear) or zero_row_angular (angular) is a coordinate that does not move: measure 0.
 */
#define PY_SSIZE_T_CLEAN
#include <Python.h>
#include <math.h>
#include <string.h>

#define MAX_N 32
#define TIP_ROWS 6

static double at2(const Py_buffer *v, Py_ssize_t i, Py_ssize_t j) {
    return *(const double *)((const char *)v->buf + i * v->strides[0] + j * v->strides[1]);
}

static double at1(const Py_buffer *v, Py_ssize_t i) {
    return *(const double *)((const char *)v->buf + i * v->strides[0]);
}

static int check(const Py_buffer *v, int ndim, Py_ssize_t d0, Py_ssize_t d1, const char *name) {
    if (v->ndim != ndim || v->itemsize != 8 || (v->format && strcmp(v->format, "d") != 0) ||
        v->shape[0] != d0 || (ndim == 2 && v->shape[1] != d1)) {
        PyErr_Format(PyExc_ValueError, "direct_form: %s has the wrong shape or type", name);
        return 0;
    }
    return 1;
}

static PyObject *direct_form(PyObject *self, PyObject *args) {
    PyObject *objects[8];
    Py_buffer views[8];
    double zero_row, zero_row_angular;
    if (!PyArg_ParseTuple(args, "OOOOOOOOdd", &objects[0], &objects[1], &objects[2], &objects[3], &objects[4],
                          &objects[5], &objects[6], &objects[7], &zero_row, &zero_row_angular))
        return NULL;
    int got = 0;
    for (; got < 8; got++) {
        int flags = got == 5 ? PyBUF_SIMPLE : (PyBUF_STRIDES | PyBUF_FORMAT | (got >= 6 ? PyBUF_WRITABLE : 0));
        if (PyObject_GetBuffer(objects[got], &views[got], flags) < 0) {
            for (int i = 0; i < got; i++) PyBuffer_Release(&views[i]);
            return NULL;
        }
    }
    Py_buffer M = views[0], b = views[1], J = views[2], Jd = views[3], acc = views[4], spec = views[5],
              tau = views[6], qdd = views[7];
    PyObject *result = NULL;
    const int *s = (const int *)spec.buf;
    int n = s[0], k = s[1], r = s[2];
    const int *passive = s + 3, *rows = s + 3 + k, *active = s + 3 + k + r;
    double A[MAX_N][MAX_N], rhs[MAX_N], norms[MAX_N], x[MAX_N];
    int perm_sign = 1;
    if (spec.len < 3 * (Py_ssize_t)sizeof(int) || n < 1 || n > MAX_N || k < 0 || r < 1 || k + r != n ||
        spec.len != (Py_ssize_t)sizeof(int) * (3 + k + 2 * r)) {
        PyErr_SetString(PyExc_ValueError, "direct_form: bad layout");
        goto done;
    }
    if (!check(&M, 2, n, n, "M") || !check(&b, 1, n, 0, "b") || !check(&J, 2, TIP_ROWS, n, "J") ||
        !check(&Jd, 1, TIP_ROWS, 0, "Jdqd") || !check(&acc, 1, r, 0, "acc") || !check(&tau, 1, r, 0, "tau") ||
        !check(&qdd, 1, n, 0, "qdd"))
        goto done;
    for (int i = 0; i < k; i++) {
        for (int j = 0; j < n; j++) A[i][j] = at2(&M, passive[i], j);
        rhs[i] = -at1(&b, passive[i]);
    }
    for (int i = 0; i < r; i++) {
        int row = rows[i];
        double *a = A[k + i];
        if (row < TIP_ROWS) {
            for (int j = 0; j < n; j++) a[j] = at2(&J, row, j);
            rhs[k + i] = at1(&acc, i) - at1(&Jd, row);
        } else {
            for (int j = 0; j < n; j++) a[j] = 0.0;
            a[row - TIP_ROWS] = 1.0;
            rhs[k + i] = at1(&acc, i);
        }
    }
    double scale = 1.0;
    int degenerate = 0;
    for (int i = 0; i < n; i++) {
        double sum = 0.0;
        for (int j = 0; j < n; j++) sum += A[i][j] * A[i][j];
        norms[i] = sqrt(sum);
        scale *= norms[i];
        if (i >= k && rows[i - k] < TIP_ROWS && norms[i] <= (rows[i - k] < 3 ? zero_row : zero_row_angular))
            degenerate = 1;
    }
    double det = 1.0;
    for (int c = 0; c < n; c++) {
        int p = c;
        for (int i = c + 1; i < n; i++)
            if (fabs(A[i][c]) > fabs(A[p][c])) p = i;
        if (A[p][c] == 0.0) { det = 0.0; break; }
        if (p != c) {
            for (int j = 0; j < n; j++) { double t = A[c][j]; A[c][j] = A[p][j]; A[p][j] = t; }
            double t = rhs[c]; rhs[c] = rhs[p]; rhs[p] = t;
            perm_sign = -perm_sign;
        }
        det *= A[c][c];
        for (int i = c + 1; i < n; i++) {
            double f = A[i][c] / A[c][c];
            if (f == 0.0) continue;
            for (int j = c + 1; j < n; j++) A[i][j] -= f * A[c][j];
            rhs[i] -= f * rhs[c];
        }
    }
    double measure = (degenerate || scale <= 0.0 || det == 0.0) ? 0.0 : perm_sign * det / scale;
    if (measure != 0.0) {
        for (int i = n - 1; i >= 0; i--) {
            double sum = rhs[i];
            for (int j = i + 1; j < n; j++) sum -= A[i][j] * x[j];
            x[i] = sum / A[i][i];
        }
        double *q_out = (double *)qdd.buf, *t_out = (double *)tau.buf;
        for (int i = 0; i < n; i++) q_out[i] = x[i];
        for (int i = 0; i < r; i++) {
            double sum = at1(&b, active[i]);
            for (int j = 0; j < n; j++) sum += at2(&M, active[i], j) * x[j];
            t_out[i] = sum;
        }
    }
    result = PyFloat_FromDouble(measure);
done:
    for (int i = 0; i < 8; i++) PyBuffer_Release(&views[i]);
    return result;
}

static PyMethodDef methods[] = {
    {"direct_form", direct_form, METH_VARARGS, "The coupling law's direct form in one call (see the C source)."},
    {NULL, NULL, 0, NULL},
};

static struct PyModuleDef module = {PyModuleDef_HEAD_INIT, "_direct", NULL, -1, methods};

PyMODINIT_FUNC PyInit__direct(void) { return PyModule_Create(&module); }
