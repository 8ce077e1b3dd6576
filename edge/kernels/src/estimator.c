/* The compiled estimator's whole block in one call (edge/estimate/vehicle.py, VehicleEstimator
 * _process_fused): what the step-by-step compiled path does between its ~10 kernel calls, with the
 * same stage kernels called in the same order on the same numbers, so the estimates are the same bits:
 *
 *   output instants   ticks whose absolute index rint(t / dt) is a multiple of the stride;
 *   input masks       ae_vehicle_node_masks (bad samples zeroed, bad / held / restart masks);
 *   conditioning      ae_conditioning_stacked (axes, W-filter bank, wheelset signals);
 *   Kalman filter     ae_kalman_stacked_run of the one constant-gain group, with the divergence test
 *                     |F|, |M| <= limit (the state saved before and put back on a divergence);
 *   moments           ae_assess_moments of every wheelset row, then the RESET ages, MISSING and HELD;
 *   pooling           ae_vehicle_pool_write (every tick), ae_vehicle_pool_read (the output ticks);
 *   assessment        ae_assess_measure, ae_assess_classify at the output ticks, no data -> no mu;
 *   estimates         one row per output tick and wheelset, in the order they are emitted.
 *
 * The cases the step-by-step path handles with more Python (a restart inside the block, a divergence,
 * a time that is not finite) are returned as codes with the state as that path expects it there, and
 * the Python code carries on from that point (see the return codes below).
 *
 * Every state array is the caller's (the estimator's and its stages' numpy arrays), so this call, the
 * step-by-step compiled path and the numpy reference can alternate between blocks. Inputs, outputs
 * and scratch are the caller's buffers, sized by ae_estimator_sizes for the block length n, all their
 * addresses in one table (ET_* below), the constants in two arrays (EP_*, ED_*). */
#include <math.h>
#include <stdint.h>
#include <string.h>

#include "estimator.h"
#include "kernels.h"

/* int64 constants ip[] */
enum {
    EP_K,       /* rows of x: the estimator's nodes */
    EP_W,       /* wheelsets */
    EP_NNODES,  /* the conditioner's nodes (2 columns each) */
    EP_NCOL,    /* windowed-moment columns: NCOL, or 2 NCOL with the fast window */
    EP_NS,      /* Kalman state size */
    EP_NM,      /* Kalman input size */
    EP_NP,      /* Kalman measurement size (one more than z's 4: the yaw acceleration measured) */
    EP_IF,      /* state index of F_FF */
    EP_IM,      /* state index of M_FF */
    EP_STRIDE,  /* output instants: absolute tick index a multiple of it */
    EP_S,       /* pooled sources (0: no pooling history) */
    EP_P,       /* wheelsets measured on pooled sources (0: every wheelset on its own moments) */
    EP_SMAX,    /* most sources of one wheelset */
    EP_KEEP,    /* ticks of history a delayed read reaches back */
    EP_MISSING, /* Quality bits */
    EP_HELD,
    EP_RESET,
    EP_WARMUP,
    EP_FLOOR,   /* the classifier's creepage floor is on: it gets the creepage RMS */
    EP_KFLAGS,  /* the Kalman kernel's flags other than the lfilter form */
    EP_BSTRIDE, /* the conditioner's blend state stride */
    EP_NK,      /* the conditioner's filter kinds */
    EP_COUNT
};
/* float64 constants dp[] */
enum { ED_DT, ED_LIMIT, ED_WINDOW, ED_VMIN, ED_COUNT };
/* the pointer table tab[] */
enum {
    ET_IP,
    ET_DP,
    ET_X,      /* in: (K, n, 6) node samples (zeroed where bad) */
    ET_QA,     /* in: (K, n) int64 Quality bits */
    ET_RESET,  /* in: (n,) uint8 block reset (read only when has_reset) */
    ET_SPEED,  /* in: (n,) speed (NaN: unknown) */
    ET_T,      /* in: (n,) tick times */
    ET_PREV_BAD,
    ET_WS_NODES,
    ET_PLAN, /* conditioning: axes plan */
    ET_PAR,
    ET_BSEC, /* blends */
    ET_BSOS,
    ET_BUNIT,
    ET_BSTATE,
    ET_BUNPRIMED,
    ET_SOFF, /* W-filter bank */
    ET_SOS,
    ET_ZUNIT,
    ET_ZI,
    ET_UNPRIMED,
    ET_PIDX, /* wheelset columns and lever arms */
    ET_PLEV,
    ET_KMAT, /* Kalman matrices: Gt G1t Dt IKHt Kt Vinvt Vt lam */
    ET_KXI = ET_KMAT + 8,
    ET_KX,
    ET_KUP,
    ET_KHP,
    ET_ROWS,     /* 0 .. W-1 */
    ET_SA_STATE, /* the assessor's state table (ae_assess_moments) */
    ET_RESET_AGE,
    ET_START_AGE,
    ET_POOL_SRC, /* pooling: the sources' wheelset rows, the history, the read tables */
    ET_PBUF,
    ET_PROW,
    ET_PSRC,
    ET_PGAP,
    ET_MEAS_IP, /* Classifier.measure parameters, classify tables with the floor on / off */
    ET_MEAS_DP,
    ET_CLS_ON,
    ET_CLS_OFF,
    ET_WSNUM, /* (W,) int64: the wheelset numbers */
    ET_F64,   /* scratch */
    ET_I64,
    ET_U8,
    ET_EMIT_F, /* out: (m W, 9) t, F, M, F rms, M rms, measure, mu, confidence, speed */
    ET_EMIT_I, /* out: (m W, 3) wheelset, class index, quality */
    ET_COUNT
};

