/* The compiled kernels of tpinfer (tpinfer.kernels): the hot loops of the recommended method's fit and predict,
 * each the same arithmetic, in the same order where it matters, as a Python function that stays the reference
 * (tests/test_em_kernel.py and tests/test_kernels.py check every one against it to rounding):
 *
 *   planar, em_prepare   the EM re-weighting loop of tpinfer.tp_em.em_match for planar frames and its inputs;
 *   world, product       the frames' world precisions and informations summed, and their product of Gaussians
 *                        (tpinfer.retrieval, tpinfer.reconcile.retrieve_per_step, tpinfer.tp_partial._world);
 *   yaw_search, yaw_costs  the planar likelihood's global yaw search and its cost curve (tpinfer.tp_partial);
 *   local_step           the likelihood's re-linearised step of the in-plane design (tpinfer.tp_partial._local_step);
 *   procrustes           weighted Procrustes of a rotation in a plane (tpinfer.procrustes.procrustes_normalized);
 *   reconcile            a pair of frames reconciled step by step (tpinfer.reconcile.reconciled_frames);
 *   departures           how far pairs of frames depart from training (tpinfer.frame_relations.departures);
 *   dtw_last_row         open-end DTW's last row, velocities optional (tpinfer.phase; dtaidistance's numbers);
 *   align                the DTW alignment's means (tpinfer.tp_em.dtw_align).
 *
 * Why C: at the sizes of one prediction (200 steps, 3 x 3 matrices) numpy spends most of its time on per-call
 * overhead (1-5 us a call); a prediction was some hundred such calls, a fit some ten thousand. Where a Python
 * function raises (degenerate input) or takes a rare branch (a singular normal matrix, a half turn), the kernel
 * says so and the Python code runs. No FMA is used, so the numbers do not depend on the CPU's vector width.
 *
 * The EM loop, notation as in tp_em.py: source X (T, 3), target Y (T, 3), c_t = T w_t, x0 = w X, y0 = w Y,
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
#include <float.h>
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

/* ======================================================================================================
 * The other compiled kernels: the product of Gaussians (tpinfer.retrieval / tp_partial._world), the planar
 * likelihood's yaw search (tpinfer.tp_partial) and open-end DTW (tpinfer.phase). Each mirrors a Python
 * function that stays the reference; tests/test_kernels.py checks every one against it to rounding.
 * ====================================================================================================== */

#define MAX_BUFS 12

/* The loops that vectorise are also compiled for AVX2 (4 doubles a vector), picked at load time where the CPU
 * has it (GCC's function multi-versioning; not FMA: the same operations, so the same numbers either way). */
#if defined(__GNUC__) && !defined(__clang__) && defined(__x86_64__) && defined(__linux__)
#define VECTOR_CLONES __attribute__((target_clones("avx2", "default")))
#else
#define VECTOR_CLONES
#endif

typedef struct {
    Py_buffer v[MAX_BUFS];
    int n;
} Bufs;

static void release_all(Bufs *bs) {
    for (int k = 0; k < bs->n; k++) PyBuffer_Release(&bs->v[k]);
    bs->n = 0;
}

/* A C-contiguous float64 buffer of `n` values (n < 0: any number, stored in *len). NULL with an exception set. */
static double *take(Bufs *bs, PyObject *o, Py_ssize_t n, Py_ssize_t *len, int writable, const char *who,
                    const char *name) {
    Py_buffer *view = &bs->v[bs->n];
    int flags = PyBUF_C_CONTIGUOUS | PyBUF_FORMAT | (writable ? PyBUF_WRITABLE : 0);
    if (PyObject_GetBuffer(o, view, flags) < 0) return NULL;
    Py_ssize_t have = view->len / (Py_ssize_t)sizeof(double);
    if (view->itemsize != sizeof(double) || (view->format && strcmp(view->format, "d") != 0)
        || (n >= 0 && view->len != n * (Py_ssize_t)sizeof(double))) {
        if (n >= 0)
            PyErr_Format(PyExc_ValueError, "em_kernel.%s: %s must hold %zd contiguous float64 values", who, name, n);
        else
            PyErr_Format(PyExc_ValueError, "em_kernel.%s: %s must be a contiguous float64 array", who, name);
        PyBuffer_Release(view);
        return NULL;
    }
    if (len) *len = have;
    bs->n++;
    return (double *)view->buf;
}

/* small_linalg.inv_sym of one D x D (D = 2, 3) symmetric matrix (the upper triangle read), row-major */
static void inv_sym(const double *P, int D, double *out) {
    if (D == 3) {
        double a = P[0], b = P[1], c = P[2], d = P[4], e = P[5], f = P[8];
        double A = d * f - e * e, B = c * e - b * f, C = b * e - c * d;
        double Dd = a * f - c * c, E = b * c - a * e, F = a * d - b * b;
        double det = a * A + b * B + c * C, r = 1.0 / det;
        out[0] = A * r; out[4] = Dd * r; out[8] = F * r;
        out[1] = out[3] = B * r;
        out[2] = out[6] = C * r;
        out[5] = out[7] = E * r;
    } else {
        double a = P[0], b = P[1], d = P[3], r = 1.0 / (a * d - b * b);
        out[0] = d * r; out[3] = a * r;
        out[1] = out[2] = -b * r;
    }
}

/* the inverse of a general D x D matrix (D = 2, 3) by its adjugate, row-major */
static void inv_general(const double *M, int D, double *out) {
    if (D == 3) {
        double c00 = M[4] * M[8] - M[5] * M[7], c01 = M[5] * M[6] - M[3] * M[8], c02 = M[3] * M[7] - M[4] * M[6];
        double r = 1.0 / (M[0] * c00 + M[1] * c01 + M[2] * c02);
        out[0] = c00 * r; out[3] = c01 * r; out[6] = c02 * r;
        out[1] = (M[2] * M[7] - M[1] * M[8]) * r;
        out[4] = (M[0] * M[8] - M[2] * M[6]) * r;
        out[7] = (M[1] * M[6] - M[0] * M[7]) * r;
        out[2] = (M[1] * M[5] - M[2] * M[4]) * r;
        out[5] = (M[2] * M[3] - M[0] * M[5]) * r;
        out[8] = (M[0] * M[4] - M[1] * M[3]) * r;
    } else {
        double r = 1.0 / (M[0] * M[3] - M[1] * M[2]);
        out[0] = M[3] * r; out[1] = -M[1] * r; out[2] = -M[2] * r; out[3] = M[0] * r;
    }
}

/* The loop of k_world for one D, inlined with D a constant (D = 2, 3), so that the compiler unrolls the algebra. */
static inline __attribute__((always_inline)) void world_loop(const double *means, const double *prec, const double *A,
                                                             const double *b, Py_ssize_t F, Py_ssize_t T, int per_step,
                                                             int rotation, double *P, double *h, const int D) {
    const int DD = D * D;
    double ai[9], X[9], Pw[9], mu[3];
    for (Py_ssize_t f = 0; f < F; f++) {
        for (Py_ssize_t t = 0; t < T; t++) {
            const double *Af = A + (per_step ? (f * T + t) * DD : f * DD);
            const double *bf = b + (per_step ? (f * T + t) * D : f * D);
            if (per_step || t == 0) {
                if (rotation)
                    for (int r = 0; r < D; r++)
                        for (int c = 0; c < D; c++) ai[D * r + c] = Af[D * c + r];
                else
                    inv_general(Af, D, ai);
            }
            const double *Pl = prec + (f * T + t) * DD, *m = means + (f * T + t) * D;
            for (int r = 0; r < D; r++) /* X = a_inv^T P */
                for (int c = 0; c < D; c++) {
                    double acc = 0.0;
                    for (int k = 0; k < D; k++) acc += ai[D * k + r] * Pl[D * k + c];
                    X[D * r + c] = acc;
                }
            for (int r = 0; r < D; r++) /* Pw = X a_inv */
                for (int c = 0; c < D; c++) {
                    double acc = 0.0;
                    for (int k = 0; k < D; k++) acc += X[D * r + k] * ai[D * k + c];
                    Pw[D * r + c] = acc;
                }
            for (int r = 0; r < D; r++) {
                double acc = 0.0;
                for (int k = 0; k < D; k++) acc += m[k] * Af[D * r + k];
                mu[r] = acc + bf[r];
            }
            double *Po = P + t * DD, *ho = h + t * D;
            for (int r = 0; r < D; r++) {
                double acc = 0.0;
                for (int k = 0; k < D; k++) acc += Pw[D * r + k] * mu[k];
                ho[r] = f ? ho[r] + acc : acc;
            }
            for (int e = 0; e < DD; e++) Po[e] = f ? Po[e] + Pw[e] : Pw[e];
        }
    }
}

static const char world_doc[] =
    "world(means, precisions, A, b, D, per_step, rotation, P, h)\n"
    "--\n\n"
    "The summed world precisions P (T, D, D) and informations h (T, D) of F frames' per-step Gaussians\n"
    "(eq 3.3-3.4): P = sum_f A_f^-T P_f A_f^-1, h = sum_f P_w,f (A_f m_f + b_f), as tpinfer.retrieval.fuse and\n"
    "tpinfer.tp_partial._world. means (F, T, D), precisions (F, T, D, D); A (F, D, D) and b (F, D), or per step\n"
    "(F, T, D, D) and (F, T, D) with per_step; rotation: every A is a rotation (its inverse its transpose).";

static PyObject *k_world(PyObject *self, PyObject *args) {
    (void)self;
    PyObject *om, *op, *oA, *ob, *oP, *oh;
    int D, per_step, rotation;
    if (!PyArg_ParseTuple(args, "OOOOippOO", &om, &op, &oA, &ob, &D, &per_step, &rotation, &oP, &oh)) return NULL;
    if (D != 2 && D != 3) {
        PyErr_SetString(PyExc_ValueError, "em_kernel.world: D must be 2 or 3");
        return NULL;
    }
    Bufs bs = {.n = 0};
    Py_ssize_t nP, nm;
    double *P = take(&bs, oP, -1, &nP, 1, "world", "P");
    if (!P) return NULL;
    Py_ssize_t T = nP / (D * D);
    double *means = take(&bs, om, -1, &nm, 0, "world", "means");
    if (!means) goto fail;
    Py_ssize_t F = nm / (T * D);
    if (F < 1 || nm != F * T * D || nP != T * D * D) {
        PyErr_SetString(PyExc_ValueError, "em_kernel.world: means must be (F, T, D) and P (T, D, D)");
        goto fail;
    }
    double *prec = take(&bs, op, F * T * D * D, NULL, 0, "world", "precisions");
    if (!prec) goto fail;
    double *A = take(&bs, oA, per_step ? F * T * D * D : F * D * D, NULL, 0, "world", "A");
    if (!A) goto fail;
    double *b = take(&bs, ob, per_step ? F * T * D : F * D, NULL, 0, "world", "b");
    if (!b) goto fail;
    double *h = take(&bs, oh, T * D, NULL, 1, "world", "h");
    if (!h) goto fail;
    Py_BEGIN_ALLOW_THREADS
    if (D == 3)
        world_loop(means, prec, A, b, F, T, per_step, rotation, P, h, 3);
    else
        world_loop(means, prec, A, b, F, T, per_step, rotation, P, h, 2);
    Py_END_ALLOW_THREADS
    release_all(&bs);
    Py_RETURN_NONE;
fail:
    release_all(&bs);
    return NULL;
}

