/* The stacked constant-gain Kalman filter (edge/estimate/kalman.py, StackedConstantGain.run and
 * ConstantGainFilter.run): per wheelset w and tick k, the arithmetic of the numpy code
 *
 *   up     = u[k-1]   (u_prev for k = 0 when the wheelset has one, else u[0])
 *   b      = (up Gt + u[k] G1t) IKHt ;   b = b + (z[k] - u[k] Dt) Kt
 *   beta   = b Vinvt                      (the modal input, complex)
 *   xi[k]  = lam xi[k-1] + beta           (per mode, complex, as edge.estimate.iir.first_order)
 *   x[k]   = Re(xi[k] Vt)                 (the posterior state)
 *
 * with every matrix product a plain loop summing in index order (numpy's BLAS sums in another
 * order: the results agree to ~1e-15 relative) and the elementwise operations in numpy's order.
 * Complex products are numpy's (a + bi)(c + di) = (ac - bd) + (ad + bc)i with every term that can
 * carry a non-finite number kept, so NaN and Inf spread where they spread in numpy (0 * Inf and
 * 0 * NaN are NaN); terms that are a zero times a finite matrix entry are left out.
 *
 * `flags` bit 0 (AE_KALMAN_LFILTER): the modal recursion's form. The two forms give the same bits on
 * finite numbers and differ only in how a non-finite input reaches the other part:
 *   0: first_order's real-arithmetic loop (its short-block path);
 *   1: scipy's complex lfilter kernel (cmplx_filt with b = [1, 0], a = [1, -lam], a0 = 1), which
 *      multiplies the input by the zero coefficients too.
 * `flags` bit 1 (AE_KALMAN_COMPLEX_V): Vinv is complex (a closed loop with complex eigenvalues), so
 * b Vinvt is the complex product of b cast to complex; without it the product is real and the modal
 * input's imaginary part is +0 (numpy's astype(complex)).
 *
 * Matrices are the row-major (C-contiguous) copies of the transposed matrices run() uses:
 * Gt, G1t (W, m, n), Dt (W, m, p), IKHt (W, n, n), Kt (W, p, n) float64; Vinvt, Vt (W, n, n) and
 * lam (W n) complex as interleaved re/im (imaginary parts 0 when real). State, updated in place:
 * xi (W, n) complex interleaved, x (W, n), u_prev (W, m), has_prev (W) uint8. Inputs u (W, N, m),
 * z (W, N, p); output out (W, N, n). Returns 0, or 1 when a size is out of range (nothing is
 * written then). */
#include "kernels.h"

#include <stddef.h>

#define AE_KALMAN_MAX 32 /* largest n, m, p: the per-tick vectors live on the stack */
#define AE_KALMAN_LFILTER 1
#define AE_KALMAN_COMPLEX_V 2

#if defined(__GNUC__)
#define AE_INLINE static inline __attribute__((always_inline))
#else
#define AE_INLINE static inline
#endif

/* One wheelset w over the block. Inlined with the sizes of the common models as constants (the
 * loops then unroll); the arithmetic is the same in every instance. */
