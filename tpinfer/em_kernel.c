/* The EM re-weighting loop of tpinfer.tp_em.em_match for planar frames (D = 3, a rotation about one
 * axis), compiled: the same iterations, in the same order, as the Python loop of tp_em.py, which
 * stays the reference (tests/test_em_kernel.py checks the two agree to rounding).
 *
 * Why C: the loop is about 10 iterations of a dozen numpy calls on 200-row arrays; at these sizes
 * each call costs 1-2 us of overhead, which made the loop half of tp-em's predict time.
 *
 * Notation as in tp_em.py: source X (T, 3), target Y (T, 3), c_t = T w_t, x0 = w X, y0 = w Y,
 * a fit y ~ s A x + b; E-step (module docstring of tp_em.py):
 *   log_in_t = -c_t ||e_t||^2 / (2 kappa) + (D/2) log c_t,   const = log pi - (D/2) log(2 pi kappa),
 *   tot_t = logaddexp(log_in_t, log(1 - pi) + log_u - const),  r_t = exp(log_in_t - tot_t),
 *   L = sum_t tot_t + T const;
 * M-step: weighted Procrustes (eq 2.2-2.12) with the weights r_t c_t, the rotation about the axis in
 * closed form (tp_em._planar), optionally the mirror through a plane holding the axis and the scale.
 *
 * Only the Python C API's buffer protocol is used (no numpy headers).
 */
#define PY_SSIZE_T_CLEAN
#include <Python.h>
#include <math.h>
#include <string.h>

#define NF 17 /* c-weighted moments: Yc Xc^T (9), Xc (3), Yc (3), ||Xc||^2, 1 */

typedef struct {
    double A[9], b[3], s, M[9];
} Fit;

/* numpy's logaddexp */
static double logaddexp(double x, double y) {
    if (x == y) return x + M_LN2;
    double d = x - y;
    if (d > 0) return x + log1p(exp(-d));
    if (d <= 0) return y + log1p(exp(d));
    return d; /* NaN */
}

/* tp_em._planar: the rotation about `axis` maximising tr(A^T M F); returns the trace */
static double planar(const double *M, int axis, int mirrored, double *A) {
    int i = axis == 0 ? 1 : 0, j = axis == 2 ? 1 : 2;
    double p, q;
    if (mirrored) {
        p = M[3 * i + i] - M[3 * j + j];
        q = M[3 * j + i] + M[3 * i + j];
    } else {
        p = M[3 * i + i] + M[3 * j + j];
        q = M[3 * j + i] - M[3 * i + j];
    }
    double h = hypot(p, q), c = 1.0, s = 0.0;
    if (h > 0) { c = p / h; s = q / h; }
    memset(A, 0, 9 * sizeof(double));
    A[3 * axis + axis] = 1.0;
    A[3 * i + i] = A[3 * j + j] = c;
    A[3 * j + i] = s;
    A[3 * i + j] = -s;
    return h + M[3 * axis + axis];
}

/* tp_em._m_step on the sums of the moments with the weights r_t c_t */
static void m_step(const double *sums, const double *x0, const double *y0, int axis, int scaling,
                   int reflection, Fit *out) {
    double inv = 1.0 / sums[16], mx[3], my[3], px[3];
    for (int a = 0; a < 3; a++) { mx[a] = sums[9 + a] * inv; my[a] = sums[12 + a] * inv; }
    for (int a = 0; a < 3; a++)
        for (int b = 0; b < 3; b++) out->M[3 * a + b] = sums[3 * a + b] * inv - my[a] * mx[b];
    double trace = planar(out->M, axis, 0, out->A);
    if (reflection) {
        double Am[9];
        double tm = planar(out->M, axis, 1, Am);
        if (tm > trace) {
            int k = axis == 2 ? 1 : 2; /* the second in-plane axis: its column is flipped */
            for (int e = 0; e < 9; e++) out->A[e] = (e % 3 == k) ? -Am[e] : Am[e];
            trace = tm;
        }
    }
    out->s = 1.0;
    if (scaling) out->s = trace / (sums[15] * inv - (mx[0] * mx[0] + mx[1] * mx[1] + mx[2] * mx[2]));
    for (int e = 0; e < 3; e++) px[e] = mx[e] + x0[e];
    for (int a = 0; a < 3; a++)
        out->b[a] = my[a] + y0[a] - out->s * (out->A[3 * a] * px[0] + out->A[3 * a + 1] * px[1]
                                              + out->A[3 * a + 2] * px[2]);
}