static const char product_doc[] =
    "product(P, h, D, mean, cov)\n"
    "--\n\n"
    "Eq 3.5-3.6 from summed precisions P (T, D, D) and informations h (T, D), as\n"
    "tpinfer.retrieval.product_gaussian: cov = P^-1 (the adjugate, tpinfer.small_linalg.inv_sym), mean = cov h.";

static PyObject *k_product(PyObject *self, PyObject *args) {
    (void)self;
    PyObject *oP, *oh, *om, *oc;
    int D;
    if (!PyArg_ParseTuple(args, "OOiOO", &oP, &oh, &D, &om, &oc)) return NULL;
    if (D != 2 && D != 3) {
        PyErr_SetString(PyExc_ValueError, "em_kernel.product: D must be 2 or 3");
        return NULL;
    }
    Bufs bs = {.n = 0};
    Py_ssize_t nh;
    double *h = take(&bs, oh, -1, &nh, 0, "product", "h");
    if (!h) return NULL;
    Py_ssize_t T = nh / D;
    double *P = take(&bs, oP, T * D * D, NULL, 0, "product", "P");
    double *mean = P ? take(&bs, om, T * D, NULL, 1, "product", "mean") : NULL;
    double *cov = mean ? take(&bs, oc, T * D * D, NULL, 1, "product", "cov") : NULL;
    if (!cov) {
        release_all(&bs);
        return NULL;
    }
    Py_BEGIN_ALLOW_THREADS
    for (Py_ssize_t t = 0; t < T; t++) {
        double *C = cov + t * D * D;
        inv_sym(P + t * D * D, D, C);
        for (int r = 0; r < D; r++) {
            double acc = 0.0;
            for (int k = 0; k < D; k++) acc += C[D * r + k] * h[t * D + k];
            mean[t * D + r] = acc;
        }
    }
    Py_END_ALLOW_THREADS
    release_all(&bs);
    Py_RETURN_NONE;
}

/* ---- the planar likelihood's yaw search (tpinfer.tp_partial._yaw_terms, _yaw_costs, _yaw_search) ---- */

#define MAX_LEVELS 8
#define MAX_GRID 64

typedef struct {
    int axis, i, j;
    Py_ssize_t m;
    const double *y, *mean, *prec, *Po, *ho; /* (m, 3), (m, 3), (m, 3, 3), (m, 3, 3), (m, 3) */
    int prior, yaw_prior;
    double L[9], mu[3], yaw_mean, yaw_var;
} Yaw;

typedef struct {
    double W[9], v[3], gsg, trace_f;
} YawTerms;

/* tp_partial._yaw_terms at K angles: the sums over every `stride`-th step, times `weight` (trace_f unweighted).
 * The arithmetic runs in the axes (i, j, axis) (the identity for axis = 2, z) on scalars, the angles the
 * inner loop over component-first accumulators, so that the compiler vectorises it; W and v are put back
 * in the original axes at the end. */
VECTOR_CLONES static void yaw_terms(const Yaw *Y, const double *th, int K, Py_ssize_t stride, double weight, YawTerms *out) {
    const int ax[3] = {Y->i, Y->j, Y->axis};
    double c[MAX_GRID], s[MAX_GRID], c2[MAX_GRID], s2[MAX_GRID];
    double W[9][MAX_GRID], v[3][MAX_GRID], gsg[MAX_GRID], tr[MAX_GRID];
    for (int k = 0; k < K; k++) {
        c[k] = cos(th[k]);
        s[k] = sin(th[k]);
        c2[k] = cos(2.0 * th[k]);
        s2[k] = sin(2.0 * th[k]);
        for (int e = 0; e < 9; e++) W[e][k] = 0.0;
        v[0][k] = v[1][k] = v[2][k] = gsg[k] = tr[k] = 0.0;
    }
    for (Py_ssize_t t = 0; t < Y->m; t += stride) {
        const double *p = Y->prec + 9 * t, *mn = Y->mean + 3 * t, *yy = Y->y + 3 * t;
        const double *Po = Y->Po + 9 * t, *ho = Y->ho + 3 * t;
        double q[9], o[9];
        for (int r = 0; r < 3; r++)
            for (int e = 0; e < 3; e++) {
                q[3 * r + e] = p[3 * ax[r] + ax[e]];
                o[3 * r + e] = Po[3 * ax[r] + ax[e]];
            }
        const double hs = 0.5 * (q[0] + q[4]), hd = 0.5 * (q[0] - q[4]), pij = q[1], pia = q[2], pja = q[5];
        const double paa = q[8], mi = mn[ax[0]], mj = mn[ax[1]], ma = mn[ax[2]];
        const double y0 = yy[ax[0]], y1 = yy[ax[1]], y2 = yy[ax[2]], h0 = ho[ax[0]], h1 = ho[ax[1]], h2 = ho[ax[2]];
        const double o00 = o[0], o01 = o[1], o02 = o[2], o10 = o[3], o11 = o[4], o12 = o[5];
        const double o20 = o[6], o21 = o[7], o22 = o[8];
        for (int k = 0; k < K; k++) {
            /* F = R P R^T by the double angle (tp_partial._turned), symmetric */
            const double fii = hs + hd * c2[k] - pij * s2[k], fjj = hs - hd * c2[k] + pij * s2[k];
            const double fij = hd * s2[k] + pij * c2[k];
            const double fia = c[k] * pia - s[k] * pja, fja = s[k] * pia + c[k] * pja, faa = paa;
            const double r0 = c[k] * mi - s[k] * mj, r1 = s[k] * mi + c[k] * mj, r2 = ma;
            const double t00 = fii + o00, t01 = fij + o01, t02 = fia + o02, t10 = fij + o10, t11 = fjj + o11;
            const double t12 = fja + o12, t20 = fia + o20, t21 = fja + o21, t22 = faa + o22;
            const double g0 = ((t00 * y0 + t01 * y1) + t02 * y2) - h0 - ((fii * r0 + fij * r1) + fia * r2);
            const double g1 = ((t10 * y0 + t11 * y1) + t12 * y2) - h1 - ((fij * r0 + fjj * r1) + fja * r2);
            const double g2 = ((t20 * y0 + t21 * y1) + t22 * y2) - h2 - ((fia * r0 + fja * r1) + faa * r2);
            /* S = inv_sym(Pt), the upper triangle read */
            const double cA = t11 * t22 - t12 * t12, cB = t02 * t12 - t01 * t22, cC = t01 * t12 - t02 * t11;
            const double cD = t00 * t22 - t02 * t02, cE = t01 * t02 - t00 * t12, cF = t00 * t11 - t01 * t01;
            const double rd = 1.0 / (t00 * cA + t01 * cB + t02 * cC);
            const double s00 = cA * rd, s11 = cD * rd, s22 = cF * rd, s01 = cB * rd, s02 = cC * rd, s12 = cE * rd;
            /* FS = F S */
            const double a00 = (fii * s00 + fij * s01) + fia * s02, a01 = (fii * s01 + fij * s11) + fia * s12;
            const double a02 = (fii * s02 + fij * s12) + fia * s22;
            const double a10 = (fij * s00 + fjj * s01) + fja * s02, a11 = (fij * s01 + fjj * s11) + fja * s12;
            const double a12 = (fij * s02 + fjj * s12) + fja * s22;
            const double a20 = (fia * s00 + fja * s01) + faa * s02, a21 = (fia * s01 + fja * s11) + faa * s12;
            const double a22 = (fia * s02 + fja * s12) + faa * s22;
            W[0][k] += (a00 * fii + a01 * fij) + a02 * fia;
            W[1][k] += (a00 * fij + a01 * fjj) + a02 * fja;
            W[2][k] += (a00 * fia + a01 * fja) + a02 * faa;
            W[3][k] += (a10 * fii + a11 * fij) + a12 * fia;
            W[4][k] += (a10 * fij + a11 * fjj) + a12 * fja;
            W[5][k] += (a10 * fia + a11 * fja) + a12 * faa;
            W[6][k] += (a20 * fii + a21 * fij) + a22 * fia;
            W[7][k] += (a20 * fij + a21 * fjj) + a22 * fja;
            W[8][k] += (a20 * fia + a21 * fja) + a22 * faa;
            v[0][k] += (a00 * g0 + a01 * g1) + a02 * g2;
            v[1][k] += (a10 * g0 + a11 * g1) + a12 * g2;
            v[2][k] += (a20 * g0 + a21 * g1) + a22 * g2;
            const double sg0 = (s00 * g0 + s01 * g1) + s02 * g2, sg1 = (s01 * g0 + s11 * g1) + s12 * g2;
            const double sg2 = (s02 * g0 + s12 * g1) + s22 * g2;
            gsg[k] += g0 * sg0 + g1 * sg1 + g2 * sg2;
            tr[k] += fii + fjj + faa;
        }
    }
    for (int k = 0; k < K; k++) {
        for (int r = 0; r < 3; r++) {
            for (int e = 0; e < 3; e++) out[k].W[3 * ax[r] + ax[e]] = weight * W[3 * r + e][k];
            out[k].v[ax[r]] = weight * v[r][k];
        }
        out[k].gsg = weight * gsg[k];
        out[k].trace_f = tr[k];
    }
}

/* x = M^-1 r for a 3 x 3 M, by Gaussian elimination with partial pivoting (as LAPACK's gesv) */
static void solve3(const double *M, const double *r, double *x) {
    double a[3][4];
    for (int k = 0; k < 3; k++) {
        for (int c = 0; c < 3; c++) a[k][c] = M[3 * k + c];
        a[k][3] = r[k];
    }
    for (int c = 0; c < 3; c++) {
        int p = c;
        for (int k = c + 1; k < 3; k++)
            if (fabs(a[k][c]) > fabs(a[p][c])) p = k;
        if (p != c)
            for (int e = 0; e < 4; e++) {
                double tmp = a[c][e];
                a[c][e] = a[p][e];
                a[p][e] = tmp;
            }
        for (int k = c + 1; k < 3; k++) {
            double f = a[k][c] / a[c][c];
            for (int e = c; e < 4; e++) a[k][e] -= f * a[c][e];
        }
    }
    for (int k = 2; k >= 0; k--) {
        double acc = a[k][3];
        for (int e = k + 1; e < 3; e++) acc -= a[k][e] * x[e];
        x[k] = acc / a[k][k];
    }
}

/* numpy's remainder of a by b > 0 (the sign of b) */
static double np_mod(double a, double b) {
    double r = fmod(a, b);
    if (r) {
        if ((b < 0) != (r < 0)) r += b;
    } else {
        r = copysign(0.0, b);
    }
    return r;
}

