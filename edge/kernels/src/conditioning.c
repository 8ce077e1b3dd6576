/* Signal conditioning of the stacked estimator path (edge/estimate/conditioning.py, Conditioner):
 *
 *   ae_conditioning_axes       vehicle_axes_stacked: rotation of each box's axes, two-box pair fusion,
 *                              the complementary yaw-rate blends (stateful SOS), non-finite -> 0;
 *   ae_conditioning_filter     filter: the bank of W-filters (SOS, carried state, priming);
 *   ae_conditioning_wheelsets  wheelsets: lever-arm corrections into the estimator's z, u, vy_w, yaw_acc_w;
 *   ae_conditioning_stacked    the three in one call, through caller-owned scratch.
 *
 * Every state (filter sections, blend sections, "unprimed" flags) lives in the Conditioner's numpy
 * arrays and is read and written in place, so the numpy reference and these kernels can alternate.
 * The SOS recursion is scipy's _sosfilt (the reference calls that kernel) with the same operation
 * order, so it gives the same bits; the rotations are the numpy reference's 3x3 products, summed in
 * the order (with or without fused multiply-adds) that the local BLAS is found to use, so they give
 * its bits too where it uses one of those two orders (else they agree to ~1e-16 relative). */
#include <math.h>
#include <stdint.h>

#include "kernels.h"

/* node kinds of the axes plan (Conditioner._kernel_plan) */
enum { AE_PLAIN = 0, AE_YAW_ARM = 1, AE_PAIR = 2, AE_PAIR_BLEND = 3 };
#define AE_PLAN_I 4  /* int64 per node: kind, row, partner row, blend index */
#define AE_PLAN_D 19 /* float64 per node: R (3x3, row-major), partner R, lever arm y or pair span */

/* One sample through ns second-order sections, state z (ns, 2): scipy's _sosfilt_float, per sample. */
static inline double sos_step(const double *sos, int64_t ns, double *z, double x) {
    for (int64_t s = 0; s < ns; s++) {
        const double *c = sos + 6 * s;
        double *zs = z + 2 * s;
        double y = c[0] * x + zs[0];
        zs[0] = c[1] * x - c[4] * y + zs[1];
        zs[1] = c[2] * x - c[5] * y;
        x = y;
    }
    return x;
}

static inline double finite_or_zero(double v) { return isfinite(v) ? v : 0.0; }

/* Component i of R v for a row-major 3x3 R, summed as this machine's BLAS sums numpy's product, each
 * from an accumulator that starts at +0.0 as the BLAS loops start theirs (which decides the sign of a
 * zero result):
 * order 0: rounded products in index order, ((0 + v0 R0) + v1 R1) + v2 R2 (no fused multiply-add);
 * order 1: fma(v2, R2, fma(v1, R1, fma(v0, R0, 0))) (OpenBLAS's FMA matrix-product kernels);
 * order 2: fma(v2, R2, fma(v0, R0, fma(v1, R1, 0))) (its FMA matrix-vector kernel: 1-sample blocks).
 * Conditioner picks the order that gives its numpy's bits (rotation_summation(), probing with
 * ae_conditioning_rotate). */
static inline double rot(const double *R, int i, const double *v, int order) {
    const double *q = R + 3 * i;
    if (order == 1) return fma(v[2], q[2], fma(v[1], q[1], fma(v[0], q[0], 0.0)));
    if (order == 2) return fma(v[2], q[2], fma(v[0], q[0], fma(v[1], q[1], 0.0)));
    double acc = 0.0;
    acc += v[0] * q[0];
    acc += v[1] * q[1];
    acc += v[2] * q[2];
    return acc;
}

/* out (n, 3) = v (n, 3) R^T, each component as rot() sums it in `order`: the probe. */
int ae_conditioning_rotate(int64_t n, const double *v, const double *R, int64_t order, double *out) {
    if (order < 0 || order > 2) return 1;
    for (int64_t i = 0; i < n; i++)
        for (int c = 0; c < 3; c++) out[3 * i + c] = rot(R, c, v + 3 * i, (int)order);
    return 0;
}

/* Raw [a_y, r] per node in vehicle axes, raw (n, 2 nnodes).
 * x: stacked box samples, sample i of row k at x[k sk + i sn + 0..5] (a_x a_y a_z g_x g_y g_z);
 * fma_sum: the rotations' summation order (rot());
 * plan (nnodes, 4) int64, par (nnodes, 19) float64 as above;
 * bsec[4]: sections of the yaw-arm blend's low and high branch, then of the pair blend's;
 * bsos: those sections' coefficients (sum bsec, 6) in that order; bunit: their unit-input steady
 * states (sum bsec, 2) in the same order; bstate (nblend, bstride) with the low
 * branch's state first, then the high branch's; bunprimed (nblend,): 1 = prime from this call's first
 * sample. */
