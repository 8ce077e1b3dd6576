/* Compiled kernels of the adhesion assessment (edge/assess/adhesion.py, edge/assess/calibration.py).
 *
 * Each kernel computes what its numpy reference computes, element by element in the same order:
 *   ae_assess_moments   StackedAssessor.moments: speed flags, creepage, band-pass (scipy's sosfilt
 *                       recursion), products, settling weights and both moving windows, for the rows
 *                       asked for, state carried in the caller's arrays;
 *   ae_assess_window    StackedMovingMean.__call__ on its own;
 *   ae_assess_measure   Classifier.measure;
 *   ae_assess_classify  Classifier.classify (look-up, floor, class, confidence, quality bits);
 *   ae_assess_lookup    Lookup.__call__, ae_assess_log_slope Lookup.log_slope;
 *   ae_assess_libm      log, exp, pow (numpy's power special cases) and erf on a sample, so the Python
 *                       side can check once that this libm gives numpy's / scipy's bits.
 * Semantics reproduced on purpose: numpy's maximum/minimum propagate NaN (C's fmax/fmin do not);
 * numpy's power takes exponents 0.5, 2 and -1 as sqrt, square and reciprocal; np.interp's search and
 * NaN handling; searchsorted(side='left'); cumsum's first element is the element itself (not 0 + x);
 * the exponential window is scipy's lfilter with b = [alpha, 0] (zero-padded) and a = [1, alpha - 1];
 * erf is the Cephes rational approximation that scipy.special.erf evaluates. */
#include <math.h>
#include <stdint.h>
#include <string.h>

#include "kernels.h"

/* ---------------------------------------------------------------- numpy semantics */

static inline double np_max(double a, double b) { return (a >= b || isnan(a)) ? a : b; }
static inline double np_min(double a, double b) { return (a <= b || isnan(a)) ? a : b; }
static inline double np_fmax(double a, double b) { return (a >= b || isnan(b)) ? a : b; }

/* numpy's float power with a scalar exponent */
static inline double np_pow(double x, double e) {
    if (e == 0.5) return sqrt(x);
    if (e == 2.0) return x * x;
    if (e == -1.0) return 1.0 / x;
    return pow(x, e);
}

static inline double np_sign(double x) {
    if (isnan(x)) return x;
    return x > 0.0 ? 1.0 : (x < 0.0 ? -1.0 : 0.0);
}

/* ---------------------------------------------------------------- erf (Cephes, as scipy.special) */

static const double ERF_P[] = {2.46196981473530512524E-10, 5.64189564831068821977E-1, 7.46321056442269912687E0,
                               4.86371970985681366614E1,   1.96520832956077098242E2,  5.26445194995477358631E2,
                               9.34528527171957607540E2,   1.02755188689515710272E3,  5.57535335369399327526E2};
static const double ERF_Q[] = {1.32281951154744992508E1, 8.67072140885989742329E1, 3.54937778887819891062E2,
                               9.75708501743205489753E2, 1.82390916687909736289E3, 2.24633760818710981792E3,
                               1.65666309194161350182E3, 5.57535340817727675546E2};
static const double ERF_R[] = {5.64189583547755073984E-1, 1.27536670759978104416E0, 5.01905042251180477414E0,
                               6.16021097993053585195E0,  7.40974269950448939160E0, 2.97886665372100240670E0};
static const double ERF_S[] = {2.26052863220117276590E0, 9.39603524938001434673E0, 1.20489539808096656605E1,
                               1.70814450747565897222E1, 9.60896809063285878198E0, 3.36907645100081516050E0};
static const double ERF_T[] = {9.60497373987051638749E0, 9.00260197203842689217E1, 2.23200534594684319226E3,
                               7.00332514112805075473E3, 5.55923013010394962768E4};
static const double ERF_U[] = {3.35617141647503099647E1, 5.21357949780152679795E2, 4.59432382970980127987E3,
                               2.26290000613890934246E4, 4.92673942608635921086E4};
#define ERF_MAXLOG 7.09782712893383996843E2