/* tp_partial._yaw_costs from the terms: the cost, the origin b and the data part of the cost */
static double yaw_cost(const Yaw *Y, const YawTerms *T, double th, double *b, double *data) {
    if (!Y->prior) {
        solve3(T->W, T->v, b);
        double cost = T->gsg - (b[0] * T->v[0] + b[1] * T->v[1] + b[2] * T->v[2]);
        *data = cost;
        return cost;
    }
    double M[9], r[3], Wb[3], d[3], dL[3];
    for (int e = 0; e < 9; e++) M[e] = T->W[e] + Y->L[e];
    for (int k = 0; k < 3; k++) r[k] = T->v[k] + (Y->L[3 * k] * Y->mu[0] + Y->L[3 * k + 1] * Y->mu[1] + Y->L[3 * k + 2] * Y->mu[2]);
    solve3(M, r, b);
    for (int k = 0; k < 3; k++) {
        Wb[k] = (T->W[3 * k] * b[0] + T->W[3 * k + 1] * b[1]) + T->W[3 * k + 2] * b[2];
        d[k] = b[k] - Y->mu[k];
    }
    for (int k = 0; k < 3; k++) dL[k] = d[0] * Y->L[k] + d[1] * Y->L[3 + k] + d[2] * Y->L[6 + k];
    double bv = b[0] * T->v[0] + b[1] * T->v[1] + b[2] * T->v[2];
    double bWb = b[0] * Wb[0] + b[1] * Wb[1] + b[2] * Wb[2];
    *data = T->gsg - 2.0 * bv + bWb;
    double cost = *data + (d[0] * dL[0] + d[1] * dL[1] + d[2] * dL[2]);
    if (Y->yaw_prior) {
        double w = np_mod(th - Y->yaw_mean + M_PI, 2.0 * M_PI) - M_PI;
        cost += w * w / Y->yaw_var;
    }
    return cost;
}

/* Parse the arrays and the prior of a yaw kernel call into Y (buffers into bs). 0 on success. */
static int yaw_setup(Yaw *Y, Bufs *bs, PyObject *oy, PyObject *omean, PyObject *oprec, PyObject *oPo, PyObject *oho,
                     int axis, PyObject *oprior, const char *who) {
    if (axis < 0 || axis > 2) {
        PyErr_Format(PyExc_ValueError, "em_kernel.%s: axis must be 0, 1 or 2", who);
        return -1;
    }
    Y->axis = axis;
    Y->i = axis == 0 ? 1 : 0;
    Y->j = axis == 2 ? 1 : 2;
    Py_ssize_t n;
    if (!(Y->y = take(bs, oy, -1, &n, 0, who, "y"))) return -1;
    if (n % 3 || n == 0) {
        PyErr_Format(PyExc_ValueError, "em_kernel.%s: y must be (m, 3) with m >= 1", who);
        return -1;
    }
    Y->m = n / 3;
    if (!(Y->mean = take(bs, omean, 3 * Y->m, NULL, 0, who, "mean"))) return -1;
    if (!(Y->prec = take(bs, oprec, 9 * Y->m, NULL, 0, who, "prec"))) return -1;
    if (!(Y->Po = take(bs, oPo, 9 * Y->m, NULL, 0, who, "P_o"))) return -1;
    if (!(Y->ho = take(bs, oho, 3 * Y->m, NULL, 0, who, "h_o"))) return -1;
    Y->prior = Y->yaw_prior = 0;
    if (oprior == Py_None) return 0;
    /* (precision: 9 floats, mean: 3 floats, yaw mean or None, yaw variance or None) */
    PyObject *L, *mu, *ym, *yv;
    if (!PyArg_ParseTuple(oprior, "OOOO", &L, &mu, &ym, &yv)) return -1;
    PyObject *sL = PySequence_Fast(L, "prior precision"), *smu = PySequence_Fast(mu, "prior mean");
    if (!sL || !smu || PySequence_Fast_GET_SIZE(sL) != 9 || PySequence_Fast_GET_SIZE(smu) != 3) {
        Py_XDECREF(sL);
        Py_XDECREF(smu);
        if (!PyErr_Occurred()) PyErr_Format(PyExc_ValueError, "em_kernel.%s: the prior needs 9 + 3 values", who);
        return -1;
    }
    for (int e = 0; e < 9; e++) Y->L[e] = PyFloat_AsDouble(PySequence_Fast_GET_ITEM(sL, e));
    for (int e = 0; e < 3; e++) Y->mu[e] = PyFloat_AsDouble(PySequence_Fast_GET_ITEM(smu, e));
    Py_DECREF(sL);
    Py_DECREF(smu);
    Y->prior = 1;
    if (ym != Py_None && yv != Py_None) {
        Y->yaw_prior = 1;
        Y->yaw_mean = PyFloat_AsDouble(ym);
        Y->yaw_var = PyFloat_AsDouble(yv);
    }
    return PyErr_Occurred() ? -1 : 0;
}

static const char yaw_costs_doc[] =
    "yaw_costs(y, mean, prec, P_o, h_o, axis, prior, thetas, costs, origins)\n"
    "--\n\n"
    "tpinfer.tp_partial._yaw_costs on every step: the cost (K,) and the origin (K, 3) of each yaw of thetas (K,).\n"
    "y, mean (m, 3): the observed points and the frame's local means; prec (m, 3, 3) its local precisions;\n"
    "P_o (m, 3, 3), h_o (m, 3): the other frames' world precision and information; prior: None or\n"
    "(precision (9 floats), mean (3), yaw mean or None, yaw variance or None).";

static PyObject *k_yaw_costs(PyObject *self, PyObject *args) {
    (void)self;
    PyObject *oy, *omean, *oprec, *oPo, *oho, *oprior, *oth, *oc, *oo;
    int axis;
    if (!PyArg_ParseTuple(args, "OOOOOiOOOO", &oy, &omean, &oprec, &oPo, &oho, &axis, &oprior, &oth, &oc, &oo))
        return NULL;
    Bufs bs = {.n = 0};
    Yaw Y;
    Py_ssize_t K;
    double *th, *costs, *origins;
    if (yaw_setup(&Y, &bs, oy, omean, oprec, oPo, oho, axis, oprior, "yaw_costs") < 0) goto fail;
    if (!(th = take(&bs, oth, -1, &K, 0, "yaw_costs", "thetas"))) goto fail;
    if (!(costs = take(&bs, oc, K, NULL, 1, "yaw_costs", "costs"))) goto fail;
    if (!(origins = take(&bs, oo, 3 * K, NULL, 1, "yaw_costs", "origins"))) goto fail;
    Py_BEGIN_ALLOW_THREADS
    YawTerms T[64];
    double data;
    for (Py_ssize_t k0 = 0; k0 < K; k0 += 64) { /* in blocks of 64 angles */
        int nk = K - k0 < 64 ? (int)(K - k0) : 64;
        yaw_terms(&Y, th + k0, nk, 1, 1.0, T);
        for (int k = 0; k < nk; k++) costs[k0 + k] = yaw_cost(&Y, &T[k], th[k0 + k], origins + 3 * (k0 + k), &data);
    }
    Py_END_ALLOW_THREADS
    release_all(&bs);
    Py_RETURN_NONE;
fail:
    release_all(&bs);
    return NULL;
}


static const char yaw_search_doc[] =
    "yaw_search(y, mean, prec, P_o, h_o, axis, prior, theta0, levels)\n"
    "--\n\n"
    "tpinfer.tp_partial._yaw_search: the global minimum over yaw of the planar likelihood by nested grids.\n"
    "Arguments as yaw_costs; theta0 the centre of the first grid; levels: ((n, half-width, steps), ...), as\n"
    "tp_partial.YAW_LEVELS and LEVEL_STEPS. Returns (theta, b (3 floats), cost, data cost, W (9 floats, the\n"
    "summed P_f P_t^-1 P_f at theta), trace of the summed P_f).";

static PyObject *k_yaw_search(PyObject *self, PyObject *args) {
    (void)self;
    PyObject *oy, *omean, *oprec, *oPo, *oho, *oprior, *olev;
    int axis;
    double theta0;
    if (!PyArg_ParseTuple(args, "OOOOOiOdO", &oy, &omean, &oprec, &oPo, &oho, &axis, &oprior, &theta0, &olev))
        return NULL;
    int ns[MAX_LEVELS], steps[MAX_LEVELS], nl;
    double halves[MAX_LEVELS];
    PyObject *sl = PySequence_Fast(olev, "levels");
    if (!sl) return NULL;
    nl = (int)PySequence_Fast_GET_SIZE(sl);
    if (nl < 1 || nl > MAX_LEVELS) {
        Py_DECREF(sl);
        PyErr_SetString(PyExc_ValueError, "em_kernel.yaw_search: give 1 to 8 levels");
        return NULL;
    }
    for (int l = 0; l < nl; l++) {
        if (!PyArg_ParseTuple(PySequence_Fast_GET_ITEM(sl, l), "idi", &ns[l], &halves[l], &steps[l])) {
            Py_DECREF(sl);
            return NULL;
        }
        if (ns[l] < 2 || ns[l] > MAX_GRID || steps[l] < 1) {
            Py_DECREF(sl);
            PyErr_SetString(PyExc_ValueError, "em_kernel.yaw_search: a level needs 2 to 64 angles and steps >= 1");
            return NULL;
        }
    }
    Py_DECREF(sl);
    Bufs bs = {.n = 0};
    Yaw Y;
    if (yaw_setup(&Y, &bs, oy, omean, oprec, oPo, oho, axis, oprior, "yaw_search") < 0) {
        release_all(&bs);
        return NULL;
    }
    double best = theta0, b[3], cost, data;
    YawTerms T;
    Py_BEGIN_ALLOW_THREADS
    double th[MAX_GRID], costs[MAX_GRID], bb[3], dd;
    YawTerms terms[MAX_GRID];
    Py_ssize_t m = Y.m;
    for (int l = 0; l < nl; l++) {
        int n = ns[l], endpoint = halves[l] < M_PI;
        double half = halves[l], step = (half - (-half)) / (double)(endpoint ? n - 1 : n); /* numpy's linspace */
        for (int k = 0; k < n; k++) th[k] = best + ((double)k * step + (-half));
        if (endpoint) th[n - 1] = best + half;
        Py_ssize_t stride = m / steps[l] > 1 ? m / steps[l] : 1;
        double weight = (double)m / (double)((m + stride - 1) / stride);
        int kmin = 0;
        yaw_terms(&Y, th, n, stride, weight, terms);
        for (int k = 0; k < n; k++) {
            costs[k] = yaw_cost(&Y, &terms[k], th[k], bb, &dd);
            if (costs[k] < costs[kmin]) kmin = k;
        }
        best = th[kmin];
        if (half < M_PI && kmin > 0 && kmin < n - 1) { /* tp_partial._parabola_vertex */
            double c0 = costs[kmin - 1], c1 = costs[kmin], c2 = costs[kmin + 1];
            double h = th[1] - th[0], curv = c0 - 2.0 * c1 + c2;
            if (curv > 0) best = th[kmin] + 0.5 * h * (c0 - c2) / curv;
        }
    }
    yaw_terms(&Y, &best, 1, 1, 1.0, &T);
    cost = yaw_cost(&Y, &T, best, b, &data);
    Py_END_ALLOW_THREADS
    release_all(&bs);
    return Py_BuildValue("dNddNd", best, tuple_of(b, 3), cost, data, tuple_of(T.W, 9), T.trace_f);
}

/* ---- one re-linearised step of the likelihood (tpinfer.tp_partial._local_step), the in-plane design ---- */

/* x = M^-1 r for an n x n M (n <= 5), Gaussian elimination with partial pivoting; 0 if a pivot is below
 * 1e-13 of the largest entry (singular: the caller falls back to the least-squares solution). */