int ae_conditioning_axes(int64_t n, int64_t nnodes, const double *x, int64_t sk, int64_t sn, int64_t fma_sum,
                         const int64_t *plan, const double *par, const int64_t *bsec, const double *bsos,
                         const double *bunit, double *bstate, int64_t bstride, uint8_t *bunprimed,
                         double *raw) {
    const int64_t ncol = 2 * nnodes;
    const int fused = (int)fma_sum;
    if (fma_sum < 0 || fma_sum > 2) return 1;
    for (int64_t j = 0; j < nnodes; j++) {
        const int64_t *p = plan + AE_PLAN_I * j;
        const int64_t kind = p[0];
        const double *xr = x + p[1] * sk;
        const double *xq = x + p[2] * sk;
        const double *R = par + AE_PLAN_D * j;
        const double *Rq = R + 9;
        const double arm = R[18];
        double *ay_out = raw + 2 * j;
        double *r_out = raw + 2 * j + 1;
        if (kind == AE_PLAIN) {
            for (int64_t i = 0; i < n; i++) {
                const double *v = xr + i * sn;
                ay_out[i * ncol] = finite_or_zero(rot(R, 1, v, fused));
                r_out[i * ncol] = finite_or_zero(rot(R, 2, v + 3, fused));
            }
            continue;
        }
        if (kind == AE_PAIR) {
            for (int64_t i = 0; i < n; i++) {
                const double *v = xr + i * sn, *w = xq + i * sn;
                ay_out[i * ncol] = finite_or_zero(0.5 * (rot(R, 1, v, fused) + rot(Rq, 1, w, fused)));
                r_out[i * ncol] = finite_or_zero(0.5 * (rot(R, 2, v + 3, fused) + rot(Rq, 2, w + 3, fused)));
            }
            continue;
        }
        if (kind != AE_YAW_ARM && kind != AE_PAIR_BLEND) return 1;
        if (n == 0) continue;
        /* the blend: L(s) on the gyro rate, H(s)/s on the yaw acceleration */
        const int pairset = kind == AE_PAIR_BLEND;
        const int64_t nl = bsec[2 * pairset], nh = bsec[2 * pairset + 1];
        const double *sl = bsos + 6 * (pairset ? bsec[0] + bsec[1] : 0);
        const double *sh = sl + 6 * nl;
        const double *ul = bunit + 2 * (pairset ? bsec[0] + bsec[1] : 0);
        const double *uh = ul + 2 * nl;
        const int64_t b = p[3];
        double *zl = bstate + b * bstride;
        double *zh = zl + 2 * nl;
        double ay = 0.0, rate = 0.0, yaw_acc = 0.0;
        for (int64_t i = 0; i < n; i++) {
            const double *v = xr + i * sn;
            if (kind == AE_YAW_ARM) {
                ay = rot(R, 1, v, fused);
                rate = finite_or_zero(rot(R, 2, v + 3, fused));
                const double ax = rot(R, 0, v, fused);
                yaw_acc = isfinite(ax) ? -ax / arm : 0.0;
            } else {
                const double *w = xq + i * sn;
                ay = 0.5 * (rot(R, 1, v, fused) + rot(Rq, 1, w, fused));
                rate = finite_or_zero(0.5 * (rot(R, 2, v + 3, fused) + rot(Rq, 2, w + 3, fused)));
                yaw_acc = finite_or_zero(-(rot(R, 0, v, fused) - rot(Rq, 0, w, fused)) / arm);
            }
            if (i == 0 && bunprimed[b]) { /* steady state for the first sample (H(s)/s: no DC gain) */
                for (int64_t s = 0; s < 2 * nl; s++) zl[s] = ul[s] * rate;
                for (int64_t s = 0; s < 2 * nh; s++) zh[s] = uh[s] * 0.0; /* the reference's signed zeros */
                bunprimed[b] = 0;
            }
            const double r_low = sos_step(sl, nl, zl, rate);
            const double r_high = sos_step(sh, nh, zh, yaw_acc);
            ay_out[i * ncol] = finite_or_zero(ay);
            r_out[i * ncol] = finite_or_zero(r_low + r_high);
        }
    }
    return 0;
}

/* The W-filter bank over raw (n, ncol): out (nk, ncol, n), kind k's rows in its own (ncol, n) block.
 * soff (nk + 1): section offsets of the kinds in sos (soff[nk], 6) and zunit (soff[nk], 2);
 * zi: kind k's state (ncol, S_k, 2) at offset 2 ncol soff[k]; unprimed (ncol,): columns whose state is
 * set from this call's first sample (then every flag is cleared), as Conditioner.filter does. */