/* c[0] x^N + ... + c[N] */
static double poly(double x, const double *c, int N) {
    double s = c[0];
    for (int i = 1; i <= N; i++) s = s * x + c[i];
    return s;
}

/* x^N + c[0] x^(N-1) + ... + c[N-1] */
static double poly1(double x, const double *c, int N) {
    double s = x + c[0];
    for (int i = 1; i < N; i++) s = s * x + c[i];
    return s;
}

static double cephes_erf(double x);

static double cephes_erfc(double a) {
    if (isnan(a)) return NAN;
    double x = a < 0.0 ? -a : a;
    if (x < 1.0) return 1.0 - cephes_erf(a);
    double z = -a * a;
    if (z < -ERF_MAXLOG) return a < 0 ? 2.0 : 0.0;
    z = exp(z);
    double p, q;
    if (x < 8.0) {
        p = poly(x, ERF_P, 8);
        q = poly1(x, ERF_Q, 8);
    } else {
        p = poly(x, ERF_R, 5);
        q = poly1(x, ERF_S, 6);
    }
    double y = (z * p) / q;
    if (a < 0) y = 2.0 - y;
    if (y != 0.0) return y;
    return a < 0 ? 2.0 : 0.0;
}

static double cephes_erf(double x) {
    if (isnan(x)) return NAN;
    if (x < 0.0) return -cephes_erf(-x);
    if (fabs(x) > 1.0) return 1.0 - cephes_erfc(x);
    double z = x * x;
    return x * poly(z, ERF_T, 4) / poly1(z, ERF_U, 5);
}

int ae_assess_libm(int64_t n, const double *x, double e, double *out_log, double *out_exp, double *out_pow,
                   double *out_erf) {
    for (int64_t i = 0; i < n; i++) {
        out_log[i] = log(x[i]);
        out_exp[i] = exp(x[i]);
        out_pow[i] = np_pow(x[i], e);
        out_erf[i] = cephes_erf(x[i]);
    }
    return 0;
}

/* ---------------------------------------------------------------- look-up (calibration.py) */

/* one calibrated table in log units: p points lm (log measure), lu (log mu), slopes (p - 1) */
typedef struct {
    int64_t p;
    double m0;
    const double *lm, *lu, *slopes;
} table_t;

/* np.interp(x, lm, lu) for one x (lm strictly increasing, p >= 2) */
static double interp1(const table_t *t, double x) {
    const double *xp = t->lm, *fp = t->lu;
    int64_t p = t->p;
    if (isnan(x)) return x;
    if (x > xp[p - 1]) return fp[p - 1];
    if (x < xp[0]) return fp[0];
    int64_t lo = 0, hi = p - 1; /* xp[lo] <= x, and x < xp[hi] or x == xp[p - 1] */
    if (x == xp[p - 1]) return fp[p - 1];
    while (hi - lo > 1) {
        int64_t mid = lo + (hi - lo) / 2;
        if (xp[mid] <= x)
            lo = mid;
        else
            hi = mid;
    }
    int64_t j = lo;
    if (xp[j] == x) return fp[j];
    double slope = t->slopes[j];
    double r = slope * (x - xp[j]) + fp[j];
    if (isnan(r)) {
        r = slope * (x - xp[j + 1]) + fp[j + 1];
        if (isnan(r) && fp[j] == fp[j + 1]) r = fp[j];
    }
    return r;
}

/* Lookup.__call__ for one measure */
static double lookup1(const table_t *t, double x) {
    if (!isfinite(x)) return NAN;
    return exp(interp1(t, log(np_max(x, t->m0))));
}