#define MOM_NCOL 7 /* edge/assess/adhesion.py NCOL */
#define AT(T, tab, i) ((T *)(intptr_t)(tab)[i])

/* the scratch of one block of n ticks with m output ticks, carved from the three buffers in this
 * order (NULL bases: only the lengths) */
typedef struct {
    double *sig, *cscr, *xk, *z5, *ksave, *F, *M, *psi, *mom, *mm_s, *cnt_s, *spd_s, *mm_p, *cnt_p, *used,
        *xir, *meas, *spr, *mc;
    int64_t *miout, *idx, *q_s, *at, *q_out;
    uint8_t *bad, *held, *rst, *wsm, *hp_save, *badw_s, *cls;
    int64_t nf, ni, nu;
} layout_t;

static void layout(int64_t n, int64_t m, const int64_t *ip, double *f, int64_t *i, uint8_t *u, layout_t *L) {
    const int64_t K = ip[EP_K], W = ip[EP_W], ncol = ip[EP_NCOL], ns = ip[EP_NS], nm = ip[EP_NM];
    const int64_t np_ = ip[EP_NP], ccol = 2 * ip[EP_NNODES], wn = W * n, wm = W * m;
    int64_t of = 0, oi = 0, ou = 0;
#define TAKE_F(name, len) (L->name = f ? f + of : NULL, of += (len))
#define TAKE_I(name, len) (L->name = i ? i + oi : NULL, oi += (len))
#define TAKE_U(name, len) (L->name = u ? u + ou : NULL, ou += (len))
    TAKE_F(sig, 10 * wn);
    TAKE_F(cscr, n * ccol * (1 + ip[EP_NK]));
    TAKE_F(xk, wn * ns);
    TAKE_F(z5, np_ > 4 ? wn * np_ : 0);
    TAKE_F(ksave, 3 * W * ns + W * nm);
    TAKE_F(F, wn);
    TAKE_F(M, wn);
    TAKE_F(psi, wn);
    TAKE_F(mom, wn * (3 + ncol) + n * (MOM_NCOL + 2));
    TAKE_F(mm_s, wm * ncol); /* the output ticks' values */
    TAKE_F(cnt_s, wm);
    TAKE_F(spd_s, m);
    TAKE_F(mm_p, wm * ncol);
    TAKE_F(cnt_p, wm);
    TAKE_F(used, wm);
    TAKE_F(xir, wm);
    TAKE_F(meas, wm);
    TAKE_F(spr, wm);
    TAKE_F(mc, 2 * wm);
    TAKE_I(idx, n); /* first: filled before m is known */
    TAKE_I(miout, wn + W);
    TAKE_I(q_s, wm);
    TAKE_I(at, m);
    TAKE_I(q_out, wm);
    TAKE_U(bad, K * n);
    TAKE_U(held, K * n);
    TAKE_U(rst, K * n);
    TAKE_U(wsm, 3 * wn);
    TAKE_U(hp_save, W);
    TAKE_U(badw_s, wm);
    TAKE_U(cls, wm);
#undef TAKE_F
#undef TAKE_I
#undef TAKE_U
    L->nf = of;
    L->ni = oi;
    L->nu = ou;
}

/* The numbers of constants and table entries this build expects (the caller checks its own against
 * them), and the scratch lengths of an n-tick block: sizes = [float64, int64, uint8, estimates float64,
 * estimates int64]. */