int ae_conditioning_filter(int64_t n, int64_t ncol, const double *raw, int64_t nk, const int64_t *soff,
                           const double *sos, const double *zunit, double *zi, uint8_t *unprimed,
                           double *out) {
    if (n > 0) {
        for (int64_t c = 0; c < ncol; c++) {
            if (!unprimed[c]) continue;
            for (int64_t k = 0; k < nk; k++) {
                const int64_t ns = soff[k + 1] - soff[k];
                double *z = zi + 2 * ncol * soff[k] + 2 * ns * c;
                const double *u = zunit + 2 * soff[k];
                for (int64_t s = 0; s < 2 * ns; s++) z[s] = u[s] * raw[c];
            }
        }
        for (int64_t c = 0; c < ncol; c++) unprimed[c] = 0;
    }
    /* sample by sample across the columns: each column's recursion is a chain of dependent
     * operations, and the columns' chains are independent, so interleaving them lets the CPU overlap
     * them (the arithmetic of each column is unchanged) */
    for (int64_t k = 0; k < nk; k++) {
        const int64_t ns = soff[k + 1] - soff[k];
        const double *sk = sos + 6 * soff[k];
        double *zk = zi + 2 * ncol * soff[k];
        double *yk = out + k * ncol * n;
        for (int64_t i = 0; i < n; i++) {
            const double *xi = raw + i * ncol;
            for (int64_t c = 0; c < ncol; c++) yk[c * n + i] = sos_step(sk, ns, zk + 2 * ns * c, xi[c]);
        }
    }
    return 0;
}

/* The wheelsets' signals from the filtered bank f (4, ncol, n) (kinds acc, int1, int2, diff).
 * idx (w, 4): columns of the wheelset box's a_y and r, the bogie box's a_y and r; lev (w, 2): their
 * lever arms x_w, x_b. out: z (w, n, 4), then u (w, n, 4), vy_w (w, n), yaw_acc_w (w, n). */
int ae_conditioning_wheelsets(int64_t n, int64_t ncol, const double *f, int64_t w, const int64_t *idx,
                              const double *lev, double *out) {
    const double *acc = f, *int1 = f + ncol * n, *int2 = f + 2 * ncol * n, *diff = f + 3 * ncol * n;
    double *z = out, *u = out + 4 * w * n, *vy = out + 8 * w * n, *ya = out + 9 * w * n;
    for (int64_t q = 0; q < w; q++) {
        const int64_t aw = idx[4 * q] * n, rw = idx[4 * q + 1] * n;
        const int64_t ab = idx[4 * q + 2] * n, rb = idx[4 * q + 3] * n;
        const double xw = lev[2 * q], xb = lev[2 * q + 1];
        for (int64_t i = 0; i < n; i++) {
            double *zq = z + 4 * (q * n + i), *uq = u + 4 * (q * n + i);
            zq[0] = acc[aw + i] - xw * diff[rw + i];
            zq[1] = acc[rw + i];
            zq[2] = int2[aw + i] - xw * int1[rw + i];
            zq[3] = int1[rw + i];
            vy[q * n + i] = int1[aw + i] - xw * acc[rw + i];
            uq[0] = int2[ab + i] - xb * int1[rb + i];
            uq[1] = int1[ab + i] - xb * acc[rb + i];
            uq[2] = int1[rb + i];
            uq[3] = acc[rb + i];
            ya[q * n + i] = diff[rw + i];
        }
    }
    return 0;
}

/* axes -> filter -> wheelsets in one call; scratch holds raw (n, 2 nnodes) then f (nk, 2 nnodes, n). */
int ae_conditioning_stacked(int64_t n, int64_t nnodes, const double *x, int64_t sk, int64_t sn,
                            int64_t fma_sum, const int64_t *plan, const double *par, const int64_t *bsec, const double *bsos,
                            const double *bunit, double *bstate, int64_t bstride, uint8_t *bunprimed,
                            int64_t nk, const int64_t *soff, const double *sos, const double *zunit,
                            double *zi, uint8_t *unprimed, int64_t w, const int64_t *idx, const double *lev,
                            double *scratch, double *out) {
    const int64_t ncol = 2 * nnodes;
    double *raw = scratch, *f = scratch + n * ncol;
    if (nk != 4) return 1;
    int rc = ae_conditioning_axes(n, nnodes, x, sk, sn, fma_sum, plan, par, bsec, bsos, bunit, bstate, bstride,
                                  bunprimed, raw);
    if (rc) return rc;
    rc = ae_conditioning_filter(n, ncol, raw, nk, soff, sos, zunit, zi, unprimed, f);
    if (rc) return rc;
    return ae_conditioning_wheelsets(n, ncol, f, w, idx, lev, out);
}