/* Lookup.log_slope for one measure; lx_fb = log(exp(lm[0]) * 0.5), the log of its stand-in value */
static double log_slope1(const table_t *t, double x, double lx_fb) {
    double lx = (isfinite(x) && x > 0) ? log(x) : lx_fb;
    /* searchsorted(lm, lx, 'left'): how many lm are < lx (NaN sorts last) */
    int64_t lo = 0, hi = t->p;
    if (isnan(lx)) {
        lo = t->p;
    } else {
        while (lo < hi) {
            int64_t mid = lo + (hi - lo) / 2;
            if (t->lm[mid] < lx)
                lo = mid + 1;
            else
                hi = mid;
        }
    }
    int64_t idx = lo - 1;
    if (idx < 0) idx = 0;
    if (idx > t->p - 2) idx = t->p - 2;
    int inside = (lx >= t->lm[0]) && (lx <= t->lm[t->p - 1]);
    return inside ? t->slopes[idx] : 0.0;
}

int ae_assess_lookup(int64_t n, const double *x, int64_t p, double m0, const double *lm, const double *lu,
                     const double *slopes, double *out) {
    table_t t = {p, m0, lm, lu, slopes};
    if (p < 2) return 1;
    for (int64_t i = 0; i < n; i++) out[i] = lookup1(&t, x[i]);
    return 0;
}

int ae_assess_log_slope(int64_t n, const double *x, int64_t p, const double *lm, const double *slopes,
                        double lx_fb, double *out) {
    table_t t = {p, 0.0, lm, NULL, slopes};
    if (p < 2) return 1;
    for (int64_t i = 0; i < n; i++) out[i] = log_slope1(&t, x[i], lx_fb);
    return 0;
}

/* ---------------------------------------------------------------- moving windows */

/* One row's state of one StackedMovingMean: tail (L-1, W, C+1) at row offset, count, zi (C), zw. */
typedef struct {
    int64_t kind; /* 0 boxcar, 1 ewm */
    int64_t L;
    double alpha, am1; /* ewm: b = [alpha, 0], a = [1, am1] */
    double *tail;      /* the row's first element; rows of the tail are tstride apart */
    int64_t tstride;
    double *count, *zi, *zw;
} window_t;

/* One row of a window over n ticks: x[k * xs + c] (C columns), weight wt[k * ws]; means to
 * out[k * os + c], counts to cnt[k * cs] (cnt may be NULL). */
static void window_row(const window_t *s, int64_t C, int64_t n, const double *x, int64_t xs, const double *wt,
                       int64_t ws, double *out, int64_t os, double *cnt, int64_t cs) {
    double c0 = *s->count, cum = 0.0;
    for (int64_t k = 0; k < n; k++) {
        cum = k == 0 ? wt[0] : cum + wt[k * ws];
        if (cnt) cnt[k * cs] = c0 + cum;
    }
    if (n) *s->count = c0 + cum;
    if (s->kind == 1) {
        const double b0 = s->alpha, b1 = 0.0, a1 = s->am1;
        for (int64_t k = 0; k < n; k++) {
            double w = wt[k * ws];
            double yw = *s->zw + b0 * w;
            *s->zw = w * b1 - yw * a1;
            for (int64_t c = 0; c < C; c++) {
                double xv = x[k * xs + c] * w;
                double y = s->zi[c] + b0 * xv;
                s->zi[c] = xv * b1 - y * a1;
                out[k * os + c] = yw > 0 ? y / yw : NAN;
            }
        }
        return;
    }
    /* boxcar: the sums of the window ending at tick k are c[L-1+k+1] - c[k] of the cumulative sum c of
     * [tail; new rows] (c[0] = 0, c[1] = buf[0]): a leading and a trailing running sum, each added in
     * cumsum's order, so each has the bits of numpy's cumsum at its index */
    const int64_t L = s->L, C1 = C + 1, m = L - 1;
    double lead[64], trail[64];
    if (C1 > 64) return;
    int64_t il = 0, it = 0; /* indices into c of lead and trail */
    for (int64_t i = 0; i < m; i++, il++) {
        const double *b = s->tail + i * s->tstride;
        for (int64_t c = 0; c < C1; c++) lead[c] = il == 0 ? b[c] : lead[c] + b[c];
    }
    for (int64_t c = 0; c < C1; c++) trail[c] = 0.0;
    for (int64_t k = 0; k < n; k++) {
        double w = wt[k * ws];
        for (int64_t c = 0; c < C; c++) {
            double v = x[k * xs + c] * w;
            lead[c] = il == 0 ? v : lead[c] + v;
        }
        lead[C] = il == 0 ? w : lead[C] + w;
        il++;
        double sw = lead[C] - trail[C];
        for (int64_t c = 0; c < C; c++) out[k * os + c] = sw > 0 ? (lead[c] - trail[c]) / sw : NAN;
        /* trailing sum to index k + 1: add buf[k] */
        if (k < m) {
            const double *b = s->tail + k * s->tstride;
            for (int64_t c = 0; c < C1; c++) trail[c] = it == 0 ? b[c] : trail[c] + b[c];
        } else {
            int64_t j = k - m;
            double wj = wt[j * ws];
            for (int64_t c = 0; c < C; c++) {
                double v = x[j * xs + c] * wj;
                trail[c] = it == 0 ? v : trail[c] + v;
            }
            trail[C] = it == 0 ? wj : trail[C] + wj;
        }
        it++;
    }
    /* the new tail: the last L-1 rows of [tail; new rows] (reading ahead of writing: in place) */
    for (int64_t i = 0; i < m; i++) {
        double *dst = s->tail + i * s->tstride;
        int64_t src = n + i;
        if (src < m) {
            memcpy(dst, s->tail + src * s->tstride, (size_t)C1 * sizeof(double));
        } else {
            int64_t j = src - m;
            double wj = wt[j * ws];
            for (int64_t c = 0; c < C; c++) dst[c] = x[j * xs + c] * wj;
            dst[C] = wj;
        }
    }
}

