/* Compiled kernels of the stacked (live-sized) decode and plausibility gate:
 * edge/decode/batch.py (BatchDecoder._lookup, _StackedTables._samples) and
 * edge/decode/plausibility.py (PlausibilityGate._check_stacked). Each computes what its numpy
 * reference computes, element by element in the same operation order; the state (the gradient
 * references, the last yaw rate per node) is passed in and out in caller-owned arrays. */
#include <math.h>
#include <stdint.h>

#include "kernels.h"

/* BatchDecoder._lookup: per frame, the position of its key in the sorted keys (numpy's
 * searchsorted, left side, clipped to the last), known id, known with the DBC length, the
 * timeline node code and the CRC verdict (1 where the id has no CRC). data: (n, width) uint8. */
int ae_decode_lookup(int64_t n, const int64_t *key, const int64_t *length, const uint8_t *data,
                     int64_t width, int64_t nk, const int64_t *keys, const int64_t *spec_len,
                     const int64_t *spec_node, const int64_t *spec_crc0, const uint8_t *crc_table,
                     int64_t crc_xorout, int64_t *pos, uint8_t *known, uint8_t *known_len,
                     int64_t *node_code, uint8_t *crc_ok) {
    for (int64_t i = 0; i < n; i++) {
        int64_t k = key[i], lo = 0, hi = nk;
        while (lo < hi) { /* the first position with keys[pos] >= k */
            int64_t mid = lo + (hi - lo) / 2;
            if (keys[mid] < k)
                lo = mid + 1;
            else
                hi = mid;
        }
        int64_t p = lo < nk - 1 ? lo : nk - 1;
        int kn = keys[p] == k;
        pos[i] = p;
        known[i] = (uint8_t)kn;
        known_len[i] = (uint8_t)(kn && length[i] == spec_len[p]);
        node_code[i] = spec_node[p];
        crc_ok[i] = 1;
        if (kn && spec_crc0[p] >= 0) {
            const uint8_t *b = data + i * width;
            uint8_t crc = crc_table[(uint8_t)spec_crc0[p] ^ b[0]];
            for (int c = 1; c < 7; c++)
                crc = crc_table[crc ^ b[c]];
            crc_ok[i] = (uint8_t)((uint8_t)(crc ^ (uint8_t)crc_xorout) == b[7]);
        }
    }
    return 0;
}

/* _StackedTables._samples: every channel of every sample frame (words: the payloads as u64, p:
 * the frame's layout row). Tables are (nspec, w). Outputs: vals (m, 6) NaN where no good value,
 * any_ok (m), per-cell NaN / out-of-range counts (nspec * w, added to), accepted per row
 * (nspec, added to), status (m, 0 where the row has none) and counter (m, -1 where none);
 * out[0]: the number of bad cells. */
int ae_decode_samples(int64_t m, const uint64_t *words, const int64_t *p, int64_t w,
                      const uint64_t *shift, const uint64_t *mask, const uint8_t *is_signed,
                      const int64_t *half, const int64_t *full, const double *scale,
                      const double *offset, const double *lo, const double *hi, const double *si,
                      const int64_t *col, const uint8_t *valid, const uint8_t *has_s,
                      const uint64_t *s_shift, const uint64_t *s_mask, const int64_t *s_half,
                      const int64_t *s_full, const uint8_t *has_c, const uint64_t *c_shift,
                      const uint64_t *c_mask, const int64_t *c_half, const int64_t *c_full,
                      double *vals, uint8_t *any_ok, int64_t *per_nan, int64_t *per_rng,
                      int64_t *acc, int64_t *status, int64_t *counter, int64_t *out) {
    int64_t bad = 0;
    for (int64_t i = 0; i < m; i++) {
        uint64_t word = words[i];
        int64_t r = p[i];
        double *row = vals + i * 6;
        for (int c = 0; c < 6; c++)
            row[c] = NAN;
        int ok = 0;
        for (int64_t j = 0; j < w; j++) {
            int64_t cell = r * w + j;
            int64_t raw = (int64_t)((word >> shift[cell]) & mask[cell]);
            if (is_signed[cell] && raw >= half[cell])
                raw = raw - full[cell];
            double phys = (double)raw * scale[cell] + offset[cell];
            int is_nan = isnan(phys);
            int is_rng = !is_nan && (phys < lo[cell] || phys > hi[cell]);
            if (is_nan) {
                per_nan[cell] += 1;
                bad++;
            } else if (is_rng) {
                per_rng[cell] += 1;
                bad++;
            } else if (valid[cell]) {
                row[col[cell]] = phys * si[cell];
                ok = 1;
            }
        }
        any_ok[i] = (uint8_t)ok;
        if (ok)
            acc[r] += 1;
        int64_t st = 0, cn = -1;
        if (has_s[r]) {
            st = (int64_t)((word >> s_shift[r]) & s_mask[r]);
            if (s_half[r] > 0 && st >= s_half[r])
                st -= s_full[r];
        }
        if (has_c[r]) {
            cn = (int64_t)((word >> c_shift[r]) & c_mask[r]);
            if (c_half[r] > 0 && cn >= c_half[r])
                cn -= c_full[r];
        }
        status[i] = st;
        counter[i] = cn;
    }
    out[0] = bad;
    return 0;
}