/* c_t ||y_t - (s A x_t + b)||^2, from sqrt(c_t) (x_t, 1) and sqrt(c_t) y_t as tp_em does */
static void residuals(const Fit *f, const double *X, const double *Y, const double *rc, Py_ssize_t T,
                      double *csq) {
    double sA[9];
    for (int e = 0; e < 9; e++) sA[e] = f->s * f->A[e];
    for (Py_ssize_t t = 0; t < T; t++) {
        const double *x = X + 3 * t, *y = Y + 3 * t;
        double q = rc[t], acc = 0.0;
        for (int a = 0; a < 3; a++) {
            double pred = (q * x[0]) * sA[3 * a] + (q * x[1]) * sA[3 * a + 1] + (q * x[2]) * sA[3 * a + 2]
                          + q * f->b[a];
            double e = q * y[a] - pred;
            acc += e * e;
        }
        csq[t] = acc;
    }
}

/* E-step: fills r, returns L */
static double e_step(const double *csq, const double *hlc, double kappa, double pi, double log_u,
                     Py_ssize_t T, double *r) {
    double cst = log(pi) - 1.5 * log(2.0 * M_PI * kappa);
    double other = log1p(-pi) + log_u - cst, k = -0.5 / kappa, L = 0.0;
    for (Py_ssize_t t = 0; t < T; t++) {
        double li = csq[t] * k + hlc[t];
        double tot = logaddexp(li, other);
        r[t] = exp(li - tot);
        L += tot;
    }
    return L + (double)T * cst;
}

static int moved(const Fit *n, const Fit *o, double tol_m, double tol_rad) {
    double db = 0.0, da = 0.0;
    for (int a = 0; a < 3; a++) db += (n->b[a] - o->b[a]) * (n->b[a] - o->b[a]);
    for (int e = 0; e < 9; e++) da += (n->A[e] - o->A[e]) * (n->A[e] - o->A[e]);
    return sqrt(db) >= tol_m || sqrt(da) / sqrt(2.0) >= tol_rad || fabs(log(n->s / o->s)) >= tol_rad;
}

static int get_buf(PyObject *obj, Py_buffer *view, Py_ssize_t n, int writable, const char *name) {
    int flags = PyBUF_C_CONTIGUOUS | PyBUF_FORMAT | (writable ? PyBUF_WRITABLE : 0);
    if (PyObject_GetBuffer(obj, view, flags) < 0) return -1;
    if (view->len != n * (Py_ssize_t)sizeof(double) || view->itemsize != sizeof(double)
        || (view->format && strcmp(view->format, "d") != 0)) {
        PyErr_Format(PyExc_ValueError, "em_kernel.planar: %s must hold %zd contiguous float64 values", name, n);
        PyBuffer_Release(view);
        return -1;
    }
    return 0;
}

static PyObject *tuple_of(const double *v, int n) {
    PyObject *t = PyTuple_New(n);
    if (!t) return NULL;
    for (int k = 0; k < n; k++) PyTuple_SET_ITEM(t, k, PyFloat_FromDouble(v[k]));
    return t;
}

static const char planar_doc[] =
    "planar(X, Y, c, half_d_log_c, x0, y0, start, kappa, pi, floor, log_u, axis, scaling, reflection, max_iter,\n"
    "       tol_m, tol_rad, pi_lo, pi_hi, r, history, work)\n"
    "--\n\n"
    "The EM loop of tpinfer.tp_em.em_match for a rotation about `axis` (D = 3).\n\n"
    "X, Y: (T, 3) float64; c, half_d_log_c: (T,); x0, y0: the start weights' means (3 floats each); start: (A (9 floats, row-major), b (3), scale);\n"
    "r: (T,) out, the final responsibilities; history: (max_iter + 1,) out, L per iteration;\n"
    "work: (4 T,) scratch. Returns (iterations, converged, A, b, scale, M, pi, kappa, residual).";