/* rows: w indices into 0..W-1 (negative counts from the end), distinct; normalised into out */
static int check_rows(int64_t w, int64_t W, const int64_t *rows, int64_t *out) {
    for (int64_t j = 0; j < w; j++) {
        int64_t r = rows[j] < 0 ? rows[j] + W : rows[j];
        if (r < 0 || r >= W) return 2;
        for (int64_t i = 0; i < j; i++)
            if (out[i] == r) return 3;
        out[j] = r;
    }
    return 0;
}

static void window_of_row(window_t *s, int64_t kind, int64_t L, double alpha, double am1, double *tail,
                          double *count, double *zi, double *zw, int64_t W, int64_t C, int64_t r) {
    s->kind = kind;
    s->L = L;
    s->alpha = alpha;
    s->am1 = am1;
    s->tstride = W * (C + 1);
    s->tail = tail + r * (C + 1);
    s->count = count + r;
    s->zi = zi + r * C;
    s->zw = zw + r;
}

/* StackedMovingMean.__call__: x (n, w, C), wt (n, w); means (n, w, C), counts (n, w);
 * ipar = [kind (0 boxcar, 1 ewm), L]; dpar = [alpha, alpha - 1]; rowbuf (w,) int64 scratch. */
int ae_assess_window(int64_t w, int64_t n, int64_t W, int64_t C, const int64_t *rows, int64_t *rowbuf,
                     const int64_t *ipar, const double *dpar, double *tail, double *count, double *zi, double *zw,
                     const double *x, const double *wt, double *out, double *cnt) {
    if (C + 1 > 64 || ipar[1] < 1) return 1;
    int rc = check_rows(w, W, rows, rowbuf);
    if (rc) return rc;
    for (int64_t j = 0; j < w; j++) {
        window_t s;
        window_of_row(&s, ipar[0], ipar[1], dpar[0], dpar[1], tail, count, zi, zw, W, C, rowbuf[j]);
        window_row(&s, C, n, x + j * C, w * C, wt + j, w, out + j * C, w * C, cnt + j, w);
    }
    return 0;
}

/* ---------------------------------------------------------------- StackedAssessor.moments */

#define NCOL 7

/* The caller's arrays behind a kernel's table of pointers (int64 entries: one argument instead of many,
 * as each ctypes argument costs as much as the arithmetic of a tick-sized block). */
#define AT(T, tab, i) ((T *)(intptr_t)(tab)[i])