static int solve_n(const double *M, const double *r, int n, double *x) {
    double a[5][6], big = 0.0;
    for (int k = 0; k < n; k++) {
        for (int c = 0; c < n; c++) {
            a[k][c] = M[n * k + c];
            if (fabs(a[k][c]) > big) big = fabs(a[k][c]);
        }
        a[k][n] = r[k];
    }
    if (!(big > 0.0)) return 0;
    for (int c = 0; c < n; c++) {
        int p = c;
        for (int k = c + 1; k < n; k++)
            if (fabs(a[k][c]) > fabs(a[p][c])) p = k;
        if (!(fabs(a[p][c]) > 1e-13 * big)) return 0;
        if (p != c)
            for (int e = 0; e <= n; e++) {
                double tmp = a[c][e];
                a[c][e] = a[p][e];
                a[p][e] = tmp;
            }
        for (int k = c + 1; k < n; k++) {
            double f = a[k][c] / a[c][c];
            for (int e = c; e <= n; e++) a[k][e] -= f * a[c][e];
        }
    }
    for (int k = n - 1; k >= 0; k--) {
        double acc = a[k][n];
        for (int e = k + 1; e < n; e++) acc -= a[k][e] * x[e];
        x[k] = acc / a[k][k];
    }
    return 1;
}

/* out = M v for a D x D M */
static inline void mv(const double *M, const double *v, int D, double *out) {
    for (int r = 0; r < D; r++) {
        double acc = 0.0;
        for (int k = 0; k < D; k++) acc += M[D * r + k] * v[k];
        out[r] = acc;
    }
}

/* out = A B for D x D matrices */
static inline void mm(const double *A, const double *B, int D, double *out) {
    for (int r = 0; r < D; r++)
        for (int c = 0; c < D; c++) {
            double acc = 0.0;
            for (int k = 0; k < D; k++) acc += A[D * r + k] * B[D * k + c];
            out[D * r + c] = acc;
        }
}

/* sum_t (y_t - mu_t)^T P_t (y_t - mu_t) with P_t = Po + P, mu_t = P_t^-1 (ho + h) (tp_partial._data_cost) */
static double data_cost(const double *y, const double *Po, const double *ho, const double *P, const double *h,
                        Py_ssize_t m, int D) {
    int DD = D * D;
    double cost = 0.0, Pt[9], S[9], hh[3], mu[3], e[3], Pe[3];
    for (Py_ssize_t t = 0; t < m; t++) {
        for (int k = 0; k < DD; k++) Pt[k] = Po[t * DD + k] + P[t * DD + k];
        for (int k = 0; k < D; k++) hh[k] = ho[t * D + k] + h[t * D + k];
        inv_sym(Pt, D, S);
        mv(S, hh, D, mu);
        for (int k = 0; k < D; k++) e[k] = y[t * D + k] - mu[k];
        mv(Pt, e, D, Pe);
        for (int k = 0; k < D; k++) cost += e[k] * Pe[k];
    }
    return cost;
}

/* tp_partial._prior_cost: (b - mu)^T L (b - mu), with a planar axis plus the yaw's term */
static double prior_cost(const Yaw *pr, const double *A, const double *b, int D, int axis, int i, int j) {
    if (!pr->prior) return 0.0;
    double d[3], Ld[3], cost = 0.0;
    for (int k = 0; k < D; k++) d[k] = b[k] - pr->mu[k];
    for (int k = 0; k < D; k++) {
        Ld[k] = 0.0;
        for (int l = 0; l < D; l++) Ld[k] += d[l] * pr->L[D * l + k];
    }
    for (int k = 0; k < D; k++) cost += d[k] * Ld[k];
    if (axis >= 0 && pr->yaw_prior) {
        double w = np_mod(atan2(A[3 * j + i], A[3 * i + i]) - pr->yaw_mean + M_PI, 2.0 * M_PI) - M_PI;
        cost += w * w / pr->yaw_var;
    }
    return cost;
}

/* The computation of k_local_step, inlined with D a constant (D = 2, 3): returns 0 where a normal matrix is singular */
static inline __attribute__((always_inline)) int local_core(
        const double *y, const double *mean, const double *prec, const double *Pf, const double *hf, const double *Po,
        const double *ho, Py_ssize_t m, int axis, int scaling, const Yaw *pr, double *work, double *Pn, double *hn,
        double *A, double *sA, double *b, double *scale, double *resid, double *sv, double *share, double *after,
        double *before, const int D) {
    const int DD = D * D, Q = 2 + D;
    const int i = axis < 0 ? 0 : (axis == 0 ? 1 : 0), j = axis < 0 ? 1 : (axis == 2 ? 1 : 2);
    double *Ks = work, *Ws = work + m * DD, *ks = work + 2 * m * DD, *Pys = ks + m * D;
    double G[25] = {0}, rhs[5] = {0}, Wsum[9] = {0}, trf = 0.0, q[5];
    int solved;
    *resid = 0.0;
    *scale = 1.0;
    for (Py_ssize_t t = 0; t < m; t++) {
        const double *pf = Pf + t * DD, *mt = mean + t * D;
        double Pt[9], S[9], *K = Ks + t * DD, *W = Ws + t * DD, *k = ks + t * D, *Py = Pys + t * D, yk[3];
        double B[3][5] = {{0}}, cc[3] = {0}, WB[3][5], r[3], Wc[3];
        for (int e = 0; e < DD; e++) Pt[e] = Po[t * DD + e] + pf[e];
        inv_sym(Pt, D, S);
        mv(S, ho + t * D, D, k);
        mm(S, pf, D, K);
        mm(pf, K, D, W);
        for (int e = 0; e < D; e++) yk[e] = y[t * D + e] - k[e];
        mv(pf, yk, D, Py);
        B[i][0] = mt[i]; B[i][1] = -mt[j]; B[j][0] = mt[j]; B[j][1] = mt[i];
        for (int e = 0; e < D; e++) B[e][2 + e] = 1.0;
        if (axis >= 0) cc[axis] = mt[axis];
        for (int r0 = 0; r0 < D; r0++)
            for (int c = 0; c < Q; c++) {
                double acc = 0.0;
                for (int e = 0; e < D; e++) acc += W[D * r0 + e] * B[e][c];
                WB[r0][c] = acc;
            }
        for (int a = 0; a < Q; a++)
            for (int c = 0; c < Q; c++) {
                double acc = 0.0;
                for (int e = 0; e < D; e++) acc += B[e][a] * WB[e][c];
                G[Q * a + c] += acc;
            }
        mv(W, cc, D, Wc);
        for (int e = 0; e < D; e++) r[e] = Py[e] - Wc[e];
        for (int a = 0; a < Q; a++) {
            double acc = 0.0;
            for (int e = 0; e < D; e++) acc += B[e][a] * r[e];
            rhs[a] += acc;
        }
        for (int e = 0; e < DD; e++) Wsum[e] += W[e];
        for (int e = 0; e < D; e++) trf += pf[D * e + e];
    }
    solved = solve_n(G, rhs, Q, q);
    if (solved) {
        /* tp_partial._rotation, the in-plane form */
        double h = hypot(q[0], q[1]), cth = 1.0, sth = 0.0;
        if (h > 0) { cth = q[0] / h; sth = q[1] / h; }
        for (int e = 0; e < DD; e++) A[e] = (e % (D + 1) == 0) ? 1.0 : 0.0;
        A[D * i + i] = A[D * j + j] = cth;
        A[D * j + i] = sth;
        A[D * i + j] = -sth;
        *scale = (scaling && h > 0) ? h : 1.0;
        for (int e = 0; e < DD; e++) sA[e] = *scale * A[e];
        double rhs2[3] = {0}, M[9], r2[3];
        for (Py_ssize_t t = 0; t < m; t++) {
            double x[3], Wx[3];
            mv(sA, mean + t * D, D, x);
            mv(Ws + t * DD, x, D, Wx);
            for (int e = 0; e < D; e++) rhs2[e] += Pys[t * D + e] - Wx[e];
        }
        for (int e = 0; e < DD; e++) M[e] = Wsum[e] + (pr->prior ? pr->L[e] : 0.0);
        for (int e = 0; e < D; e++) {
            double Lmu = 0.0;
            if (pr->prior)
                for (int l = 0; l < D; l++) Lmu += pr->L[D * e + l] * pr->mu[l];
            r2[e] = rhs2[e] + Lmu;
        }
        solved = solve_n(M, r2, D, b);
    }
    if (solved) {
        double ai[9];
        inv_general(sA, D, ai);
        for (Py_ssize_t t = 0; t < m; t++) { /* the residual and the step's world terms */
            double x[3], Kx[3], X[9], Pw[9], mu[3];
            mv(sA, mean + t * D, D, x);
            for (int e = 0; e < D; e++) x[e] += b[e];
            mv(Ks + t * DD, x, D, Kx);
            for (int e = 0; e < D; e++) {
                double ee = y[t * D + e] - ks[t * D + e] - Kx[e];
                *resid += ee * ee;
            }
            const double *Pl = prec + t * DD;
            for (int r0 = 0; r0 < D; r0++) /* a_inv^T P a_inv, as the world kernel */
                for (int c = 0; c < D; c++) {
                    double acc = 0.0;
                    for (int k = 0; k < D; k++) acc += ai[D * k + r0] * Pl[D * k + c];
                    X[D * r0 + c] = acc;
                }
            for (int r0 = 0; r0 < D; r0++)
                for (int c = 0; c < D; c++) {
                    double acc = 0.0;
                    for (int k = 0; k < D; k++) acc += X[D * r0 + k] * ai[D * k + c];
                    Pw[D * r0 + c] = acc;
                }
            for (int r0 = 0; r0 < D; r0++) {
                double acc = 0.0;
                for (int k = 0; k < D; k++) acc += mean[t * D + k] * sA[D * r0 + k];
                mu[r0] = acc + b[r0];
            }
            for (int e = 0; e < DD; e++) Pn[t * DD + e] = Pw[e];
            mv(Pw, mu, D, hn + t * D);
        }
        *resid /= (double)m;
        double g00 = G[0], g01 = G[1], g10 = G[Q], g11 = G[Q + 1]; /* the rotation block's eigenvalues */
        double mid = 0.5 * (g00 + g11), rad = hypot(0.5 * (g00 - g11), 0.5 * (g01 + g10));
        sv[0] = sqrt(fmax(mid + rad, 0.0));
        sv[1] = sqrt(fmax(mid - rad, 0.0));
        *share = (Wsum[0] + Wsum[D + 1] + (D == 3 ? Wsum[8] : 0.0)) / trf;
        *after = data_cost(y, Po, ho, Pn, hn, m, D);
        if (isnan(*before)) *before = data_cost(y, Po, ho, Pf, hf, m, D);
    }
    return solved;
}

static const char local_step_doc[] =
    "local_step(y, mean, prec, P_f, h_f, P_o, h_o, D, axis, scaling, prior, old_A, old_b, before, P_new, h_new)\n"
    "--\n\n"
    "tpinfer.tp_partial._local_step for the in-plane design (D = 2, or D = 3 with a planar axis; axis -1: none):\n"
    "frame f's re-linearised least-squares step (tp_partial._update) and whether it does not raise the objective\n"
    "(tp_partial._descends). y, mean (m, D); prec (m, D, D) the frame's local precisions; P_f, h_f its current\n"
    "world terms, P_o, h_o the other frames'; prior None or (precision (D*D floats), mean (D), yaw mean or None,\n"
    "yaw variance or None); old_A, old_b the frame now (D*D and D floats); before: the data cost now, or NaN.\n"
    "P_new (m, D, D), h_new (m, D): out, the step's world terms. Returns None where the normal matrix is singular\n"
    "(the caller solves it by least squares), else (A, b, scale, residual, (sv0, sv1), share, taken, after, before).";