int ae_estimator_sizes(int64_t n, const int64_t *ip, int64_t *counts, int64_t *sizes) {
    counts[0] = EP_COUNT;
    counts[1] = ED_COUNT;
    counts[2] = ET_COUNT;
    if (ip == NULL || n < 0) return 0;
    layout_t L;
    layout(n, n, ip, NULL, NULL, NULL, &L);
    sizes[0] = L.nf;
    sizes[1] = L.ni;
    sizes[2] = L.nu;
    sizes[3] = 9 * n * ip[EP_W];
    sizes[4] = 3 * n * ip[EP_W];
    return 0;
}

/* numpy's maximum (NaN wins) */
static inline double np_max2(double a, double b) { return (a >= b || isnan(a)) ? a : b; }

/* One block of n >= 1 ticks (inputs in the table's input buffers). p0, cap: this block's first row in
 * the pooling history and the history's capacity (ignored without pooled sources); lfilter: the
 * Kalman recursion's form for n ticks (edge.estimate.iir.first_order_lfilter); fma_sum: the
 * rotations' summation order for n ticks (Conditioner._fma_sum); has_reset: the block carries a
 * reset mask.
 * Returns m >= 0, the output ticks (their estimates in the estimates buffers), or
 *   -1: a node restarts in this block: the masks are done (x zeroed, prev_bad moved on; restart and
 *       the wheelset masks in the uint8 scratch), nothing else;
 *   -2: a Kalman filter diverged: masks and conditioning done (the signals at the start of the
 *       float64 scratch), the Kalman state as it was before the block;
 *   -3: a tick time that is not finite (or beyond int64): nothing done;
 *   <= -10: a stage kernel refused its arguments (a bug). */