/* state (pointers): [0] ipar int64, [1] dpar, [2] sos (S, 6), [3] zi (S, 2, W, 4), [4] seen (W,) int64,
 *   [5..8] the slow window's tail (L-1, W, NCOL+1), count (W,), zi (1, W, NCOL), zw (1, W),
 *   [9..12] the fast window's (0 without one);
 * ipar: [nsec, settle_len, paper (0/1), NO_SPEED, LOW_SPEED, WARMUP, kind0, L0, kind1 (-1: no fast
 *        window), L1, W, ncol_out]
 * dpar: [speed_fallback, min_speed, window_len (WARMUP below it), alpha0, alpha0 - 1, alpha1, alpha1 - 1]
 * inputs F, M, vy, psi, ya (w, n), speed (n,); rows (w,) into 0..W-1;
 * out: Fb (w, n), Mb (w, n), counts (w, n), mm (w, n, ncol_out), vel (n,), then scratch n (NCOL + 1);
 * iout: q (w, n), then scratch (w,). */
int ae_assess_moments(int64_t w, int64_t n, const int64_t *rows, const int64_t *state, const double *F,
                      const double *M, const double *vy, const double *psi, const double *ya, const double *speed,
                      double *out, int64_t *iout) {
    const int64_t *ipar = AT(const int64_t, state, 0);
    const double *dpar = AT(const double, state, 1), *sos = AT(const double, state, 2);
    double *zi = AT(double, state, 3);
    int64_t *seen = AT(int64_t, state, 4);
    double *tail0 = AT(double, state, 5), *count0 = AT(double, state, 6), *zi0 = AT(double, state, 7);
    double *zw0 = AT(double, state, 8), *tail1 = AT(double, state, 9), *count1 = AT(double, state, 10);
    double *zi1 = AT(double, state, 11), *zw1 = AT(double, state, 12);
    const int64_t W = ipar[10], ncol_out = ipar[11];
    double *Fb = out, *Mb = out + w * n, *counts = out + 2 * w * n, *mm = out + 3 * w * n;
    double *vel = mm + w * n * ncol_out, *prods = vel + n;
    int64_t *q = iout, *rowbuf = iout + w * n;
    const int64_t S = ipar[0], settle = ipar[1], paper = ipar[2];
    const int64_t Q_NO_SPEED = ipar[3], Q_LOW_SPEED = ipar[4], Q_WARMUP = ipar[5];
    const int64_t kind1 = ipar[8];
    const double fallback = dpar[0], min_speed = dpar[1], window_len = dpar[2];
    if (ipar[7] < 1 || (kind1 >= 0 && ipar[9] < 1)) return 1;
    if (ncol_out != (kind1 >= 0 ? 2 * NCOL : NCOL)) return 1;
    int rc = check_rows(w, W, rows, rowbuf);
    if (rc) return rc;
    for (int64_t k = 0; k < n; k++) vel[k] = isfinite(speed[k]) ? speed[k] : fallback;
    const int64_t P = NCOL + 1; /* prods row: 7 products, then the weight */
    for (int64_t j = 0; j < w; j++) {
        const int64_t r = rowbuf[j];
        const double *Fr = F + j * n, *Mr = M + j * n, *vyr = vy + j * n, *psr = psi + j * n, *yar = ya + j * n;
        for (int64_t k = 0; k < n; k++) {
            double raw[4];
            raw[0] = Fr[k];
            raw[1] = Mr[k];
            raw[2] = vyr[k] / np_max(vel[k], 1.0) - psr[k];
            raw[3] = yar[k];
            /* scipy's _sosfilt: direct form II transposed, section after section */
            for (int64_t c = 0; c < 4; c++) {
                double xv = raw[c];
                for (int64_t s = 0; s < S; s++) {
                    const double *b = sos + s * 6;
                    double *z0 = zi + ((s * 2 + 0) * W + r) * 4 + c;
                    double *z1 = zi + ((s * 2 + 1) * W + r) * 4 + c;
                    double y = b[0] * xv + *z0;
                    *z0 = b[1] * xv - b[4] * y + *z1;
                    *z1 = b[2] * xv - b[5] * y;
                    xv = y;
                }
                raw[c] = xv;
            }
            const double fb = raw[0], mb = raw[1], xib = raw[2], yv = yar[k];
            Fb[j * n + k] = fb;
            Mb[j * n + k] = mb;
            double *p = prods + k * P;
            p[0] = fb * fb;
            p[1] = paper ? Mr[k] * Mr[k] : mb * mb;
            double fx = fb * xib, x2 = xib * xib;
            p[2] = fx;
            p[3] = x2;
            p[4] = yv * yv;
            p[5] = fx * x2;
            p[6] = x2 * x2;
            p[7] = (seen[r] + k >= settle) ? 1.0 : 0.0;
        }
        seen[r] += n;
        window_t s0;
        window_of_row(&s0, ipar[6], ipar[7], dpar[3], dpar[4], tail0, count0, zi0, zw0, W, NCOL, r);
        window_row(&s0, NCOL, n, prods, P, prods + NCOL, P, mm + j * n * ncol_out, ncol_out, counts + j * n, 1);
        if (kind1 >= 0) {
            window_t s1;
            window_of_row(&s1, kind1, ipar[9], dpar[5], dpar[6], tail1, count1, zi1, zw1, W, NCOL, r);
            window_row(&s1, NCOL, n, prods, P, prods + NCOL, P, mm + j * n * ncol_out + NCOL, ncol_out, NULL, 0);
        }
        for (int64_t k = 0; k < n; k++) {
            int64_t qv = 0;
            if (!isfinite(speed[k])) qv |= Q_NO_SPEED;
            if (vel[k] < min_speed) qv |= Q_LOW_SPEED;
            if (counts[j * n + k] < window_len) qv |= Q_WARMUP;
            q[j * n + k] = qv;
        }
    }
    return 0;
}