AE_INLINE void run_wheelset(int64_t w, int64_t N, const int64_t n, const int64_t m, const int64_t p,
                            const double *Gt, const double *G1t, const double *Dt,
                            const double *IKHt, const double *Kt, const double *Vinvt,
                            const double *Vt, const double *lam, double *xi, double *x,
                            double *u_prev, uint8_t *has_prev, const double *u, const double *z,
                            double *out, const int lfilter_form, const int complex_v) {
    const double *gt = Gt + w * m * n, *g1t = G1t + w * m * n, *dt = Dt + w * m * p;
    const double *ikht = IKHt + w * n * n, *kt = Kt + w * p * n;
    const double *vinvt = Vinvt + 2 * w * n * n, *vt = Vt + 2 * w * n * n;
    const double *lw = lam + 2 * w * n;
    double *xiw = xi + 2 * w * n;
    const double *uw = u + w * N * m, *zw = z + w * N * p;
    double *ow = out + w * N * n;
    double zr[AE_KALMAN_MAX], zi[AE_KALMAN_MAX]; /* the recursion's delay: lam xi[k-1] */
    double yr[AE_KALMAN_MAX], yi[AE_KALMAN_MAX]; /* xi[k] */
    double t[AE_KALMAN_MAX], b[AE_KALMAN_MAX], d[AE_KALMAN_MAX];
    double s1[AE_KALMAN_MAX], s2[AE_KALMAN_MAX]; /* partial sums */
    double br[AE_KALMAN_MAX], bi[AE_KALMAN_MAX]; /* beta */
    /* the initial delay lam * xi0 as numpy's complex scalar product: (a c - b d, a d + b c) */
    for (int64_t j = 0; j < n; j++) {
        double lr = lw[2 * j], li = lw[2 * j + 1], xr = xiw[2 * j], xm = xiw[2 * j + 1];
        zr[j] = lr * xr - li * xm;
        zi[j] = lr * xm + li * xr;
    }
    for (int64_t k = 0; k < N; k++) {
        const double *up = k > 0 ? uw + (k - 1) * m : (has_prev[w] ? u_prev + w * m : uw);
        const double *uk = uw + k * m, *zk = zw + k * p;
        /* the products as loops over the output index inside the summation index: each output
         * element is still summed in index order from 0, with independent chains side by side */
        /* t = up Gt + uk G1t (two products, then their sum) */
        for (int64_t j = 0; j < n; j++) s1[j] = s2[j] = 0.0;
        for (int64_t i = 0; i < m; i++) {
            const double a1 = up[i], a2 = uk[i], *r1 = gt + i * n, *r2 = g1t + i * n;
            for (int64_t j = 0; j < n; j++) {
                s1[j] += a1 * r1[j];
                s2[j] += a2 * r2[j];
            }
        }
        for (int64_t j = 0; j < n; j++) t[j] = s1[j] + s2[j];
        /* d = zk - uk Dt */
        for (int64_t q = 0; q < p; q++) d[q] = 0.0;
        for (int64_t i = 0; i < m; i++) {
            const double a = uk[i], *r = dt + i * p;
            for (int64_t q = 0; q < p; q++) d[q] += a * r[q];
        }
        for (int64_t q = 0; q < p; q++) d[q] = zk[q] - d[q];
        /* b = t IKHt; b = b + d Kt */
        for (int64_t j = 0; j < n; j++) s1[j] = s2[j] = 0.0;
        for (int64_t l = 0; l < n; l++) {
            const double a = t[l], *r = ikht + l * n;
            for (int64_t j = 0; j < n; j++) s1[j] += a * r[j];
        }
        for (int64_t q = 0; q < p; q++) {
            const double a = d[q], *r = kt + q * n;
            for (int64_t j = 0; j < n; j++) s2[j] += a * r[j];
        }
        for (int64_t j = 0; j < n; j++) b[j] = s1[j] + s2[j];
        /* beta = b Vinvt: (b + 0i)(V_re + V_im i) summed, or the real product */
        for (int64_t j = 0; j < n; j++) br[j] = bi[j] = 0.0;
        if (complex_v) {
            for (int64_t l = 0; l < n; l++) {
                const double a = b[l], *r = vinvt + 2 * l * n;
                for (int64_t j = 0; j < n; j++) {
                    /* numpy's terms -0 vm and +0 vr of the product with b's zero imaginary
                     * part are left out: V is finite, so they are +-0 and change no bits
                     * beyond the sign of a zero */
                    br[j] += a * r[2 * j];
                    bi[j] += a * r[2 * j + 1];
                }
            }
        } else {
            for (int64_t l = 0; l < n; l++) {
                const double a = b[l], *r = vinvt + 2 * l * n;
                for (int64_t j = 0; j < n; j++) br[j] += a * r[2 * j];
            }
        }
        /* xi[k] = lam xi[k-1] + beta, per mode */
        for (int64_t j = 0; j < n; j++) {
            double lr = lw[2 * j], li = lw[2 * j + 1];
            if (lfilter_form) {
                /* cmplx_filt: y = Z + (1 x_re - 0 x_im, 0 x_re + 1 x_im) / 1;
                 * Z = (0 x_re - 0 x_im, 0 x_re + 0 x_im) / 1 - (a1 y) / 1, a1 = -lam
                 * (the products by 0 are kept: 0 * Inf and 0 * NaN are NaN) */
                double ar = -lr + -li * 0.0, ai = -li * 1.0 - -lr * 0.0;
                double y_r = zr[j] + (1.0 * br[j] - 0.0 * bi[j]);
                double y_i = zi[j] + (0.0 * br[j] + 1.0 * bi[j]);
                double z_r = 0.0 * br[j] - 0.0 * bi[j], z_i = 0.0 * br[j] + 0.0 * bi[j];
                z_r -= ar * y_r - ai * y_i;
                z_i -= ai * y_r + ar * y_i;
                yr[j] = y_r;
                yi[j] = y_i;
                zr[j] = z_r;
                zi[j] = z_i;
            } else {
                /* first_order's loop: y = z + b; z = y_re (lam_re, lam_im) + y_im (-lam_im, lam_re) */
                double y_r = zr[j] + br[j], y_i = zi[j] + bi[j];
                yr[j] = y_r;
                yi[j] = y_i;
                zr[j] = y_r * lr + y_i * -li;
                zi[j] = y_r * li + y_i * lr;
            }
        }
        /* x[k] = Re(xi[k] Vt) = the sum of y_re V_re - y_im V_im */
        double *ok = ow + k * n;
        for (int64_t c = 0; c < n; c++) ok[c] = 0.0;
        for (int64_t j = 0; j < n; j++) {
            const double ar = yr[j], am = yi[j], *r = vt + 2 * j * n;
            for (int64_t c = 0; c < n; c++) ok[c] += ar * r[2 * c] - am * r[2 * c + 1];
        }
    }
    for (int64_t j = 0; j < n; j++) {
        xiw[2 * j] = yr[j];
        xiw[2 * j + 1] = yi[j];
    }
    for (int64_t c = 0; c < n; c++) x[w * n + c] = ow[(N - 1) * n + c];
    for (int64_t i = 0; i < m; i++) u_prev[w * m + i] = uw[(N - 1) * m + i];
    has_prev[w] = 1;
}

