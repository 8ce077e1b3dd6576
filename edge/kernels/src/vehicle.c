/* The vehicle estimator's pooling of windowed moments (edge/estimate/vehicle.py, VehicleEstimator
 * _pool_write and _pool_read): the history rows of the pooled sources and the position-aligned pooled
 * read of every wheelset. Same formula and per-element operation order as the numpy reference; the
 * state (the history buffer) is the caller's array, so the reference and this kernel can alternate.
 *
 * History buffer buf (S, cap, C + 3), row layout [moments (C), use, count, RESET bit], every column
 * zero where the source is not in use. */
#include <math.h>
#include <stdint.h>
#include <string.h>

#include "kernels.h"

/* Append n ticks of the S pooled sources at rows [p0, p0 + n) of buf.
 * mm (W, n, C), bad (W, n) uint8, count (W, n), quality (W, n) int64: all wheelsets' rows;
 * src (S,): the wheelset row of each pooled source; r_last >= 0: a block reset at that tick (rows
 * [p0 - keep, p0 + r_last) are zeroed: nothing from before a reset), -1: none. */
int ae_vehicle_pool_write(int64_t s_count, int64_t n, int64_t c, int64_t cap, int64_t p0, int64_t keep,
                          int64_t r_last, const double *mm, const uint8_t *bad, const double *count,
                          const int64_t *quality, const int64_t *src, int64_t reset_bit, double *buf)
{
    const int64_t c3 = c + 3;
    if (s_count < 0 || n < 0 || c < 0 || p0 < keep || p0 + n > cap)
        return 1;
    for (int64_t s = 0; s < s_count; s++) {
        const int64_t w = src[s];
        double *row = buf + (s * cap + p0) * c3;
        for (int64_t k = 0; k < n; k++, row += c3) {
            const double *m = mm + (w * n + k) * c;
            int use = !bad[w * n + k];
            for (int64_t j = 0; use && j < c; j++)
                use = isfinite(m[j]);
            for (int64_t j = 0; j < c; j++)
                row[j] = use ? m[j] : 0.0;
            row[c] = use ? 1.0 : 0.0;
            row[c + 1] = count[w * n + k] * (use ? 1.0 : 0.0);
            row[c + 2] = (double)((quality[w * n + k] & reset_bit) * use);
        }
        if (r_last >= 0)
            memset(buf + (s * cap + p0 - keep) * c3, 0, (size_t)((keep + r_last) * c3) * sizeof(double));
    }
    return 0;
}

/* The pooled moments of the P wheelsets with pooled sources at m ticks whose history rows are at[0..m).
 * prow (P,): the wheelset row; psrc (P, smax): source positions in buf (-1: none); pgap (P, smax): m
 * from the wheelset back to the source (> 0: the source is ahead, read gap / speed earlier, at most
 * keep ticks). speed (m,) the ticks' speeds (floored at v_min). Writes mm_out (W, m, C), cnt_out and
 * used_out (W, m) of the P rows; ORs the sources' RESET bits and warmup_bit (pooled count below
 * window_len) into q (W, m) and marks badw (W, m) where no source is in use. */