/* ---------------------------------------------------------------- Classifier.measure */

/* Classifier._slope of one row of moments */
static void slope1(const double *m, double n_eff, double beta, double *measure, double *spread) {
    double k2 = -m[2] / m[3];
    double r2 = (m[2] * m[2]) / (m[0] * m[3]);
    double lo = np_min(np_max(1.0 - r2, 1e-6), 1.0), hi = np_min(np_max(r2, 1e-6), 1.0);
    *spread = sqrt(lo / (hi * n_eff));
    if (beta <= 0.0) {
        *measure = k2;
        return;
    }
    double k4 = -m[5] / m[6];
    k4 = np_max(k4, 1e-3 * fabs(k2));
    *measure = np_sign(k2) * np_pow(fabs(k2), 1.0 - beta) * np_pow(k4, beta);
}

/* mm (K, ncol) with ncol NCOL or 2 NCOL; ipar = [paper, has dry baseline];
 * dpar = [n_eff, n_eff_fast, saturation_weight, dry_baseline] */
int ae_assess_measure(int64_t K, int64_t ncol, const double *mm, const int64_t *ipar, const double *dpar,
                      double *measure, double *spread) {
    const int64_t paper = ipar[0], dry = ipar[1];
    const double n_eff = dpar[0], n_eff_fast = dpar[1], beta = dpar[2], base = dpar[3];
    if (ncol != NCOL && ncol != 2 * NCOL) return 1;
    const double paper_spread = 1.0 / sqrt(n_eff);
    for (int64_t i = 0; i < K; i++) {
        const double *m = mm + i * ncol;
        double ms, sp;
        if (paper) {
            ms = sqrt(m[1]) / sqrt(m[4]);
            sp = paper_spread;
        } else {
            slope1(m, n_eff, beta, &ms, &sp);
            if (ncol == 2 * NCOL) {
                double fm, fsp;
                slope1(m + NCOL, n_eff_fast, beta, &fm, &fsp);
                if (isfinite(fm) && !(fm >= ms)) {
                    ms = fm;
                    sp = fsp;
                }
            }
        }
        if (!isfinite(ms)) ms = NAN;
        if (!paper && dry) ms = ms / base;
        measure[i] = ms;
        spread[i] = isfinite(sp) ? sp : 1.0;
    }
    return 0;
}