static PyObject *k_local_step(PyObject *self, PyObject *args) {
    (void)self;
    PyObject *oy, *omean, *oprec, *oPf, *ohf, *oPo, *oho, *oprior, *oA0, *ob0, *oPn, *ohn;
    int D, axis, scaling;
    double before;
    if (!PyArg_ParseTuple(args, "OOOOOOOiipOOOdOO", &oy, &omean, &oprec, &oPf, &ohf, &oPo, &oho, &D, &axis, &scaling,
                          &oprior, &oA0, &ob0, &before, &oPn, &ohn))
        return NULL;
    if (!((D == 2 && axis == -1) || (D == 3 && axis >= 0 && axis <= 2))) {
        PyErr_SetString(PyExc_ValueError, "em_kernel.local_step: D = 2 without an axis or D = 3 with axis 0, 1 or 2");
        return NULL;
    }
    int i = axis < 0 ? 0 : (axis == 0 ? 1 : 0), j = axis < 0 ? 1 : (axis == 2 ? 1 : 2), DD = D * D;
    Bufs bs = {.n = 0};
    Py_ssize_t ny;
    const double *y = take(&bs, oy, -1, &ny, 0, "local_step", "y"), *mean = NULL, *prec = NULL, *Pf = NULL;
    const double *hf = NULL, *Po = NULL, *ho = NULL;
    double *Pn = NULL, *hn = NULL, *work = NULL;
    Py_ssize_t m = y ? ny / D : 0;
    if (y && (m < 1 || m * D != ny)) {
        PyErr_SetString(PyExc_ValueError, "em_kernel.local_step: y must be (m, D) with m >= 1");
        goto fail;
    }
    if (!y || !(mean = take(&bs, omean, m * D, NULL, 0, "local_step", "mean"))
        || !(prec = take(&bs, oprec, m * DD, NULL, 0, "local_step", "prec"))
        || !(Pf = take(&bs, oPf, m * DD, NULL, 0, "local_step", "P_f"))
        || !(hf = take(&bs, ohf, m * D, NULL, 0, "local_step", "h_f"))
        || !(Po = take(&bs, oPo, m * DD, NULL, 0, "local_step", "P_o"))
        || !(ho = take(&bs, oho, m * D, NULL, 0, "local_step", "h_o"))
        || !(Pn = take(&bs, oPn, m * DD, NULL, 1, "local_step", "P_new"))
        || !(hn = take(&bs, ohn, m * D, NULL, 1, "local_step", "h_new")))
        goto fail;
    Yaw pr = {.prior = 0, .yaw_prior = 0};
    if (oprior != Py_None) { /* the prior's fields of a Yaw (its arrays unused) */
        PyObject *L, *mu, *ym, *yv;
        if (!PyArg_ParseTuple(oprior, "OOOO", &L, &mu, &ym, &yv)) goto fail;
        PyObject *sL = PySequence_Fast(L, "prior precision"), *smu = PySequence_Fast(mu, "prior mean");
        if (!sL || !smu || PySequence_Fast_GET_SIZE(sL) != DD || PySequence_Fast_GET_SIZE(smu) != D) {
            Py_XDECREF(sL);
            Py_XDECREF(smu);
            if (!PyErr_Occurred()) PyErr_SetString(PyExc_ValueError, "em_kernel.local_step: the prior needs D*D + D values");
            goto fail;
        }
        for (int e = 0; e < DD; e++) pr.L[e] = PyFloat_AsDouble(PySequence_Fast_GET_ITEM(sL, e));
        for (int e = 0; e < D; e++) pr.mu[e] = PyFloat_AsDouble(PySequence_Fast_GET_ITEM(smu, e));
        Py_DECREF(sL);
        Py_DECREF(smu);
        pr.prior = 1;
        if (ym != Py_None && yv != Py_None) {
            pr.yaw_prior = 1;
            pr.yaw_mean = PyFloat_AsDouble(ym);
            pr.yaw_var = PyFloat_AsDouble(yv);
        }
    }
    double A0[9], b0[3];
    {
        PyObject *sA = PySequence_Fast(oA0, "old A"), *sb = PySequence_Fast(ob0, "old b");
        if (!sA || !sb || PySequence_Fast_GET_SIZE(sA) != DD || PySequence_Fast_GET_SIZE(sb) != D) {
            Py_XDECREF(sA);
            Py_XDECREF(sb);
            if (!PyErr_Occurred()) PyErr_SetString(PyExc_ValueError, "em_kernel.local_step: old_A needs D*D, old_b D values");
            goto fail;
        }
        for (int e = 0; e < DD; e++) A0[e] = PyFloat_AsDouble(PySequence_Fast_GET_ITEM(sA, e));
        for (int e = 0; e < D; e++) b0[e] = PyFloat_AsDouble(PySequence_Fast_GET_ITEM(sb, e));
        Py_DECREF(sA);
        Py_DECREF(sb);
    }
    if (PyErr_Occurred()) goto fail;
    /* per step: K = P_t^-1 P_f, W = P_f K, k = P_t^-1 h_o, P_f (y - k) */
    work = PyMem_Malloc(m * (2 * DD + 2 * D) * sizeof(double));
    if (!work) {
        PyErr_NoMemory();
        goto fail;
    }
    double A[9], sA[9], b[3], resid = 0.0, scale = 1.0, after = 0.0, sv[2] = {0.0, 0.0}, share = 0.0;
    int solved;
    Py_BEGIN_ALLOW_THREADS
    if (D == 3)
        solved = local_core(y, mean, prec, Pf, hf, Po, ho, m, axis, scaling, &pr, work, Pn, hn, A, sA, b, &scale, &resid,
                            sv, &share, &after, &before, 3);
    else
        solved = local_core(y, mean, prec, Pf, hf, Po, ho, m, axis, scaling, &pr, work, Pn, hn, A, sA, b, &scale, &resid,
                            sv, &share, &after, &before, 2);
    Py_END_ALLOW_THREADS
    PyMem_Free(work);
    release_all(&bs);
    if (!solved) Py_RETURN_NONE;
    int taken = after + prior_cost(&pr, sA, b, D, axis, i, j) <= before + prior_cost(&pr, A0, b0, D, axis, i, j);
    return Py_BuildValue("NNdd(dd)dNdd", tuple_of(A, DD), tuple_of(b, D), scale, resid, sv[0], sv[1], share,
                         PyBool_FromLong(taken), after, before);
fail:
    PyMem_Free(work);
    release_all(&bs);
    return NULL;
}

/* ---- weighted Procrustes of a rotation in a plane (tpinfer.procrustes.procrustes_normalized) ---- */

static const char procrustes_doc[] =
    "procrustes(X, Y, w, D, axis, scaling, spread_rtol, rank_rtol)\n"
    "--\n\n"
    "tpinfer.procrustes.procrustes_normalized for a rotation in a plane: about `axis` (D = 3) or the 2-D rotation\n"
    "(D = 2, axis -1), no mirror. X, Y (N, D), w (N,) summing to 1. Returns (A (D*D floats), b (D), scale,\n"
    "residual, (sv0, sv1)), or None where the Python function raises (degenerate points, overflow, a scale <= 0).";

static PyObject *k_procrustes(PyObject *self, PyObject *args) {
    (void)self;
    PyObject *oX, *oY, *ow;
    int D, axis, scaling;
    double spread_rtol, rank_rtol;
    if (!PyArg_ParseTuple(args, "OOOiipdd", &oX, &oY, &ow, &D, &axis, &scaling, &spread_rtol, &rank_rtol)) return NULL;
    if (!((D == 2 && axis == -1) || (D == 3 && axis >= 0 && axis <= 2))) {
        PyErr_SetString(PyExc_ValueError, "em_kernel.procrustes: D = 2 without an axis or D = 3 with axis 0, 1 or 2");
        return NULL;
    }
    Bufs bs = {.n = 0};
    Py_ssize_t N;
    const double *w = take(&bs, ow, -1, &N, 0, "procrustes", "w"), *X = NULL, *Y = NULL;
    if (!w || !(X = take(&bs, oX, N * D, NULL, 0, "procrustes", "X")) || !(Y = take(&bs, oY, N * D, NULL, 0,
                                                                                       "procrustes", "Y"))) {
        release_all(&bs);
        return NULL;
    }
    int i = axis < 0 ? 0 : (axis == 0 ? 1 : 0), j = axis < 0 ? 1 : (axis == 2 ? 1 : 2), ok = 1;
    double mx[3] = {0}, my[3] = {0}, vx = 0.0, vy = 0.0, M[9] = {0}, A[9], b[3], sv[2], scale = 1.0, res = 0.0;
    Py_BEGIN_ALLOW_THREADS
    for (Py_ssize_t n = 0; n < N; n++)
        for (int k = 0; k < D; k++) {
            mx[k] += w[n] * X[n * D + k];
            my[k] += w[n] * Y[n * D + k];
        }
    for (Py_ssize_t n = 0; n < N; n++) {
        double xc[3], yc[3], sx = 0.0, sy = 0.0;
        for (int k = 0; k < D; k++) {
            xc[k] = X[n * D + k] - mx[k];
            yc[k] = Y[n * D + k] - my[k];
            sx += xc[k] * xc[k];
            sy += yc[k] * yc[k];
        }
        vx += w[n] * sx;
        vy += w[n] * sy;
        for (int r = 0; r < D; r++)
            for (int c = 0; c < D; c++) M[D * r + c] += (yc[r] * w[n]) * xc[c];
    }
    double msx = vx, msy = vy;
    for (int k = 0; k < D; k++) {
        msx += mx[k] * mx[k];
        msy += my[k] * my[k];
    }
    if (!isfinite(vx * vy) || vx <= spread_rtol * spread_rtol * (1.0 + msx) || vy <= spread_rtol * spread_rtol * (1.0 + msy))
        ok = 0;
    double tol = rank_rtol * sqrt(vx * vy);
    double mii = M[D * i + i], mij = M[D * i + j], mji = M[D * j + i], mjj = M[D * j + j];
    double c = mii + mjj, s_ = mji - mij;
    double p = hypot(mii + mjj, mji - mij), q = hypot(mii - mjj, mij + mji); /* procrustes.plane_singular_values */
    sv[0] = 0.5 * (p + q);
    sv[1] = 0.5 * fabs(p - q);
    if (ok && (axis >= 0 ? hypot(c, s_) <= tol : !(sv[0] > tol))) ok = 0;
    if (ok) {
        double th = atan2(s_, c), ct = cos(th), st = sin(th);
        for (int e = 0; e < D * D; e++) A[e] = (e % (D + 1) == 0) ? 1.0 : 0.0;
        A[D * i + i] = A[D * j + j] = ct;
        A[D * j + i] = st;
        A[D * i + j] = -st;
        if (scaling) {
            double tr = 0.0;
            for (int e = 0; e < D * D; e++) tr += A[e] * M[e];
            scale = tr / vx;
            if (!(scale > 0)) ok = 0;
        }
    }
    if (ok) {
        for (int r = 0; r < D; r++) {
            double acc = 0.0;
            for (int k = 0; k < D; k++) acc += A[D * r + k] * mx[k];
            b[r] = my[r] - scale * acc;
        }
        for (Py_ssize_t n = 0; n < N; n++) {
            double e2 = 0.0;
            for (int r = 0; r < D; r++) {
                double acc = 0.0;
                for (int k = 0; k < D; k++) acc += (scale * X[n * D + k]) * A[D * r + k];
                double e = Y[n * D + r] - (acc + b[r]);
                e2 += e * e;
            }
            res += w[n] * e2;
        }
    }
    Py_END_ALLOW_THREADS
    release_all(&bs);
    if (!ok) Py_RETURN_NONE;
    return Py_BuildValue("NNdd(dd)", tuple_of(A, D * D), tuple_of(b, D), scale, res, sv[0], sv[1]);
}