int ae_kalman_stacked_run(int64_t W, int64_t N, int64_t n, int64_t m, int64_t p, const double *Gt,
                          const double *G1t, const double *Dt, const double *IKHt, const double *Kt,
                          const double *Vinvt, const double *Vt, const double *lam, double *xi,
                          double *x, double *u_prev, uint8_t *has_prev, const double *u,
                          const double *z, double *out, int64_t flags) {
    const int lfilter_form = (flags & AE_KALMAN_LFILTER) != 0;
    const int complex_v = (flags & AE_KALMAN_COMPLEX_V) != 0;
    if (W < 0 || N < 0 || n < 1 || m < 1 || p < 1 || n > AE_KALMAN_MAX || m > AE_KALMAN_MAX ||
        p > AE_KALMAN_MAX)
        return 1;
    if (N == 0) return 0; /* run() returns an empty block and leaves the state as it is */
#define AE_KALMAN_ARGS Gt, G1t, Dt, IKHt, Kt, Vinvt, Vt, lam, xi, x, u_prev, has_prev, u, z, out
    for (int64_t w = 0; w < W; w++) {
        if (n == 6 && m == 4 && p == 4) /* the wheelset model; with the yaw acceleration p = 5 */
            run_wheelset(w, N, 6, 4, 4, AE_KALMAN_ARGS, lfilter_form, complex_v);
        else if (n == 6 && m == 4 && p == 5)
            run_wheelset(w, N, 6, 4, 5, AE_KALMAN_ARGS, lfilter_form, complex_v);
        else
            run_wheelset(w, N, n, m, p, AE_KALMAN_ARGS, lfilter_form, complex_v);
    }
#undef AE_KALMAN_ARGS
    return 0;
}