static PyObject *em_planar(PyObject *self, PyObject *args) {
    (void)self;
    PyObject *oX, *oY, *oc, *oh, *oA0, *ob0, *orr, *ohist, *owork;
    double s0, kappa, pi, floor_, log_u, tol_m, tol_rad, pi_lo, pi_hi, x0[3], y0[3];
    int axis, scaling, reflection, max_iter;
    if (!PyArg_ParseTuple(args, "OOOO(ddd)(ddd)(OOd)ddddiiiiddddOOO", &oX, &oY, &oc, &oh, &x0[0], &x0[1], &x0[2],
                          &y0[0], &y0[1], &y0[2], &oA0, &ob0, &s0, &kappa, &pi, &floor_, &log_u, &axis, &scaling,
                          &reflection, &max_iter, &tol_m, &tol_rad, &pi_lo, &pi_hi, &orr, &ohist, &owork))
        return NULL;
    if (axis < 0 || axis > 2 || max_iter < 0) {
        PyErr_SetString(PyExc_ValueError, "em_kernel.planar: axis must be 0, 1 or 2 and max_iter >= 0");
        return NULL;
    }
    Py_buffer bc, bX, bY, bh, br, bhist, bw;
    if (PyObject_GetBuffer(oc, &bc, PyBUF_C_CONTIGUOUS) < 0) return NULL;
    Py_ssize_t T = bc.len / (Py_ssize_t)sizeof(double);
    PyBuffer_Release(&bc);
    if (get_buf(oc, &bc, T, 0, "c") < 0) return NULL;
    if (get_buf(oX, &bX, 3 * T, 0, "X") < 0) { PyBuffer_Release(&bc); return NULL; }
    if (get_buf(oY, &bY, 3 * T, 0, "Y") < 0) { PyBuffer_Release(&bc); PyBuffer_Release(&bX); return NULL; }
    if (get_buf(oh, &bh, T, 0, "half_d_log_c") < 0) goto fail3;
    if (get_buf(orr, &br, T, 1, "r") < 0) goto fail4;
    if (get_buf(ohist, &bhist, (Py_ssize_t)max_iter + 1, 1, "history") < 0) goto fail5;
    if (get_buf(owork, &bw, 4 * T, 1, "work") < 0) goto fail6;

    Fit fit, nw;
    PyObject *seqA = PySequence_Fast(oA0, "start A"), *seqb = PySequence_Fast(ob0, "start b");
    if (!seqA || !seqb || PySequence_Fast_GET_SIZE(seqA) != 9 || PySequence_Fast_GET_SIZE(seqb) != 3) {
        Py_XDECREF(seqA); Py_XDECREF(seqb);
        if (!PyErr_Occurred()) PyErr_SetString(PyExc_ValueError, "em_kernel.planar: start A needs 9, b 3 values");
        goto fail7;
    }
    for (int e = 0; e < 9; e++) fit.A[e] = PyFloat_AsDouble(PySequence_Fast_GET_ITEM(seqA, e));
    for (int e = 0; e < 3; e++) fit.b[e] = PyFloat_AsDouble(PySequence_Fast_GET_ITEM(seqb, e));
    Py_DECREF(seqA); Py_DECREF(seqb);
    if (PyErr_Occurred()) goto fail7;
    fit.s = s0;
    memset(fit.M, 0, sizeof fit.M);

    const double *X = bX.buf, *Y = bY.buf, *c = bc.buf, *hlc = bh.buf;
    double *r = br.buf, *hist = bhist.buf, *w = bw.buf;
    double *rc = w, *csq = w + T, *used = w + 2 * T, *Xc = w + 3 * T; /* Xc: ||x_t - x0||^2 */
    double sums[NF + 1], rc_used = 0.0;
    int it = 0, converged = 0, n_hist = 0;
    Py_BEGIN_ALLOW_THREADS
    for (Py_ssize_t t = 0; t < T; t++) {
        rc[t] = sqrt(c[t]);
        double s2 = 0.0;
        for (int a = 0; a < 3; a++) { double d = X[3 * t + a] - x0[a]; s2 += d * d; }
        Xc[t] = s2;
    }
    residuals(&fit, X, Y, rc, T, csq);
    hist[n_hist++] = e_step(csq, hlc, kappa, pi, log_u, T, r);
    memcpy(used, r, T * sizeof(double));
    while (it < max_iter) {
        memset(sums, 0, sizeof sums);
        for (Py_ssize_t t = 0; t < T; t++) {
            const double *x = X + 3 * t, *y = Y + 3 * t;
            double xc[3] = {x[0] - x0[0], x[1] - x0[1], x[2] - x0[2]};
            double yc[3] = {y[0] - y0[0], y[1] - y0[1], y[2] - y0[2]};
            double g = r[t] * c[t];
            for (int a = 0; a < 3; a++) {
                double gy = g * yc[a];
                sums[3 * a] += gy * xc[0];
                sums[3 * a + 1] += gy * xc[1];
                sums[3 * a + 2] += gy * xc[2];
                sums[9 + a] += g * xc[a];
                sums[12 + a] += g * yc[a];
            }
            sums[15] += g * Xc[t];
            sums[16] += g;
            sums[17] += r[t];
        }
        if (!(sums[16] > 0)) break; /* every point an outlier: keep the last fit */
        it++;
        m_step(sums, x0, y0, axis, scaling, reflection, &nw);
        memcpy(used, r, T * sizeof(double));
        rc_used = sums[16];
        residuals(&nw, X, Y, rc, T, csq);
        double rcsq = 0.0;
        for (Py_ssize_t t = 0; t < T; t++) rcsq += r[t] * csq[t];
        kappa = fmax(rcsq / (3.0 * sums[17]), floor_);
        pi = fmin(fmax(sums[17] / (double)T, pi_lo), pi_hi);
        int mv = moved(&nw, &fit, tol_m, tol_rad);
        fit = nw;
        hist[n_hist++] = e_step(csq, hlc, kappa, pi, log_u, T, r);
        if (!mv) { converged = 1; break; }
    }
    Py_END_ALLOW_THREADS
    double residual = 0.0;
    if (it > 0) {
        for (Py_ssize_t t = 0; t < T; t++) residual += used[t] * csq[t];
        residual /= rc_used;
    }
    PyBuffer_Release(&bw); PyBuffer_Release(&bhist); PyBuffer_Release(&br); PyBuffer_Release(&bh);
    PyBuffer_Release(&bY); PyBuffer_Release(&bX); PyBuffer_Release(&bc);
    return Py_BuildValue("iiNNdNdddi", it, converged, tuple_of(fit.A, 9), tuple_of(fit.b, 3), fit.s,
                         tuple_of(fit.M, 9), pi, kappa, residual, n_hist);
fail7:
    PyBuffer_Release(&bw);
fail6:
    PyBuffer_Release(&bhist);
fail5:
    PyBuffer_Release(&br);
fail4:
    PyBuffer_Release(&bh);
fail3:
    PyBuffer_Release(&bY); PyBuffer_Release(&bX); PyBuffer_Release(&bc);
    return NULL;
}

static PyMethodDef methods[] = {
    {"planar", em_planar, METH_VARARGS, planar_doc},
    {NULL, NULL, 0, NULL},
};

static struct PyModuleDef module = {
    PyModuleDef_HEAD_INIT, "tpinfer.em_kernel",
    "The EM loop of tpinfer.tp_em.em_match for planar frames, compiled (see em_kernel.c).", -1, methods,
    NULL, NULL, NULL, NULL,
};

PyMODINIT_FUNC PyInit_em_kernel(void) { return PyModule_Create(&module); }