int ae_vehicle_pool_read(int64_t p_count, int64_t smax, int64_t m, int64_t c, int64_t cap, int64_t keep,
                         const int64_t *prow, const int64_t *psrc, const double *pgap, const int64_t *at,
                         const double *speed, double v_min, double dt, double window_len,
                         int64_t warmup_bit, const double *buf, double *mm_out, double *cnt_out,
                         double *used_out, int64_t *q, uint8_t *badw)
{
    const int64_t c3 = c + 3;
    for (int64_t i = 0; i < p_count; i++) {
        const int64_t w = prow[i];
        for (int64_t k = 0; k < m; k++) {
            const double sp = speed[k];
            const double v = (isnan(sp) || sp >= v_min) ? sp : v_min; /* np.maximum: NaN wins */
            double *acc = mm_out + (w * m + k) * c;
            double used = 0.0, cnt = 0.0;
            int64_t bits = 0;
            int first = 1;
            for (int64_t s = 0; s < smax; s++) {
                const int64_t src = psrc[i * smax + s];
                if (src < 0)
                    continue;
                const double g = pgap[i * smax + s];
                int64_t d = 0;
                if (g > 0.0) {
                    const double dq = rint(g / v / dt);
                    d = (dq >= 0.0 && dq < (double)keep) ? (int64_t)dq : keep; /* min(.., keep) */
                }
                const int64_t pos = at[k] - d;
                if (pos < 0 || pos >= cap)
                    return 2;
                const double *r = buf + (src * cap + pos) * c3;
                if (first) {
                    for (int64_t j = 0; j < c; j++)
                        acc[j] = 0.0 + r[j];
                    used = r[c];
                    cnt = r[c + 1];
                    first = 0;
                } else {
                    for (int64_t j = 0; j < c; j++)
                        acc[j] += r[j];
                    used += r[c];
                    cnt = (r[c + 1] > cnt || isnan(r[c + 1])) ? r[c + 1] : cnt;
                }
                bits |= (int64_t)r[c + 2];
            }
            if (cnt < window_len)
                bits |= warmup_bit;
            q[w * m + k] |= bits;
            if (used == 0.0)
                badw[w * m + k] = 1;
            cnt_out[w * m + k] = cnt;
            used_out[w * m + k] = used;
        }
    }
    return 0;
}

/* The input masks of one block (VehicleEstimator._node_masks_stacked): x (K, n, 6) the nodes' samples
 * (bad ticks zeroed in place), quality (K, n) their Quality bits. A tick is bad where any of its six
 * values is not finite or its quality has missing_bit; a node restarts at its first good tick after a
 * bad one (prev_bad (K,): bad at the last tick of the previous block, updated) and every node at a
 * block reset (blk_reset (n,) uint8, or NULL). ws_nodes (W, 3): the node rows of each wheelset's boxes.
 * Out: restart (K, n) uint8; ws (3, W, n) uint8: bad, held (held_bit), restart of either box. */
int ae_vehicle_node_masks(int64_t k_count, int64_t n, int64_t w_count, double *x, const int64_t *quality,
                          uint8_t *prev_bad, const uint8_t *blk_reset, const int64_t *ws_nodes,
                          int64_t missing_bit, int64_t held_bit, uint8_t *bad, uint8_t *held,
                          uint8_t *restart, uint8_t *ws)
{
    if (k_count < 0 || n < 1 || w_count < 0)
        return 1;
    for (int64_t k = 0; k < k_count; k++) {
        uint8_t prev = prev_bad[k];
        for (int64_t t = 0; t < n; t++) {
            double *v = x + (k * n + t) * 6;
            const int64_t qb = quality[k * n + t];
            uint8_t b = (qb & missing_bit) != 0;
            for (int j = 0; j < 6; j++)
                b |= !isfinite(v[j]);
            if (b)
                for (int j = 0; j < 6; j++)
                    v[j] = 0.0;
            bad[k * n + t] = b;
            held[k * n + t] = (qb & held_bit) != 0;
            restart[k * n + t] = (uint8_t)((prev && !b) || (blk_reset != NULL && blk_reset[t]));
            prev = b;
        }
        prev_bad[k] = prev;
    }
    const uint8_t *planes[3] = {bad, held, restart};
    for (int p = 0; p < 3; p++)
        for (int64_t i = 0; i < w_count; i++) {
            const uint8_t *a = planes[p] + ws_nodes[i * 3] * n;
            const uint8_t *b = planes[p] + ws_nodes[i * 3 + 1] * n;
            const uint8_t *c = planes[p] + ws_nodes[i * 3 + 2] * n;
            uint8_t *o = ws + (p * w_count + i) * n;
            for (int64_t t = 0; t < n; t++)
                o[t] = a[t] | b[t] | c[t];
        }
    return 0;
}