/* ------------------------------------------------------------------ plausibility gate */

/* Python's max(a, b) of two floats: b if b > a else a */
static double py_max(double a, double b) { return b > a ? b : a; }

static int64_t py_mod16(int64_t a) {
    int64_t r = a % 16;
    return r < 0 ? r + 16 : r;
}

/* PlausibilityGate._check_stacked over m items in arrival order (node -1: a GNSS item, left
 * alone). values_out: a copy of the values, flagged samples set to NaN here; keep (m).
 * Per-node tables (nn, 6): sat_lo, sat_hi, need (the gyro columns of the node's yaw rate), coef;
 * has_yaw (nn), peers (nn, kmax) with -1 padding; limit, rate (6); yaw_cols (ny) in order.
 * prm: step, gradient_gap, yaw_rate_tolerance, consistency_age. iprm: min_peers, fault_mask,
 * accel_saturated_mask, gyro_saturated_mask.
 * State per node channel (nn * 6): g_has_ref, g_ref, g_ref_t, g_has_rej, g_rej, g_rej_t, g_rej_c,
 * g_touched (set here where a sample went through the rule); per node: yaw_has, yaw_t, yaw_v,
 * yaw_upd (set where a valid yaw rate was seen). Counts: per (nn, 6) by reason code 1..5,
 * rebased (nn); out[0]: samples flagged. */
