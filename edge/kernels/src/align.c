/* Compiled kernels of the chunked aligner, edge/align.py ChunkAligner: the merge of new samples into
 * the open segment's stacked series (_append_stacked) and the ticks of every node channel
 * (_emit_stacked). Same rules and arithmetic as the numpy reference, element by element; the
 * segment's samples stay in the caller's arrays. */
#include <math.h>
#include <stdint.h>

#include "kernels.h"

#define HELD 1
#define MISSING 2

/* _append_stacked: the carried samples (s, v, sid: n_old, sorted by series, time order within)
 * and the new items (m, arrival order; node -1: GNSS, table row nn) merged into out_* (room for
 * n_old + 6 m), per series the carried ones first, then the new ones in arrival order, as a
 * stable sort by series gives them. count: scratch (nq + 1). out[0]: samples written; out[1]: 1 if
 * a sample is older than the one before it on its series (then the caller takes the reference's
 * series-by-series path, which drops and counts it). */
int ae_align_append(int64_t n_old, const double *s, const double *v, const int64_t *sid, int64_t m,
                    const double *ts, const int64_t *node, const double *vals, int64_t nn,
                    const int64_t *sid_tab, int64_t nq, int64_t *count, double *out_s,
                    double *out_v, int64_t *out_sid, int64_t *out) {
    for (int64_t q = 0; q <= nq; q++)
        count[q] = 0;
    for (int64_t i = 0; i < n_old; i++)
        count[sid[i] + 1]++;
    for (int64_t i = 0; i < m; i++) {
        int64_t row = node[i] < 0 ? nn : node[i];
        for (int c = 0; c < 6; c++) {
            int64_t q = sid_tab[row * 6 + c];
            if (q >= 0 && !isnan(vals[i * 6 + c]))
                count[q + 1]++;
        }
    }
    for (int64_t q = 0; q < nq; q++) /* count[q]: the next free place of series q */
        count[q + 1] += count[q];
    for (int64_t i = 0; i < n_old; i++) {
        int64_t j = count[sid[i]]++;
        out_s[j] = s[i];
        out_v[j] = v[i];
        out_sid[j] = sid[i];
    }
    for (int64_t i = 0; i < m; i++) {
        int64_t row = node[i] < 0 ? nn : node[i];
        for (int c = 0; c < 6; c++) {
            int64_t q = sid_tab[row * 6 + c];
            double x = vals[i * 6 + c];
            if (q >= 0 && !isnan(x)) {
                int64_t j = count[q]++;
                out_s[j] = ts[i];
                out_v[j] = x;
                out_sid[j] = q;
            }
        }
    }
    int64_t total = nq ? count[nq - 1] : 0;
    int back = 0;
    for (int64_t j = 1; j < total; j++)
        if (out_s[j] < out_s[j - 1] && out_sid[j] == out_sid[j - 1]) {
            back = 1;
            break;
        }
    out[0] = total;
    out[1] = back;
    return 0;
}

/* _emit_stacked: ticks k_next .. k_end (nt of them) of every series (s, v, sid: ns samples sorted
 * by series). series_node (nq): the node of each series, series_chan (nq) its channel column.
 * Outputs: arr (nn, nt, 6) and qual (nn, nt), both zeroed by the caller; keep (ns): the samples a
 * later tick can still use (the last one at or before tick k_end + 1, and every later one);
 * out[0]: how many are kept. The GNSS speed (ss, sv: nss samples in time order; _speed_at): spd
 * (nt) the last speed at or before each tick, NaN when none or older than stale_after; out[1]: the
 * speed samples no later tick can use (all but the last at or before tick k_end + 1; _keep_from).
 * reset (nt): the segment's first tick (k_first); out[2]: how many. prm: dt, latency,
 * hold_limit, stale_after. */