/* ---- a pair of frames reconciled step by step (tpinfer.reconcile.reconciled_frames, _toward, _turn) ---- */

/* reconcile._turn of one step: the rotation `delta` (D x D) scaled in angle by w, into out; 0 at a half turn (the
 * caller leaves the pair to the Python code, which takes the axis from the symmetric part there) */
static int turn_step(const double *d, double w, int D, double *out) {
    if (w == 0.0 && D == 2) { /* a zero turn: the identity, as the formulas below give it exactly */
        out[0] = 1.0; out[1] = 0.0; out[2] = 0.0; out[3] = 1.0;
        return 1;
    }
    if (D == 2) {
        double ang = atan2(d[2], d[0]) * w, c = cos(ang), s = sin(ang);
        out[0] = c; out[1] = -s; out[2] = s; out[3] = c;
        return 1;
    }
    double k0 = 0.5 * (d[7] - d[5]), k1 = 0.5 * (d[2] - d[6]), k2 = 0.5 * (d[3] - d[1]);
    double ang = atan2(sqrt(k0 * k0 + k1 * k1 + k2 * k2), 0.5 * ((d[0] + d[4] + d[8]) - 1.0));
    double x0 = 0.0, x1 = 0.0, x2 = 0.0;
    if (ang > 1e-12 && ang > M_PI - 1e-6) return 0; /* a half turn, whatever the weight (reconcile._turn checks all) */
    if (w == 0.0) { /* a zero turn: the identity, as the formulas below give it exactly */
        for (int e = 0; e < 9; e++) out[e] = (e % 4 == 0) ? 1.0 : 0.0;
        return 1;
    }
    if (ang > 1e-12) {
        double sn = sin(ang);
        x0 = k0 / sn; x1 = k1 / sn; x2 = k2 / sn;
    }
    double a = ang * w, sa = sin(a), ca = 1.0 - cos(a);
    double K[9] = {0.0, -x2, x1, x2, 0.0, -x0, -x1, x0, 0.0}, KK[9];
    mm(K, K, 3, KK);
    for (int e = 0; e < 9; e++) out[e] = ((e % 4 == 0) ? 1.0 : 0.0) + sa * K[e] + ca * KK[e];
    return 1;
}

/* reconcile._toward of one step: (A, b) moved toward (At, bt) by w, into (Ao, bo); 0 at a half turn */
static int toward_step(const double *A, const double *b, const double *At, const double *bt, double w, int D,
                       double *Ao, double *bo) {
    double AT[9], delta[9], Rw[9];
    for (int r = 0; r < D; r++)
        for (int c = 0; c < D; c++) AT[D * r + c] = A[D * c + r];
    mm(At, AT, D, delta);
    if (!turn_step(delta, w, D, Rw)) return 0;
    mm(Rw, A, D, Ao);
    for (int k = 0; k < D; k++) bo[k] = b[k] + w * (bt[k] - b[k]);
    return 1;
}

static const char reconcile_doc[] =
    "reconcile(A_i, b_i, A_j, b_j, R, off, alpha, D, out_Ai, out_bi, out_Aj, out_bj)\n"
    "--\n\n"
    "tpinfer.reconcile.reconciled_frames for one pair (first i, second j): per step t the first frame moved toward\n"
    "the pose the second implies through the training relation (R, off) by alpha_t, the second toward the pose the\n"
    "first implies by 1 - alpha_t. A_i, A_j (T, D, D), b_i, b_j (T, D), R (D, D), off (D,), alpha (T,). Writes the\n"
    "outputs and returns True, or returns False (outputs undefined) where a step turns by half a turn.";

static PyObject *k_reconcile(PyObject *self, PyObject *args) {
    (void)self;
    PyObject *oAi, *obi, *oAj, *obj, *oR, *ooff, *oal, *o1, *o2, *o3, *o4;
    int D;
    if (!PyArg_ParseTuple(args, "OOOOOOOiOOOO", &oAi, &obi, &oAj, &obj, &oR, &ooff, &oal, &D, &o1, &o2, &o3, &o4))
        return NULL;
    if (D != 2 && D != 3) {
        PyErr_SetString(PyExc_ValueError, "em_kernel.reconcile: D must be 2 or 3");
        return NULL;
    }
    Bufs bs = {.n = 0};
    Py_ssize_t T;
    const double *al = take(&bs, oal, -1, &T, 0, "reconcile", "alpha"), *Ai = NULL, *bi = NULL, *Aj = NULL;
    const double *bj = NULL, *R = NULL, *off = NULL;
    double *Ai2 = NULL, *bi2 = NULL, *Aj2 = NULL, *bj2 = NULL;
    int DD = D * D, ok = 1;
    if (!al || !(Ai = take(&bs, oAi, T * DD, NULL, 0, "reconcile", "A_i")) || !(bi = take(&bs, obi, T * D, NULL, 0,
                                                                                          "reconcile", "b_i"))
        || !(Aj = take(&bs, oAj, T * DD, NULL, 0, "reconcile", "A_j"))
        || !(bj = take(&bs, obj, T * D, NULL, 0, "reconcile", "b_j"))
        || !(R = take(&bs, oR, DD, NULL, 0, "reconcile", "R")) || !(off = take(&bs, ooff, D, NULL, 0, "reconcile", "off"))
        || !(Ai2 = take(&bs, o1, T * DD, NULL, 1, "reconcile", "out_Ai"))
        || !(bi2 = take(&bs, o2, T * D, NULL, 1, "reconcile", "out_bi"))
        || !(Aj2 = take(&bs, o3, T * DD, NULL, 1, "reconcile", "out_Aj"))
        || !(bj2 = take(&bs, o4, T * D, NULL, 1, "reconcile", "out_bj"))) {
        release_all(&bs);
        return NULL;
    }
    Py_BEGIN_ALLOW_THREADS
    double RT[9];
    for (int r = 0; r < D; r++)
        for (int c = 0; c < D; c++) RT[D * r + c] = R[D * c + r];
    for (Py_ssize_t t = 0; t < T && ok; t++) {
        const double *ai = Ai + t * DD, *aj = Aj + t * DD, *pi = bi + t * D, *pj = bj + t * D;
        double Ais[9], Ajs[9], bis[3], bjs[3], v[3];
        mm(aj, RT, D, Ais); /* the first frame as the second implies it: a* = b o rel^-1 */
        mv(Ais, off, D, v);
        for (int k = 0; k < D; k++) bis[k] = pj[k] - v[k];
        mm(ai, R, D, Ajs); /* the second as the first implies it: b* = a o rel */
        mv(ai, off, D, v);
        for (int k = 0; k < D; k++) bjs[k] = pi[k] + v[k];
        ok = toward_step(ai, pi, Ais, bis, al[t], D, Ai2 + t * DD, bi2 + t * D)
             && toward_step(aj, pj, Ajs, bjs, 1.0 - al[t], D, Aj2 + t * DD, bj2 + t * D);
    }
    Py_END_ALLOW_THREADS
    release_all(&bs);
    return PyBool_FromLong(ok);
}

/* ---- how far pairs of frames depart from their training relation (tpinfer.frame_relations.departures) ---- */

static const char departures_doc[] =
    "departures(A1, b1, A2, b2, offset, rotation, D, d_off, d_turn, orthogonal)\n"
    "--\n\n"
    "tpinfer.frame_relations.FrameRelation.departure of P pairs: the second frame's origin in the first's\n"
    "coordinates, A1^-1 (b2 - b1), and A1^-1 A2, against the training relation's offset (P, D) and rotation\n"
    "(P, D, D): d_off (P,) the distance of the offsets, d_turn (P,) the angle of rotation^T A1^-1 A2 [rad],\n"
    "orthogonal (P,) 1 where A1^-1 A2 is orthogonal to 1e-9 (else the angle is left to the Python code, which\n"
    "takes the polar factor). A1, A2 (P, D, D), b1, b2 (P, D); D = 2, 3.";

static PyObject *k_departures(PyObject *self, PyObject *args) {
    (void)self;
    PyObject *oA1, *ob1, *oA2, *ob2, *ooff, *orot, *o1, *o2, *o3;
    int D;
    if (!PyArg_ParseTuple(args, "OOOOOOiOOO", &oA1, &ob1, &oA2, &ob2, &ooff, &orot, &D, &o1, &o2, &o3)) return NULL;
    if (D != 2 && D != 3) {
        PyErr_SetString(PyExc_ValueError, "em_kernel.departures: D must be 2 or 3");
        return NULL;
    }
    Bufs bs = {.n = 0};
    Py_ssize_t P;
    double *doff = take(&bs, o1, -1, &P, 1, "departures", "d_off"), *dturn = NULL, *orth = NULL;
    const double *A1 = NULL, *b1 = NULL, *A2 = NULL, *b2 = NULL, *off = NULL, *rot = NULL;
    int DD = D * D;
    if (!doff || !(dturn = take(&bs, o2, P, NULL, 1, "departures", "d_turn"))
        || !(orth = take(&bs, o3, P, NULL, 1, "departures", "orthogonal"))
        || !(A1 = take(&bs, oA1, P * DD, NULL, 0, "departures", "A1")) || !(b1 = take(&bs, ob1, P * D, NULL, 0,
                                                                                        "departures", "b1"))
        || !(A2 = take(&bs, oA2, P * DD, NULL, 0, "departures", "A2")) || !(b2 = take(&bs, ob2, P * D, NULL, 0,
                                                                                        "departures", "b2"))
        || !(off = take(&bs, ooff, P * D, NULL, 0, "departures", "offset"))
        || !(rot = take(&bs, orot, P * DD, NULL, 0, "departures", "rotation"))) {
        release_all(&bs);
        return NULL;
    }
    for (Py_ssize_t k = 0; k < P; k++) {
        double ai[9], M[9], db[3], o[3], d2 = 0.0, tr = 0.0, ortho = 1.0;
        inv_general(A1 + k * DD, D, ai);
        mm(ai, A2 + k * DD, D, M);
        for (int e = 0; e < D; e++) db[e] = b2[k * D + e] - b1[k * D + e];
        mv(ai, db, D, o);
        for (int e = 0; e < D; e++) d2 += (o[e] - off[k * D + e]) * (o[e] - off[k * D + e]);
        for (int r = 0; r < D; r++)
            for (int c = r; c < D; c++) {
                double g = 0.0;
                for (int e = 0; e < D; e++) g += M[D * e + r] * M[D * e + c];
                if (fabs(g - (r == c ? 1.0 : 0.0)) > 1e-9) ortho = 0.0;
            }
        for (int e = 0; e < DD; e++) tr += M[e] * rot[k * DD + e];
        double cth = (tr - (D - 2)) / 2.0;
        doff[k] = sqrt(d2);
        dturn[k] = acos(cth > 1.0 ? 1.0 : (cth < -1.0 ? -1.0 : cth));
        orth[k] = ortho;
    }
    release_all(&bs);
    Py_RETURN_NONE;
}