int ae_estimator_block(int64_t n, int64_t p0, int64_t cap, int64_t lfilter, int64_t fma_sum, int64_t has_reset,
                       const int64_t *tab) {
    const int64_t *ip = AT(const int64_t, tab, ET_IP);
    const double *dp = AT(const double, tab, ET_DP);
    const int64_t K = ip[EP_K], W = ip[EP_W], ncol = ip[EP_NCOL], ns = ip[EP_NS], nm = ip[EP_NM];
    const int64_t np_ = ip[EP_NP], i_f = ip[EP_IF], i_m = ip[EP_IM], stride = ip[EP_STRIDE];
    const int64_t S = ip[EP_S], P = ip[EP_P], keep = ip[EP_KEEP];
    const int64_t Q_MISSING = ip[EP_MISSING], Q_HELD = ip[EP_HELD], Q_RESET = ip[EP_RESET];
    const double dt = dp[ED_DT], limit = dp[ED_LIMIT], window = dp[ED_WINDOW];
    const int64_t wn = W * n;
    const double *t = AT(const double, tab, ET_T);
    int rc;
    if (n < 1 || stride < 1) return -10;

    /* the output instants: rint(t / dt) cast to int64, a multiple of the stride */
    int64_t *idx = AT(int64_t, tab, ET_I64), m = 0;
    for (int64_t k = 0; k < n; k++) {
        const double r = rint(t[k] / dt);
        if (!(fabs(r) < 9.2e18)) return -3; /* NaN, inf or beyond int64: numpy's cast is undefined */
        if ((int64_t)r % stride == 0) idx[m++] = k;
    }
    layout_t L; /* the output ticks' arrays sized for the m of this block */
    layout(n, m, ip, AT(double, tab, ET_F64), idx, AT(uint8_t, tab, ET_U8), &L);

    /* the input masks */
    double *x = AT(double, tab, ET_X);
    rc = ae_vehicle_node_masks(K, n, W, x, AT(const int64_t, tab, ET_QA), AT(uint8_t, tab, ET_PREV_BAD),
                               has_reset ? AT(const uint8_t, tab, ET_RESET) : NULL,
                               AT(const int64_t, tab, ET_WS_NODES), Q_MISSING, Q_HELD, L.bad, L.held, L.rst,
                               L.wsm);
    if (rc) return -10;
    for (int64_t j = 0; j < K * n; j++)
        if (L.rst[j]) return -1;

    /* conditioning: x rows n * 6 apart, samples 6 apart */
    rc = ae_conditioning_stacked(
        n, ip[EP_NNODES], x, 6 * n, 6, fma_sum, AT(const int64_t, tab, ET_PLAN), AT(const double, tab, ET_PAR),
        AT(const int64_t, tab, ET_BSEC), AT(const double, tab, ET_BSOS), AT(const double, tab, ET_BUNIT),
        AT(double, tab, ET_BSTATE), ip[EP_BSTRIDE], AT(uint8_t, tab, ET_BUNPRIMED), ip[EP_NK],
        AT(const int64_t, tab, ET_SOFF), AT(const double, tab, ET_SOS), AT(const double, tab, ET_ZUNIT),
        AT(double, tab, ET_ZI), AT(uint8_t, tab, ET_UNPRIMED), W, AT(const int64_t, tab, ET_PIDX),
        AT(const double, tab, ET_PLEV), L.cscr, L.sig);
    if (rc) return -11;
    const double *z = L.sig, *u = L.sig + 4 * wn, *vy = L.sig + 8 * wn, *ya = L.sig + 9 * wn;

    /* the Kalman filter: z with the yaw acceleration as a 5th measurement where it is measured */
    const double *zk = z;
    if (np_ > 4) {
        for (int64_t j = 0; j < wn; j++) {
            for (int64_t c = 0; c < 4; c++) L.z5[j * np_ + c] = z[j * 4 + c];
            L.z5[j * np_ + 4] = ya[j];
        }
        zk = L.z5;
    }
    double *kxi = AT(double, tab, ET_KXI), *kx = AT(double, tab, ET_KX), *kup = AT(double, tab, ET_KUP);
    uint8_t *khp = AT(uint8_t, tab, ET_KHP);
    memcpy(L.ksave, kxi, (size_t)(2 * W * ns) * sizeof(double));
    memcpy(L.ksave + 2 * W * ns, kx, (size_t)(W * ns) * sizeof(double));
    memcpy(L.ksave + 3 * W * ns, kup, (size_t)(W * nm) * sizeof(double));
    memcpy(L.hp_save, khp, (size_t)W);
    const int64_t km = ET_KMAT;
    rc = ae_kalman_stacked_run(W, n, ns, nm, np_, AT(const double, tab, km), AT(const double, tab, km + 1),
                               AT(const double, tab, km + 2), AT(const double, tab, km + 3),
                               AT(const double, tab, km + 4), AT(const double, tab, km + 5),
                               AT(const double, tab, km + 6), AT(const double, tab, km + 7), kxi, kx, kup, khp, u,
                               zk, L.xk, ip[EP_KFLAGS] | (lfilter ? 1 : 0));
    if (rc) return -12;
    for (int64_t j = 0; j < wn; j++) {
        const double *s = L.xk + j * ns;
        if (!(fabs(s[i_f]) <= limit && fabs(s[i_m]) <= limit)) { /* NaN compares false */
            memcpy(kxi, L.ksave, (size_t)(2 * W * ns) * sizeof(double));
            memcpy(kx, L.ksave + 2 * W * ns, (size_t)(W * ns) * sizeof(double));
            memcpy(kup, L.ksave + 3 * W * ns, (size_t)(W * nm) * sizeof(double));
            memcpy(khp, L.hp_save, (size_t)W);
            return -2;
        }
    }

    /* windowed moments of every wheelset row */
    for (int64_t j = 0; j < wn; j++) {
        L.F[j] = L.xk[j * ns + i_f];
        L.M[j] = L.xk[j * ns + i_m];
        L.psi[j] = z[j * 4 + 3];
    }
    const double *speed = AT(const double, tab, ET_SPEED);
    rc = ae_assess_moments(W, n, AT(const int64_t, tab, ET_ROWS), AT(const int64_t, tab, ET_SA_STATE), L.F, L.M,
                           vy, L.psi, ya, speed, L.mom, L.miout);
    if (rc) return -13;
    const double *Fb = L.mom, *Mb = L.mom + wn, *counts = L.mom + 2 * wn, *mm = L.mom + 3 * wn;
    const double *vel = mm + wn * ncol;
    int64_t *q = L.miout;

    /* RESET while the last restart lies within a window; the ages move on */
    double *reset_age = AT(double, tab, ET_RESET_AGE);
    int64_t *start_age = AT(int64_t, tab, ET_START_AGE);
    for (int64_t i = 0; i < W; i++) {
        const double ra = reset_age[i];
        if (ra < window)
            for (int64_t k = 0; k < n; k++)
                if (ra + (double)k < window) q[i * n + k] |= Q_RESET;
        reset_age[i] = ra + (double)n;
        start_age[i] += n;
    }
    /* MISSING where either box of a wheelset had no usable sample, HELD where either was held */
    const uint8_t *badw = L.wsm, *heldw = L.wsm + wn;
    for (int64_t j = 0; j < wn; j++) {
        if (badw[j]) q[j] |= Q_MISSING;
        if (heldw[j]) q[j] |= Q_HELD;
    }

    /* the pooling history moves on every tick */
    double *pbuf = AT(double, tab, ET_PBUF);
    if (S > 0) {
        rc = ae_vehicle_pool_write(S, n, ncol, cap, p0, keep, -1, mm, badw, counts, q,
                                   AT(const int64_t, tab, ET_POOL_SRC), Q_RESET, pbuf);
        if (rc) return -14;
    }
    if (m == 0) return 0;

    /* the output ticks' values, (W, m) */
    const int64_t wm = W * m;
    for (int64_t i = 0; i < W; i++)
        for (int64_t j = 0; j < m; j++) {
            const int64_t s = i * m + j, k = i * n + L.idx[j];
            L.q_s[s] = q[k];
            L.badw_s[s] = badw[k];
            L.cnt_s[s] = counts[k];
            memcpy(L.mm_s + s * ncol, mm + k * ncol, (size_t)ncol * sizeof(double));
        }
    for (int64_t j = 0; j < m; j++) {
        L.spd_s[j] = vel[L.idx[j]];
        L.at[j] = p0 + L.idx[j];
    }
    const double *mmq = L.mm_s, *cntq = L.cnt_s;
    if (P > 0) {
        memcpy(L.mm_p, L.mm_s, (size_t)(wm * ncol) * sizeof(double));
        memcpy(L.cnt_p, L.cnt_s, (size_t)wm * sizeof(double));
        for (int64_t s = 0; s < wm; s++) L.used[s] = 1.0;
        rc = ae_vehicle_pool_read(P, ip[EP_SMAX], m, ncol, cap, keep, AT(const int64_t, tab, ET_PROW),
                                  AT(const int64_t, tab, ET_PSRC), AT(const double, tab, ET_PGAP), L.at, L.spd_s,
                                  dp[ED_VMIN], dt, window, ip[EP_WARMUP], pbuf, L.mm_p, L.cnt_p, L.used, L.q_s,
                                  L.badw_s);
        if (rc) return -15;
        for (int64_t s = 0; s < wm; s++) L.xir[s] = sqrt(L.mm_p[s * ncol + 3] / np_max2(L.used[s], 1.0));
        mmq = L.mm_p;
        cntq = L.cnt_p;
    } else {
        for (int64_t s = 0; s < wm; s++) L.xir[s] = sqrt(L.mm_s[s * ncol + 3]);
    }
    rc = ae_assess_measure(wm, ncol, mmq, AT(const int64_t, tab, ET_MEAS_IP), AT(const double, tab, ET_MEAS_DP),
                           L.meas, L.spr);
    if (rc) return -16;
    const int floor_on = ip[EP_FLOOR] != 0;
    rc = ae_assess_classify(wm, L.meas, L.spr, cntq, L.q_s, floor_on ? L.xir : NULL,
                            AT(const int64_t, tab, floor_on ? ET_CLS_ON : ET_CLS_OFF), L.mc, L.q_out, L.cls);
    if (rc) return -17;

    /* the estimates in emission order: tick by tick, wheelset by wheelset; no data: no mu */
    double *ef = AT(double, tab, ET_EMIT_F);
    int64_t *ei = AT(int64_t, tab, ET_EMIT_I);
    const int64_t *wsnum = AT(const int64_t, tab, ET_WSNUM);
    for (int64_t j = 0; j < m; j++) {
        const int64_t kt = L.idx[j];
        for (int64_t i = 0; i < W; i++) {
            const int64_t s = i * m + j, k = i * n + kt;
            double *f = ef + 9 * (j * W + i);
            int64_t *g = ei + 3 * (j * W + i);
            const int nodata = L.badw_s[s] != 0;
            f[0] = t[kt];
            f[1] = Fb[k];
            f[2] = Mb[k];
            f[3] = sqrt(mm[k * ncol]);
            f[4] = sqrt(mm[k * ncol + 1]);
            f[5] = L.meas[s];
            f[6] = nodata ? NAN : L.mc[s];
            f[7] = nodata ? 0.0 : L.mc[wm + s];
            f[8] = vel[kt];
            g[0] = wsnum[i];
            g[1] = nodata ? 3 : (int64_t)L.cls[s];
            g[2] = L.q_out[s];
        }
    }
    return (int)m;
}