int ae_align_emit(int64_t ns, const double *s, const double *v, const int64_t *sid, int64_t nq,
                  const int64_t *series_node, const int64_t *series_chan, int64_t k_next,
                  int64_t k_end, const double *prm, double *arr, uint8_t *qual, uint8_t *keep,
                  int64_t nss, const double *ss, const double *sv, int64_t k_first, double *spd,
                  uint8_t *reset, int64_t *out) {
    const double dt = prm[0], lat = prm[1], hold = prm[2], stale = prm[3];
    const int64_t nt = k_end - k_next + 1;
    int64_t base = 0, kept = 0;
    for (int64_t q = 0; q < nq; q++) {
        int64_t end = base;
        while (end < ns && sid[end] == q)
            end++;
        const int64_t n_q = end - base;
        double *a = arr + series_node[q] * nt * 6 + series_chan[q];
        uint8_t *fl = qual + series_node[q] * nt;
        int64_t J = 0; /* samples of the series at or before the tick */
        for (int64_t i = 0; i < nt; i++) {
            const int64_t k = k_next + i;
            /* the reference's _first_tick_at_or_after(s) <= k exactly when k * dt >= s: the
             * products grow with k, and that tick is the least k whose product reaches s (no
             * division per test) */
            const double tk = (double)k * dt;
            while (J < n_q && s[base + J] <= tk)
                J++;
            if (n_q == 0) {
                a[i * 6] = 0.0;
                fl[i] |= MISSING;
                continue;
            }
            const double t = (double)k * dt;
            const int64_t jp = base + (J - 1 > 0 ? J - 1 : 0);
            const int64_t jn = base + (J < n_q - 1 ? J : n_q - 1);
            const double s0 = s[jp], s1 = s[jn], v0 = v[jp], v1 = v[jn];
            const int has_prev = J > 0;
            const int has_next = n_q > J && s1 <= t + lat;
            const int interp = has_prev && has_next && s1 - s0 <= hold;
            const int hold_prev = !interp && has_prev && t - s0 <= hold;
            const int hold_next = !interp && !hold_prev && has_next && s1 - t <= hold;
            const int from_prev = hold_prev || (!(interp || hold_prev || hold_next) && has_prev);
            double val;
            if (interp) {
                const double w = (t - s0) / (s1 - s0);
                val = v0 + w * (v1 - v0);
            } else if (from_prev) {
                val = v0;
            } else if (hold_next) {
                val = v1;
            } else {
                val = 0.0;
            }
            a[i * 6] = val;
            fl[i] |= interp ? 0 : ((hold_prev || hold_next) ? HELD : MISSING);
        }
        /* the pruning: samples at or before the next tick, all but the last of them dropped */
        int64_t jnext = J;
        const double t_after = (double)(k_end + 1) * dt;
        while (jnext < n_q && s[base + jnext] <= t_after)
            jnext++;
        const int64_t cut = jnext - 1 > 0 ? jnext - 1 : 0;
        for (int64_t j = 0; j < n_q; j++) {
            keep[base + j] = (uint8_t)(j >= cut);
            kept += j >= cut;
        }
        base = end;
    }
    out[0] = kept;
    int64_t j = 0, resets = 0;
    for (int64_t i = 0; i < nt; i++) {
        const int64_t k = k_next + i;
        const double t = (double)k * dt;
        while (j < nss && ss[j] <= t) /* numpy's searchsorted, right side */
            j++;
        spd[i] = (j > 0 && t - ss[j - 1] <= stale) ? sv[j - 1] : NAN;
        reset[i] = (uint8_t)(k == k_first);
        resets += k == k_first;
    }
    const double t_next = (double)(k_end + 1) * dt;
    while (j < nss && ss[j] <= t_next)
        j++;
    out[1] = j - 1 > 0 ? j - 1 : 0;
    out[2] = resets;
    return 0;
}

/* ChunkAligner.push's scan of the items when they carry on the open segment (_segments with
 * ``now0`` = the segment's newest time, then _advance's late test): per item, the running maximum
 * before it (pm) gives the late test ``floor((pm - latency) / dt) >= k_first and ts <= that tick +
 * latency``. out[0]: 1 when an item starts a new segment (more than gap before or after pm) or
 * has a NaN time -- then nothing is used and the caller takes the reference path; out[1]: late
 * items (late, m); out[2]: GNSS items kept with a finite speed; dout[0]: the newest time of the
 * items kept (-inf: none). prm: gap, latency, dt. */
int ae_align_scan(int64_t m, const double *ts, const int64_t *node, const double *speed, double now0,
                  int64_t k_first, const double *prm, uint8_t *late, double *dout, int64_t *out) {
    const double gap = prm[0], lat = prm[1], dt = prm[2];
    double run = now0, top = -INFINITY;
    int64_t n_late = 0, n_sp = 0;
    out[0] = out[1] = out[2] = 0;
    dout[0] = -INFINITY;
    for (int64_t i = 0; i < m; i++) {
        const double t = ts[i], pm = run;
        if (isnan(t) || t < pm - gap || t > pm + gap)
            return out[0] = 1, 0;
        const double kp = floor((pm - lat) / dt);
        const int is_late = kp >= (double)k_first && t <= kp * dt + lat;
        late[i] = (uint8_t)is_late;
        if (is_late) {
            n_late++;
        } else {
            if (t > top)
                top = t;
            if (node[i] < 0 && isfinite(speed[i]))
                n_sp++;
        }
        if (t > run)
            run = t;
    }
    out[1] = n_late;
    out[2] = n_sp;
    dout[0] = top;
    return 0;
}