int ae_plaus_check(int64_t m, const double *ts, const int64_t *node, const double *values,
                   const int64_t *status, const int64_t *counter, double *values_out,
                   uint8_t *keep, int64_t nn, const double *sat_lo, const double *sat_hi,
                   const double *limit, const uint8_t *need, const double *coef,
                   const uint8_t *has_yaw, const int64_t *peers, int64_t kmax,
                   const int64_t *yaw_cols, int64_t ny, const double *rate, const double *prm,
                   const int64_t *iprm, uint8_t *g_has_ref, double *g_ref, double *g_ref_t,
                   uint8_t *g_has_rej, double *g_rej, double *g_rej_t, int64_t *g_rej_c,
                   uint8_t *g_touched, uint8_t *yaw_has, double *yaw_t, double *yaw_v,
                   uint8_t *yaw_upd, int64_t *per, int64_t *rebased, int64_t *out) {
    (void)nn; /* the node count sizes the caller's arrays; the loops run over m items */
    const double step = prm[0], gap = prm[1], tol = prm[2], age = prm[3];
    const int64_t min_peers = iprm[0], fault_mask = iprm[1], acc_mask = iprm[2],
                  gyr_mask = iprm[3];
    int64_t flagged = 0;
    for (int64_t i = 0; i < m; i++) {
        const double *v = values + i * 6;
        double *vo = values_out + i * 6;
        int64_t q = node[i];
        keep[i] = 1;
        if (q < 0)
            continue;
        int8_t reason[6];
        int present[6], had = 0;
        int64_t st = status[i];
        for (int c = 0; c < 6; c++) {
            double x = v[c];
            present[c] = !isnan(x);
            had |= present[c];
            int r = 0;
            if (x <= sat_lo[q * 6 + c] || x >= sat_hi[q * 6 + c])
                r = 2;
            else if (fabs(x) > limit[c])
                r = 3;
            if (st) {
                if (c < 3 && (st & acc_mask))
                    r = 2;
                if (c >= 3 && (st & gyr_mask))
                    r = 2;
                if (st & fault_mask)
                    r = 1;
            }
            reason[c] = (int8_t)(present[c] ? r : 0);
        }
        /* consistency: the yaw rate from samples that passed the status and value checks */
        if (has_yaw[q]) {
            int ok = 1;
            for (int c = 0; c < 6; c++)
                if (need[q * 6 + c] && !(present[c] && reason[c] == 0))
                    ok = 0;
            if (ok) {
                double yaw = 0.0;
                for (int64_t k = 0; k < ny; k++) {
                    int64_t c = yaw_cols[k];
                    yaw = yaw + (need[q * 6 + c] ? coef[q * 6 + c] * v[c] : 0.0);
                }
                double t = ts[i];
                int64_t fresh = 0, dis = 0;
                for (int64_t k = 0; k < kmax; k++) {
                    int64_t pq = peers[q * kmax + k];
                    if (pq < 0 || !yaw_has[pq] || isnan(yaw_t[pq]))
                        continue;
                    if (t - yaw_t[pq] <= age) {
                        fresh++;
                        if (fabs(yaw - yaw_v[pq]) > tol)
                            dis++;
                    }
                }
                if (fresh >= min_peers && dis == fresh)
                    for (int c = 0; c < 6; c++)
                        if (need[q * 6 + c])
                            reason[c] = 4;
                yaw_has[q] = 1;
                yaw_upd[q] = 1;
                yaw_t[q] = t;
                yaw_v[q] = yaw;
            }
        }
        /* gradient, per node channel, over what is left (_grad_step) */
        double t = ts[i];
        int64_t cnt = counter[i];
        for (int c = 0; c < 6; c++) {
            if (!present[c] || reason[c])
                continue;
            int64_t g = q * 6 + c;
            double x = v[c];
            double rt = rate[c];
            g_touched[g] = 1;
            if (!g_has_ref[g] || t - g_ref_t[g] > gap ||
                fabs(x - g_ref[g]) <= rt * py_max(t - g_ref_t[g], step)) {
                g_has_ref[g] = 1;
                g_ref[g] = x;
                g_ref_t[g] = t;
                g_has_rej[g] = 0;
                continue;
            }
            if (g_has_rej[g] && t - g_rej_t[g] <= gap &&
                fabs(x - g_rej[g]) <= rt * py_max(t - g_rej_t[g], step)) {
                int next;
                if (cnt >= 0 && g_rej_c[g] >= 0)
                    next = py_mod16(cnt - g_rej_c[g]) == 1;
                else
                    next = t - g_rej_t[g] >= 0.5 * step;
                if (next) {
                    g_ref[g] = x;
                    g_ref_t[g] = t;
                    g_has_rej[g] = 0;
                    rebased[q] += 1;
                    continue;
                }
            }
            g_has_rej[g] = 1;
            g_rej[g] = x;
            g_rej_t[g] = t;
            g_rej_c[g] = cnt;
            reason[c] = 5;
        }
        int left = 0;
        for (int c = 0; c < 6; c++) {
            if (reason[c]) {
                per[q * 6 + reason[c]] += 1;
                flagged++;
                vo[c] = NAN;
            }
            left |= !isnan(vo[c]);
        }
        keep[i] = (uint8_t)!(had && !left);
    }
    out[0] = flagged;
    return 0;
}

/* ------------------------------------------------------------------ stacked checks */

/* BatchDecoder.decode's grouping, for a stacked chunk: the usable frames (not error, not remote)
 * of known ids with a vectorisable layout (vec[pos]) grouped by their row pos (= key order, as the
 * stable sort by key gives them; arrival order within) into s_idx; the usable frames of known
 * other ids (rare) and of unknown ids (unk) in arrival order. count: scratch (nspec + 1).
 * out: [frames in s_idx, rare, unk]. */