/* ---- open-end DTW (tpinfer.phase.dtw_prefix_costs) ---- */

static const char dtw_doc[] =
    "dtw_last_row(s1, s2, K, out, dt1=0, dt2=0, weight=1)\n"
    "--\n\n"
    "The last row of the accumulated DTW cost matrix of s1 (n, K) against s2 (T, K), squared Euclidean steps,\n"
    "with dt1, dt2 > 0 of the points and their velocities (weight times the central differences of periods dt1, dt2;\n"
    "tpinfer.phase.dtw_prefix_costs_with_velocity),\n"
    "no window: out[j] = the cheapest sum over a warping path of all of s1 and s2[:j + 1] (dtaidistance's\n"
    "warping_paths before its square root, the numbers tpinfer.phase reads off its last row).";

#define DTW_ROWS 6

/* One cell of the recurrence: the step cost plus the cheapest of the three cells before it */
static inline double dtw_cell(double d, double diag, double up, double left) {
    double best = diag < up ? diag : up;
    return d + (left < best ? left : best);
}

/* Rows i0 .. i0 + R - 1 of the accumulated matrix from the row above them (prev, T + 1 values), the last into
 * next. The rows run as a wavefront, row r one column behind row r - 1, so that their dependency chains
 * interleave: cell (r, j) needs (r, j - 1), (r - 1, j) and (r - 1, j - 1), all computed at earlier steps.
 * cur[r] is row r's value of the last step, old[r] the one before. */
static void dtw_rows(const double *d, Py_ssize_t T, int R, const double *prev, double *next) {
    double cur[8 > DTW_ROWS ? 8 : DTW_ROWS], old[8 > DTW_ROWS ? 8 : DTW_ROWS], v[8 > DTW_ROWS ? 8 : DTW_ROWS];
    for (int r = 0; r < R; r++) cur[r] = old[r] = INFINITY;
    next[0] = INFINITY;
    Py_ssize_t step = 0, last = T + R - 1;
    for (; step < last; step++) {
        if (R == DTW_ROWS && step >= DTW_ROWS - 1 && step < T) break; /* every row active: the loop below */
        for (int r = 0; r < R; r++) {
            Py_ssize_t j = step - r;
            v[r] = (j < 0 || j >= T) ? cur[r]
                                     : dtw_cell(d[r * T + j], r ? old[r - 1] : prev[j], r ? cur[r - 1] : prev[j + 1],
                                                cur[r]);
        }
        for (int r = 0; r < R; r++) {
            Py_ssize_t j = step - r;
            if (j < 0 || j >= T) continue;
            old[r] = cur[r];
            cur[r] = v[r];
            if (r == R - 1) next[j + 1] = v[r];
        }
    }
    if (step < last) { /* every row active: the same cells with the loops over the rows unrolled */
        double c[DTW_ROWS], o[DTW_ROWS];
        for (int r = 0; r < DTW_ROWS; r++) { c[r] = cur[r]; o[r] = old[r]; }
        for (; step < T; step++) {
            double w[DTW_ROWS];
            w[0] = dtw_cell(d[step], prev[step], prev[step + 1], c[0]);
            for (int r = 1; r < DTW_ROWS; r++) w[r] = dtw_cell(d[r * T + step - r], o[r - 1], c[r - 1], c[r]);
            for (int r = 0; r < DTW_ROWS; r++) { o[r] = c[r]; c[r] = w[r]; }
            next[step - DTW_ROWS + 2] = w[DTW_ROWS - 1];
        }
        for (int r = 0; r < DTW_ROWS; r++) { cur[r] = c[r]; old[r] = o[r]; }
        for (; step < last; step++) { /* the rows end one after the other */
            for (int r = 0; r < R; r++) {
                Py_ssize_t j = step - r;
                v[r] = (j < 0 || j >= T) ? cur[r]
                                         : dtw_cell(d[r * T + j], r ? old[r - 1] : prev[j],
                                                    r ? cur[r - 1] : prev[j + 1], cur[r]);
            }
            for (int r = 0; r < R; r++) {
                Py_ssize_t j = step - r;
                if (j < 0 || j >= T) continue;
                old[r] = cur[r];
                cur[r] = v[r];
                if (r == R - 1) next[j + 1] = v[r];
            }
        }
    }
}

#if defined(__GNUC__) && !defined(__clang__) && defined(__x86_64__) && defined(__linux__)
#include <immintrin.h>
#define DTW_AVX2 1
#define AVX_ROWS 8

/* dtw_rows for 8 rows at once in two AVX2 vectors (lanes = rows, row r one column behind row r - 1), the step
 * costs computed in the same loop: at step s lane r computes column s - r from the values lane r - 1 had one and two
 * steps before (the lanes shifted by one) and its own; the same operations as step_costs and dtw_cell, so the same
 * numbers. a8: the 8 rows' points component-first (K2 x 8); s2r: the reference component-first, reversed, with 8
 * zeros at either end (K2 x (T + 16)): lane r at step s reads s2r[k][8 + T - 1 - s + r]. prev: the row above (T + 1
 * values). A lane before its row starts stays inf (every cell it reads is inf), after its end it is never read. */
__attribute__((target("avx2"))) static void dtw_rows8_avx2(const double *a8, const double *s2r, int K2, Py_ssize_t T,
                                                           const double *prev, double *next) {
    const __m256d inf = _mm256_set1_pd(INFINITY);
    __m256d c_lo = inf, c_hi = inf, g_hi = inf; /* the last step's values; the diagonal ones: */
    __m256d g_lo = _mm256_set_pd(INFINITY, INFINITY, INFINITY, prev[0]); /* lane 0 starts from the row above */
    Py_ssize_t W = T + 16;
    next[0] = INFINITY;
    for (Py_ssize_t s = 0; s < T + AVX_ROWS - 1; s++) {
        const double *q = s2r + 8 + T - 1 - s;
        __m256d d_lo = _mm256_setzero_pd(), d_hi = _mm256_setzero_pd();
        for (int k = 0; k < K2; k++) {
            __m256d e_lo = _mm256_sub_pd(_mm256_loadu_pd(a8 + 8 * k), _mm256_loadu_pd(q + k * W));
            __m256d e_hi = _mm256_sub_pd(_mm256_loadu_pd(a8 + 8 * k + 4), _mm256_loadu_pd(q + k * W + 4));
            d_lo = _mm256_add_pd(d_lo, _mm256_mul_pd(e_lo, e_lo));
            d_hi = _mm256_add_pd(d_hi, _mm256_mul_pd(e_hi, e_hi));
        }
        __m256d p_lo = _mm256_permute4x64_pd(c_lo, _MM_SHUFFLE(2, 1, 0, 3)); /* (c3, c0, c1, c2) */
        __m256d p_hi = _mm256_permute4x64_pd(c_hi, _MM_SHUFFLE(2, 1, 0, 3)); /* (c7, c4, c5, c6) */
        __m256d u_lo = _mm256_blend_pd(p_lo, _mm256_set1_pd(s < T ? prev[s + 1] : INFINITY), 1);
        __m256d u_hi = _mm256_blend_pd(p_hi, p_lo, 1); /* (c3, c4, c5, c6) */
        __m256d m_lo = _mm256_min_pd(_mm256_min_pd(g_lo, u_lo), c_lo);
        __m256d m_hi = _mm256_min_pd(_mm256_min_pd(g_hi, u_hi), c_hi);
        c_lo = _mm256_add_pd(d_lo, m_lo);
        c_hi = _mm256_add_pd(d_hi, m_hi);
        g_lo = u_lo; /* next step's diagonal is this step's up */
        g_hi = u_hi;
        if (s >= AVX_ROWS - 1) _mm_storeh_pd(next + (s - AVX_ROWS + 2), _mm256_extractf128_pd(c_hi, 1));
    }
}
#endif

/* The step costs of one row: d[j] = sum_k (a_k - s2[j, k])^2, the components summed in order (s2t: s2
 * component-first). Written out for K = 3 and 6 (positions; positions and velocities), so that the sum over
 * the components stays in registers and the steps vectorise. */
#define STEP_COSTS_K(KK)                                                                                       \
    for (Py_ssize_t jj = 0; jj < T; jj++) {                                                                    \
        double acc = 0.0;                                                                                      \
        for (int k = 0; k < KK; k++) {                                                                         \
            double e = a[k] - s2t[k * T + jj];                                                                 \
            acc += e * e;                                                                                      \
        }                                                                                                      \
        d[jj] = acc;                                                                                           \
    }

VECTOR_CLONES static void step_costs(const double *a, const double *s2t, Py_ssize_t T, int K, double *d) {
    if (K == 2) {
        STEP_COSTS_K(2)
    } else if (K == 3) {
        STEP_COSTS_K(3)
    } else if (K == 4) {
        STEP_COSTS_K(4)
    } else if (K == 6) {
        STEP_COSTS_K(6)
    } else {
        STEP_COSTS_K(K)
    }
}

/* points (n, K) and, with dt > 0, their weight-scaled velocities (tpinfer.phase._with_velocity: numpy.gradient's
 * central differences, first-order at the ends, the same operations) side by side: out (n, K2), K2 = K or 2 K */
static void with_velocity(const double *p, Py_ssize_t n, int K, double dt, double weight, double *out) {
    int K2 = dt > 0 ? 2 * K : K;
    for (Py_ssize_t t = 0; t < n; t++) {
        for (int k = 0; k < K; k++) out[t * K2 + k] = p[t * K + k];
        if (dt <= 0) continue;
        for (int k = 0; k < K; k++) {
            double v;
            if (n < 2) v = 0.0;
            else if (t == 0) v = (p[K + k] - p[k]) / dt;
            else if (t == n - 1) v = (p[t * K + k] - p[(t - 1) * K + k]) / dt;
            else v = (p[(t + 1) * K + k] - p[(t - 1) * K + k]) / (2.0 * dt);
            out[t * K2 + K + k] = v * weight;
        }
    }
}