/* ---------------------------------------------------------------- Classifier.classify */

/* tables (pointers): [0] ipar int64, [1] dpar, [2..4] lm, lu, slopes (Lookup._log_table), [5..7] the
 * upper table's (0 without one);
 * ipar: [has_lookup, has_upper, floor on (0/1), p, p_upper, UNCALIBRATED, LOW_EXCITATION, LOW_SPEED]
 * dpar: [low, very_low, log(low), log(very_low), floor, unsaturated_mu, window_len, m0, m0_upper, lx_fb]
 * crms may be NULL (floor off). out: mu (K,), then conf (K,); q_out (K,); cls (uint8: 0 dry, 1 low,
 * 2 very low, 3 unknown). */
int ae_assess_classify(int64_t K, const double *measure, const double *spread, const double *count,
                       const int64_t *quality, const double *crms, const int64_t *tables, double *out,
                       int64_t *q_out, uint8_t *cls) {
    const int64_t *ipar = AT(const int64_t, tables, 0);
    const double *dpar = AT(const double, tables, 1);
    const double *lm = AT(const double, tables, 2), *lu = AT(const double, tables, 3);
    const double *slopes = AT(const double, tables, 4), *lm_u = AT(const double, tables, 5);
    const double *lu_u = AT(const double, tables, 6), *slopes_u = AT(const double, tables, 7);
    double *mu_out = out, *conf_out = out + K;
    const int64_t has_lookup = ipar[0], has_upper = ipar[1], floor_on = ipar[2];
    const int64_t Q_UNCAL = ipar[5], Q_LOW_EXC = ipar[6], Q_LOW_SPEED = ipar[7];
    const double low = dpar[0], very_low = dpar[1], log_low = dpar[2], log_vlow = dpar[3];
    const double floor_rms = dpar[4], unsat_mu = dpar[5], window_len = dpar[6], lx_fb = dpar[9];
    table_t t = {ipar[3], dpar[7], lm, lu, slopes};
    table_t tu = {ipar[4], dpar[8], lm_u, lu_u, slopes_u};
    if (has_lookup && t.p < 2) return 1;
    if (has_upper && tu.p < 2) return 1;
    if (floor_on && crms == NULL) return 1;
    const double sqrt2 = sqrt(2.0);
    for (int64_t i = 0; i < K; i++) {
        int64_t qv = quality[i];
        const double x = measure[i];
        double mu, mu_table = NAN;
        if (!has_lookup) {
            mu = NAN;
            qv |= Q_UNCAL;
        } else {
            mu = lookup1(&t, x);
            mu_table = mu;
            if (floor_on && (crms[i] < floor_rms) && (mu < low)) {
                mu = unsat_mu;
                qv |= Q_LOW_EXC;
            }
        }
        const int weak = (qv & Q_LOW_EXC) != 0;
        if (qv & Q_LOW_SPEED) mu = NAN;
        const int ok = isfinite(mu);
        cls[i] = !ok ? 3 : (mu < very_low ? 2 : (mu < low ? 1 : 0));
        double conf = 0.0;
        if (has_lookup) {
            double s_mu = fabs(log_slope1(&t, x, lx_fb)) * spread[i] + 1e-3;
            if (has_upper) {
                double um = np_fmax(lookup1(&tu, x), mu_table);
                double gap = log(um / mu_table);
                double g = isfinite(gap) ? 0.5 * gap : 0.0;
                s_mu = sqrt(s_mu * s_mu + g * g);
            }
            double lmu = log(ok ? mu : 1.0);
            double d = np_min(fabs(lmu - log_low), fabs(lmu - log_vlow));
            conf = ok ? 0.5 * (1.0 + cephes_erf(d / (s_mu * sqrt2))) : 0.0;
            if (count[i] < window_len) conf = conf * count[i] / window_len;
            if (weak) conf = np_min(conf, 0.5);
        }
        mu_out[i] = mu;
        conf_out[i] = conf;
        q_out[i] = qv;
    }
    return 0;
}