int ae_decode_group(int64_t n, const uint8_t *usable, const uint8_t *known, const int64_t *pos,
                    int64_t nspec, const uint8_t *vec, int64_t *count, int64_t *s_idx,
                    int64_t *rare, int64_t *unk, int64_t *out) {
    int64_t n_r = 0, n_u = 0;
    for (int64_t r = 0; r <= nspec; r++)
        count[r] = 0;
    for (int64_t i = 0; i < n; i++) {
        if (!usable[i])
            continue;
        if (!known[i])
            unk[n_u++] = i;
        else if (!vec[pos[i]])
            rare[n_r++] = i;
        else
            count[pos[i] + 1]++;
    }
    for (int64_t r = 0; r < nspec; r++)
        count[r + 1] += count[r];
    for (int64_t i = 0; i < n; i++)
        if (usable[i] && known[i] && vec[pos[i]])
            s_idx[count[pos[i]]++] = i;
    out[0] = nspec ? count[nspec - 1] : 0;
    out[1] = n_r;
    out[2] = n_u;
    return 0;
}

/* the first 8 payload bytes as a little-endian u64 (the reference's "<u8" view) */
static uint64_t word_le(const uint8_t *b) {
    uint64_t w = 0;
    for (int k = 7; k >= 0; k--)
        w = (w << 8) | b[k];
    return w;
}

/* _StackedTables.decode up to the sample decoding: the chunk's frames s_idx (ns arrival indices,
 * grouped by id, arrival order within; ae_decode_group) read from the chunk's arrays (ts, length,
 * data: (n, width) uint8) and the per-frame verdicts of the lookup and timeline (known, pos,
 * crc_ok, tl_ok, gen), with the per-row tables (nspec: vec, length, timeout, has_c, c_shift,
 * c_mask, c_half, c_full) and the ids' carried state per row (last_ts, -inf: none; st_gen; prev_c,
 * -1: none; prev_c_ts).
 * Returns in out[0]: 0 done, 1 a time-order event (nothing counted: the caller takes the per-id
 * path), 2 no frame of a vectorisable id; out[1]: frames kept (o_idx, o_t, o_words, o_p), out[2]:
 * 1 if any kept, with tmax in dout[0]. Per row (nspec): present, cnt (6 per row: dlc, bad_timestamp,
 * crc, counter_jump, lost_frames, counter_repeat), has_last with last_t and last_c (the state after
 * the chunk, before the repeats are dropped). Scratch: keep (ns). */