static PyObject *k_dtw_last_row(PyObject *self, PyObject *args) {
    (void)self;
    PyObject *o1, *o2, *oo;
    int K;
    double dt1 = 0.0, dt2 = 0.0, weight = 1.0;
    if (!PyArg_ParseTuple(args, "OOiO|ddd", &o1, &o2, &K, &oo, &dt1, &dt2, &weight)) return NULL;
    if (K < 1 || (dt1 > 0) != (dt2 > 0)) {
        PyErr_SetString(PyExc_ValueError, "em_kernel.dtw_last_row: K must be >= 1 and both periods > 0 or neither");
        return NULL;
    }
    Bufs bs = {.n = 0};
    Py_ssize_t n1, n2;
    double *s1 = take(&bs, o1, -1, &n1, 0, "dtw_last_row", "s1");
    double *s2 = s1 ? take(&bs, o2, -1, &n2, 0, "dtw_last_row", "s2") : NULL;
    if (!s2) {
        release_all(&bs);
        return NULL;
    }
    Py_ssize_t n = n1 / K, T = n2 / K;
    if (n < 1 || T < 1 || n * K != n1 || T * K != n2 || (dt1 > 0 && (n < 2 || T < 2))) {
        release_all(&bs);
        PyErr_SetString(PyExc_ValueError, "em_kernel.dtw_last_row: s1 and s2 must be (n, K) and (T, K) (n, T >= 2 "
                                          "with velocities)");
        return NULL;
    }
    int K2 = dt1 > 0 ? 2 * K : K, avx2 = 0;
#ifdef DTW_AVX2
    avx2 = __builtin_cpu_supports("avx2");
#endif
    double *out = take(&bs, oo, T, NULL, 1, "dtw_last_row", "out");
    Py_ssize_t rows_max = DTW_ROWS > 8 ? DTW_ROWS : 8, prev_len = T + 1 + 8;
    double *work = out ? PyMem_Malloc((rows_max * T + 2 * prev_len + (Py_ssize_t)K2 * (n + 3 * T + 24))
                                      * sizeof(double)) : NULL;
    if (!work) {
        release_all(&bs);
        return out ? PyErr_NoMemory() : NULL;
    }
    Py_BEGIN_ALLOW_THREADS
    double *prev = work, *next = work + prev_len, *d = work + 2 * prev_len, *s2t = d + rows_max * T;
    double *a1 = s2t + (Py_ssize_t)K2 * T, *a2 = a1 + (Py_ssize_t)K2 * n, *s2r = a2 + (Py_ssize_t)K2 * T;
    double *a8 = s2r + (Py_ssize_t)K2 * (T + 16);
    for (Py_ssize_t jj = 0; jj < 2 * prev_len; jj++) work[jj] = INFINITY; /* the padding read past the rows */
    with_velocity(s1, n, K, dt1, weight, a1);
    with_velocity(s2, T, K, dt2, weight, a2);
    for (Py_ssize_t jj = 0; jj < T; jj++) /* s2 component-first, so that the step costs vectorise */
        for (int k = 0; k < K2; k++) s2t[k * T + jj] = a2[jj * K2 + k];
    for (int k = 0; k < K2; k++) /* and reversed, padded (dtw_rows8_avx2) */
        for (Py_ssize_t q = 0; q < T + 16; q++)
            s2r[k * (T + 16) + q] = (q >= 8 && q < T + 8) ? a2[(T + 7 - q) * K2 + k] : 0.0;
    prev[0] = 0.0;
    for (Py_ssize_t jj = 1; jj <= T; jj++) prev[jj] = INFINITY;
    int rows = DTW_ROWS;
#ifdef DTW_AVX2
    if (avx2) rows = AVX_ROWS;
#endif
    for (Py_ssize_t i0 = 0; i0 < n; i0 += rows) {
        int R = n - i0 < rows ? (int)(n - i0) : rows;
#ifdef DTW_AVX2
        if (avx2 && R == AVX_ROWS) {
            for (int r = 0; r < AVX_ROWS; r++)
                for (int k = 0; k < K2; k++) a8[8 * k + r] = a1[(i0 + r) * K2 + k];
            dtw_rows8_avx2(a8, s2r, K2, T, prev, next);
        } else
#endif
        {
            for (int r = 0; r < R; r++) step_costs(a1 + (i0 + r) * K2, s2t, T, K2, d + r * T);
            dtw_rows(d, T, R, prev, next);
        }
        double *tmp = prev;
        prev = next;
        next = tmp;
    }
    memcpy(out, prev + 1, T * sizeof(double));
    Py_END_ALLOW_THREADS
    PyMem_Free(work);
    release_all(&bs);
    Py_RETURN_NONE;
}

/* ---- the DTW alignment's means (tpinfer.tp_em.dtw_align) ---- */

static const char align_doc[] =
    "align(path, observed, D, T, out)\n"
    "--\n\n"
    "tpinfer.tp_em.dtw_align after the warping path: out (T, D) the mean of the points of observed (n, D) that\n"
    "path (a list of (i, j) pairs, j running through 0 .. T - 1 in order) pairs with each reference step j;\n"
    "returns the largest |i (T - 1) / (n - 1) - j|, truncated to an integer.";

static PyObject *k_align(PyObject *self, PyObject *args) {
    (void)self;
    PyObject *opath, *oobs, *oo;
    int D;
    Py_ssize_t T;
    if (!PyArg_ParseTuple(args, "OOinO", &opath, &oobs, &D, &T, &oo)) return NULL;
    PyObject *seq = PySequence_Fast(opath, "path");
    if (!seq) return NULL;
    Bufs bs = {.n = 0};
    Py_ssize_t nobs, L = PySequence_Fast_GET_SIZE(seq);
    double *obs = D >= 1 ? take(&bs, oobs, -1, &nobs, 0, "align", "observed") : NULL;
    double *out = obs ? take(&bs, oo, T * (Py_ssize_t)D, NULL, 1, "align", "out") : NULL;
    if (!out) {
        if (!PyErr_Occurred()) PyErr_SetString(PyExc_ValueError, "em_kernel.align: D must be >= 1");
        goto fail;
    }
    Py_ssize_t n = nobs / D, jprev = -1, count = 0;
    double scale = (double)(T - 1) / (double)(n - 1 > 1 ? n - 1 : 1), shift = 0.0;
    for (Py_ssize_t k = 0; k < L; k++) {
        PyObject *pair = PySequence_Fast_GET_ITEM(seq, k);
        Py_ssize_t i, j;
        if (!PyTuple_Check(pair) || PyTuple_GET_SIZE(pair) != 2) {
            PyErr_SetString(PyExc_ValueError, "em_kernel.align: the path must hold (i, j) pairs");
            goto fail;
        }
        i = PyLong_AsSsize_t(PyTuple_GET_ITEM(pair, 0));
        j = PyLong_AsSsize_t(PyTuple_GET_ITEM(pair, 1));
        if (PyErr_Occurred()) goto fail;
        if (i < 0 || i >= n || j < 0 || j >= T || (j != jprev && j != jprev + 1)) {
            PyErr_SetString(PyExc_ValueError, "em_kernel.align: a path index is out of range or skips a step");
            goto fail;
        }
        double *o = out + j * D;
        const double *x = obs + i * D;
        if (j != jprev) {
            if (jprev >= 0)
                for (int d = 0; d < D; d++) out[jprev * D + d] /= (double)count;
            for (int d = 0; d < D; d++) o[d] = x[d];
            count = 1;
            jprev = j;
        } else {
            for (int d = 0; d < D; d++) o[d] += x[d];
            count++;
        }
        double dev = fabs((double)i * scale - (double)j);
        if (dev > shift) shift = dev;
    }
    if (jprev != T - 1) {
        PyErr_SetString(PyExc_ValueError, "em_kernel.align: the path does not end at the last reference step");
        goto fail;
    }
    for (int d = 0; d < D; d++) out[jprev * D + d] /= (double)count;
    Py_DECREF(seq);
    release_all(&bs);
    return PyLong_FromLong((long)shift);
fail:
    Py_DECREF(seq);
    release_all(&bs);
    return NULL;
}

static const char em_prepare_doc[] =
    "em_prepare(X, Y, w, kappa_floor, c, half_d_log_c)\n"
    "--\n\n"
    "What tpinfer.tp_em.em_match computes before its loop, for X, Y (T, D) and the step weights w (T,): c = max(T w,\n"
    "1e-12) and D/2 log c (out, (T,) each); returns (x0 = w X, y0 = w Y (D floats each), the variance floor\n"
    "kappa_floor * sum_t w_t ||y_t - y0||^2 + tiny, log 1/V of the observation's bounding box).";

static PyObject *k_em_prepare(PyObject *self, PyObject *args) {
    (void)self;
    PyObject *oX, *oY, *ow, *oc, *oh;
    double kfloor;
    if (!PyArg_ParseTuple(args, "OOOdOO", &oX, &oY, &ow, &kfloor, &oc, &oh)) return NULL;
    Bufs bs = {.n = 0};
    Py_ssize_t T, nX;
    const double *w = take(&bs, ow, -1, &T, 0, "em_prepare", "w"), *X = NULL, *Y = NULL;
    double *c = NULL, *hlc = NULL;
    if (!w || !(X = take(&bs, oX, -1, &nX, 0, "em_prepare", "X"))) {
        release_all(&bs);
        return NULL;
    }
    int D = T > 0 ? (int)(nX / T) : 0;
    if (D < 1 || D > 3 || (Py_ssize_t)D * T != nX || !(Y = take(&bs, oY, nX, NULL, 0, "em_prepare", "Y"))
        || !(c = take(&bs, oc, T, NULL, 1, "em_prepare", "c")) || !(hlc = take(&bs, oh, T, NULL, 1, "em_prepare",
                                                                              "half_d_log_c"))) {
        if (!PyErr_Occurred()) PyErr_SetString(PyExc_ValueError, "em_kernel.em_prepare: X and Y must be (T, D), D <= 3");
        release_all(&bs);
        return NULL;
    }
    double x0[3] = {0}, y0[3] = {0}, lo[3], hi[3], spread = 0.0, log_u = 0.0, big = 0.0;
    for (Py_ssize_t t = 0; t < T; t++) {
        c[t] = fmax((double)T * w[t], 1e-12);
        hlc[t] = 0.5 * D * log(c[t]);
        for (int k = 0; k < D; k++) {
            x0[k] += w[t] * X[t * D + k];
            y0[k] += w[t] * Y[t * D + k];
            double v = Y[t * D + k];
            if (t == 0 || v < lo[k]) lo[k] = v;
            if (t == 0 || v > hi[k]) hi[k] = v;
        }
    }
    for (Py_ssize_t t = 0; t < T; t++) {
        double acc = 0.0;
        for (int k = 0; k < D; k++) acc += (Y[t * D + k] - y0[k]) * (Y[t * D + k] - y0[k]);
        spread += w[t] * acc;
    }
    for (int k = 0; k < D; k++) big = fmax(big, hi[k] - lo[k]);
    for (int k = 0; k < D; k++) log_u -= log(fmax(hi[k] - lo[k], 1e-3 * big + DBL_MIN));
    release_all(&bs);
    return Py_BuildValue("NNdd", tuple_of(x0, D), tuple_of(y0, D), kfloor * spread + DBL_MIN, log_u);
}

static PyMethodDef methods[] = {
    {"world", k_world, METH_VARARGS, world_doc},
    {"product", k_product, METH_VARARGS, product_doc},
    {"yaw_costs", k_yaw_costs, METH_VARARGS, yaw_costs_doc},
    {"yaw_search", k_yaw_search, METH_VARARGS, yaw_search_doc},
    {"dtw_last_row", k_dtw_last_row, METH_VARARGS, dtw_doc},
    {"align", k_align, METH_VARARGS, align_doc},
    {"local_step", k_local_step, METH_VARARGS, local_step_doc},
    {"procrustes", k_procrustes, METH_VARARGS, procrustes_doc},
    {"reconcile", k_reconcile, METH_VARARGS, reconcile_doc},
    {"departures", k_departures, METH_VARARGS, departures_doc},
    {"em_prepare", k_em_prepare, METH_VARARGS, em_prepare_doc},
    {"planar", em_planar, METH_VARARGS, planar_doc},
    {NULL, NULL, 0, NULL},
};

static struct PyModuleDef module = {
    PyModuleDef_HEAD_INIT, "tpinfer.em_kernel",
    "The compiled kernels of tpinfer (see em_kernel.c and tpinfer.kernels).", -1, methods,
    NULL, NULL, NULL, NULL,
};

PyMODINIT_FUNC PyInit_em_kernel(void) { return PyModule_Create(&module); }