int ae_decode_checks(int64_t ns, const int64_t *s_idx, const double *ts, const int64_t *flen,
                     const uint8_t *data, int64_t width, const uint8_t *known, const int64_t *pos,
                     const uint8_t *crc_ok, const uint8_t *tl_ok, const int64_t *gen,
                     int64_t nspec, const uint8_t *vec, const int64_t *length,
                     const double *timeout, const uint8_t *has_c, const uint64_t *c_shift,
                     const uint64_t *c_mask, const int64_t *c_half, const int64_t *c_full,
                     const double *last_ts, const int64_t *st_gen, const int64_t *prev_c,
                     const double *prev_c_ts, uint8_t *present, int64_t *cnt, uint8_t *has_last,
                     double *last_t, int64_t *last_c, uint8_t *keep, int64_t *o_idx,
                     double *o_t, uint64_t *o_words, int64_t *o_p, double *dout, int64_t *out) {
    for (int64_t r = 0; r < nspec; r++) {
        present[r] = 0;
        has_last[r] = 0;
        for (int k = 0; k < 6; k++)
            cnt[r * 6 + k] = 0;
    }
    out[0] = out[1] = out[2] = 0;
    /* pass 1: the time order of the kept frames (nothing is written before it is known) */
    int64_t n_v = 0, prev_r = -1;
    double prev_t = 0.0;
    for (int64_t j = 0; j < ns; j++) {
        int64_t i = s_idx[j], r = pos[i];
        keep[j] = 0;
        if (!known[i] || !vec[r])
            continue;
        n_v++;
        double t = ts[i];
        int ok = flen[i] == length[r] && isfinite(t) && crc_ok[i] && tl_ok[i];
        if (!ok)
            continue;
        keep[j] = 1;
        if (gen[i] != st_gen[r])
            return out[0] = 1, 0;
        if (r != prev_r) {
            if (t < last_ts[r])
                return out[0] = 1, 0;
        } else if (t < prev_t) {
            return out[0] = 1, 0;
        }
        prev_r = r;
        prev_t = t;
    }
    if (n_v == 0)
        return out[0] = 2, 0;
    /* pass 2: counts, counters, the state after the chunk and the frames kept */
    int64_t m = 0, pr = -1, pc = 0;
    double pt = 0.0, tmax = -INFINITY;
    for (int64_t j = 0; j < ns; j++) {
        int64_t i = s_idx[j], r = pos[i];
        if (!known[i] || !vec[r])
            continue;
        present[r] = 1;
        double t = ts[i];
        if (!keep[j]) {
            if (flen[i] != length[r])
                cnt[r * 6 + 0]++;
            else if (!isfinite(t))
                cnt[r * 6 + 1]++;
            else if (!crc_ok[i])
                cnt[r * 6 + 2]++;
            continue; /* (a frame-time rejection is counted by the timeline guard) */
        }
        uint64_t w = word_le(data + i * width);
        int first = r != pr;
        int drop = 0;
        has_last[r] = 1;
        last_t[r] = t;
        if (has_c[r]) {
            int64_t c = (int64_t)((w >> c_shift[r]) & c_mask[r]);
            if (c_half[r] > 0 && c >= c_half[r])
                c -= c_full[r];
            int64_t step;
            int resync;
            if (first) {
                step = c - prev_c[r];
                resync = !(prev_c[r] >= 0) || t - prev_c_ts[r] > timeout[r];
            } else {
                step = c - pc;
                resync = t - pt > timeout[r];
            }
            step = py_mod16(step);
            if (!resync && step > 1) {
                cnt[r * 6 + 3]++;
                cnt[r * 6 + 4] += step - 1;
            }
            if (!resync && step == 0) {
                cnt[r * 6 + 5]++;
                drop = 1;
            }
            last_c[r] = c;
            pc = c;
        }
        pr = r;
        pt = t;
        if (drop)
            continue;
        o_idx[m] = i;
        o_t[m] = t;
        o_words[m] = w;
        o_p[m] = r;
        if (t > tmax)
            tmax = t;
        m++;
    }
    out[1] = m;
    out[2] = m > 0;
    dout[0] = tmax;
    return 0;
}

/* ------------------------------------------------------------------ time guards */

/* BatchDecoder._timeline's fast test (TimelineGuard.fast_ok over the frames that reach the guard:
 * usable, known id and length, finite time, CRC good; arrival order): out[0] 1 when every such
 * frame lies within [running max - lag, running max + lead] of the timeline (``now``, NaN: none
 * yet, then the first frame), out[1] how many there are; dout[0] their largest time. */
int ae_decode_timeline(int64_t n, const uint8_t *usable, const uint8_t *known_len, const double *ts,
                       const uint8_t *crc_ok, double now, double lag, double lead, double *dout,
                       int64_t *out) {
    int64_t k = 0;
    int ok = 1;
    double run = now, top = -INFINITY;
    for (int64_t i = 0; i < n; i++) {
        double t = ts[i];
        if (!usable[i] || !known_len[i] || !isfinite(t) || !crc_ok[i])
            continue;
        if (k == 0 && isnan(run))
            run = t;
        if (!(t >= run - lag && t <= run + lead))
            ok = 0;
        if (t > run)
            run = t;
        if (t > top)
            top = t;
        k++;
    }
    out[0] = ok;
    out[1] = k;
    dout[0] = top;
    return 0;
}

/* BatchDecoder._staleness: per node (items' node -1: GNSS, skipped), the gaps between successive
 * items longer than the node's timeout, the first against the node's last item before (last, NaN:
 * none). last is updated, seen set for the nodes that had an item, per counts the gaps. */
int ae_decode_staleness(int64_t m, const double *ts, const int64_t *node, int64_t nn, double *last,
                        const double *timeout, uint8_t *seen, int64_t *per) {
    for (int64_t q = 0; q < nn; q++) {
        seen[q] = 0;
        per[q] = 0;
    }
    for (int64_t i = 0; i < m; i++) {
        int64_t q = node[i];
        if (q < 0 || q >= nn)
            continue;
        double t = ts[i];
        if (t - last[q] > timeout[q])
            per[q]++;
        last[q] = t;
        seen[q] = 1;
    }
    return 0;
}
