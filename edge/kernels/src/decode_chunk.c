/* The fused decode of a live chunk (BatchDecoder._decode_fused in edge/decode/batch.py): one call
 * that chains the kernels of decode.c as the step-by-step compiled path calls them one by one --
 * lookup, timeline test, grouping, checks, samples, the scatter into arrival order, staleness and
 * the plausibility gate -- on the decoder's persistent scratch arrays (context slots in
 * decode_chunk.h). The kernels are the same functions, so the arithmetic is the same code.
 *
 * Nothing here changes the decoder's Python state: the verdicts, counts and the state after the
 * chunk land in the report and scratch arrays, and Python applies them in the reference's order.
 * Whenever the chunk needs a Python step the kernels do not make (a frame off the timeline, a time
 * order event, an id decoded frame by frame), the report says C_FALLBACK and Python decodes the
 * chunk the step-by-step way from the start. Status and GNSS frames are left to Python for their
 * counts, health and fix records (BatchDecoder._decode_other); the items of GNSS motion frames
 * (time and speed) are made here too, by the same rule and arithmetic. C_PARTIAL (Python
 * finishes after the samples) is kept for a layout this kernel does not cover. */
#include <math.h>
#include <stdint.h>
#include <string.h>

#include "decode_chunk.h"
#include "kernels.h"

#define P(T, k) ((T *)(intptr_t)ctx[k])

int ae_decode_chunk_slots(void) { return S_N_SLOTS; }

/* buf: the output items, capacity n: ts [0, n), node (int64) [n, 2n), values (n, 6) [2n, 8n),
 * speed [8n, 9n), status (int64) [9n, 10n); the first R_M_F items of each are the result. */
int ae_decode_chunk(const int64_t *ctx, int64_t n, const double *ts, const int64_t *key,
                    const int64_t *flen, const uint8_t *data, int64_t width, const uint8_t *error,
                    const uint8_t *remote, double now, int64_t generation, double *buf) {
    int64_t *ri = P(int64_t, S_REP_I);
    double *rf = P(double, S_REP_F);
    const int64_t nspec = ctx[S_NSPEC], nn = ctx[S_NN];
    for (int k = 0; k < R_ROWS; k++)
        ri[k] = 0;
    ri[R_CODE] = C_FALLBACK;
    if (n <= 0 || n > ctx[S_CAP] || ctx[S_NK] <= 0 || width < 8)
        return 0;
    int64_t out[3];
    double dout[1];

    /* usable frames: not error, not remote (counted as the reference does) */
    uint8_t *usable = P(uint8_t, S_USABLE);
    int64_t n_err = 0, n_rem = 0;
    for (int64_t i = 0; i < n; i++) {
        n_err += error[i] != 0;
        n_rem += remote[i] && !error[i];
        usable[i] = !error[i] && !remote[i];
    }
    ri[R_N_ERR] = n_err;
    ri[R_N_REM] = n_rem;

    /* BatchDecoder._lookup */
    int64_t *pos = P(int64_t, S_POS), *node_code = P(int64_t, S_NODE_CODE);
    uint8_t *known = P(uint8_t, S_KNOWN), *known_len = P(uint8_t, S_KNOWN_LEN);
    uint8_t *crc_ok = P(uint8_t, S_CRC_OK);
    ae_decode_lookup(n, key, flen, data, width, ctx[S_NK], P(int64_t, S_KEYS),
                     P(int64_t, S_SPEC_LEN), P(int64_t, S_SPEC_NODE), P(int64_t, S_SPEC_CRC0),
                     P(uint8_t, S_CRC_TABLE), ctx[S_CRC_XOROUT], pos, known, known_len, node_code,
                     crc_ok);

    /* BatchDecoder._timeline: only the fast case (every frame on the timeline) */
    const double *tl_prm = P(double, S_TL_PRM);
    ae_decode_timeline(n, usable, known_len, ts, crc_ok, now, tl_prm[0], tl_prm[1], dout, out);
    if (!out[0])
        return 0;
    ri[R_TL_K] = out[1];
    rf[0] = dout[0];
    uint8_t *tl_ok = P(uint8_t, S_TL_OK);
    int64_t *gen = P(int64_t, S_GEN);
    for (int64_t i = 0; i < n; i++) {
        tl_ok[i] = 1;
        gen[i] = generation;
    }

    /* grouping by id; an id the per-frame decoder decodes (rare) needs Python */
    int64_t *s_idx = P(int64_t, S_S_IDX);
    ae_decode_group(n, usable, known, pos, nspec, P(uint8_t, S_VEC), P(int64_t, S_COUNT), s_idx,
                    P(int64_t, S_RARE), P(int64_t, S_UNK), out);
    int64_t n_s = out[0];
    ri[R_N_S] = n_s;
    ri[R_N_R] = out[1];
    ri[R_N_U] = out[2];
    if (out[1])
        return 0;

    /* the ids' carried state, as _StackedTables.decode_compiled packs it */
    const double *ids = P(double, S_IDSTATE);
    double *last_ts = P(double, S_LAST_TS), *prev_c_ts = P(double, S_PREV_C_TS);
    int64_t *st_gen = P(int64_t, S_ST_GEN), *prev_c = P(int64_t, S_PREV_C);
    for (int64_t r = 0; r < nspec; r++) { /* NaN: None in the _IdState */
        double lt = ids[r * 4], lc = ids[r * 4 + 2];
        last_ts[r] = isnan(lt) ? -INFINITY : lt;
        st_gen[r] = (int64_t)ids[r * 4 + 1];
        prev_c[r] = isnan(lc) ? -1 : (int64_t)lc;
        prev_c_ts[r] = isnan(lc) ? 0.0 : ids[r * 4 + 3];
    }

    /* checks */
    uint8_t *present = P(uint8_t, S_PRESENT), *has_last = P(uint8_t, S_HAS_LAST);
    int64_t *cnt = P(int64_t, S_CNT), *last_c = P(int64_t, S_LAST_C);
    double *last_t = P(double, S_LAST_T);
    int64_t *o_idx = P(int64_t, S_O_IDX), *o_p = P(int64_t, S_O_P);
    double *o_t = P(double, S_O_T);
    uint64_t *o_words = P(uint64_t, S_O_WORDS);
    const uint8_t *has_c = P(uint8_t, S_HAS_C);
    const uint64_t *c_shift = P(uint64_t, S_C_SHIFT), *c_mask = P(uint64_t, S_C_MASK);
    const int64_t *c_half = P(int64_t, S_C_HALF), *c_full = P(int64_t, S_C_FULL);
    int64_t cout[3];
    ae_decode_checks(n_s, s_idx, ts, flen, data, width, known, pos, crc_ok, tl_ok, gen, nspec,
                     P(uint8_t, S_VEC), P(int64_t, S_LENGTH), P(double, S_TIMEOUT), has_c, c_shift,
                     c_mask, c_half, c_full, last_ts, st_gen, prev_c, prev_c_ts, present, cnt,
                     has_last, last_t, last_c, P(uint8_t, S_KEEP), o_idx, o_t, o_words, o_p, dout,
                     cout);
    if (cout[0] == 1)
        return 0;
    if (cout[0] == 2) {
        ri[R_CODE] = C_NO_VEC;
        return 0;
    }
    int64_t m = cout[1];
    ri[R_M] = m;
    rf[1] = dout[0];
    int64_t any_cnt = 0;
    int64_t *rows = ri + R_ROWS;
    for (int64_t r = 0; r < nspec; r++) {
        int64_t *row = rows + r * 10;
        row[0] = present[r];
        row[1] = has_last[r];
        row[2] = has_last[r] ? last_c[r] : 0;
        for (int k = 0; k < 6; k++) {
            row[3 + k] = cnt[r * 6 + k];
            if (cnt[r * 6 + k])
                any_cnt |= (int64_t)1 << k;
        }
        row[9] = 0;
        rf[2 + r] = has_last[r] ? last_t[r] : 0.0;
    }
    ri[R_ANY_CNT] = any_cnt;

    /* the kept frames: samples apart from the others (status, GNSS), each in the kept order */
    const uint8_t *sample = P(uint8_t, S_SAMPLE), *motion = P(uint8_t, S_MOTION);
    int64_t *sm_idx = P(int64_t, S_SM_IDX), *sm_p = P(int64_t, S_SM_P);
    double *sm_t = P(double, S_SM_T);
    uint64_t *sm_words = P(uint64_t, S_SM_WORDS);
    int64_t *ot_idx = P(int64_t, S_OT_IDX), *ot_p = P(int64_t, S_OT_P);
    double *ot_t = P(double, S_OT_T);
    uint64_t *ot_words = P(uint64_t, S_OT_WORDS);
    int64_t ms = 0, mo = 0;
    int any_motion = 0, partial = 0;
    for (int64_t j = 0; j < m; j++) {
        int64_t r = o_p[j];
        if (sample[r]) {
            sm_idx[ms] = o_idx[j];
            sm_t[ms] = o_t[j];
            sm_words[ms] = o_words[j];
            sm_p[ms] = r;
            ms++;
        } else {
            ot_idx[mo] = o_idx[j];
            ot_t[mo] = o_t[j];
            ot_words[mo] = o_words[j];
            ot_p[mo] = r;
            mo++;
            any_motion |= motion[r] != 0;
            partial |= motion[r] == 2; /* a motion layout without a table here */
        }
    }
    ri[R_MS] = ms;
    ri[R_MO] = mo;

    /* samples (_StackedTables._samples_compiled) */
    const int64_t w = ctx[S_W];
    int64_t *per_nan = P(int64_t, S_PER_NAN), *per_rng = P(int64_t, S_PER_RNG);
    int64_t *acc = P(int64_t, S_ACC);
    memset(per_nan, 0, (size_t)(nspec * w) * sizeof(int64_t));
    memset(per_rng, 0, (size_t)(nspec * w) * sizeof(int64_t));
    memset(acc, 0, (size_t)nspec * sizeof(int64_t));
    double *vals = P(double, S_VALS);
    uint8_t *any_ok = P(uint8_t, S_ANY_OK);
    int64_t *sm_status = P(int64_t, S_SM_STATUS), *sm_counter = P(int64_t, S_SM_COUNTER);
    if (ms) {
        ae_decode_samples(ms, sm_words, sm_p, w, P(uint64_t, S_SHIFT), P(uint64_t, S_MASK),
                          P(uint8_t, S_SIGNED), P(int64_t, S_HALF), P(int64_t, S_FULL),
                          P(double, S_SCALE), P(double, S_OFFSET), P(double, S_LO),
                          P(double, S_HI), P(double, S_SI), P(int64_t, S_COL), P(uint8_t, S_VALID),
                          P(uint8_t, S_HAS_S), P(uint64_t, S_S_SHIFT), P(uint64_t, S_S_MASK),
                          P(int64_t, S_S_HALF), P(int64_t, S_S_FULL), has_c, c_shift, c_mask,
                          c_half, c_full, vals, any_ok, per_nan, per_rng, acc, sm_status,
                          sm_counter, out);
        ri[R_BAD] = out[0];
    }
    for (int64_t r = 0; r < nspec; r++)
        rows[r * 10 + 9] = acc[r];
    if (partial) {
        ri[R_CODE] = C_PARTIAL;
        return 0;
    }
    /* GNSS frames (BatchDecoder._decode_other): the checked fields' values (ot_f, (mo, S_MOT_W))
     * and whether one is out of its range (ot_bad: the frame is dropped); a GNSS motion frame in
     * range is an item, with the speed where the fix mode is at least 2 */
    double *ot_speed = P(double, S_OT_SPEED), *ot_f = P(double, S_OT_F);
    uint8_t *ot_item = P(uint8_t, S_OT_ITEM), *ot_bad = P(uint8_t, S_OT_BAD);
    {
        const int64_t mw = ctx[S_MOT_W];
        const int64_t *nf = P(int64_t, S_MOT_NF), *fmode = P(int64_t, S_MOT_MODE);
        const int64_t *fspeed = P(int64_t, S_MOT_SPEED);
        const uint64_t *fshift = P(uint64_t, S_MOT_SHIFT), *fmask = P(uint64_t, S_MOT_MASK);
        const int64_t *fhalf = P(int64_t, S_MOT_HALF), *ffull = P(int64_t, S_MOT_FULL);
        const double *fscale = P(double, S_MOT_SCALE), *foff = P(double, S_MOT_OFFSET);
        const double *flo = P(double, S_MOT_LO), *fhi = P(double, S_MOT_HI);
        for (int64_t k = 0; k < mo; k++) {
            int64_t r = ot_p[k];
            ot_item[k] = 0;
            ot_bad[k] = 0;
            if (!nf[r])
                continue;
            int bad = 0;
            double mode_v = 0.0, speed_v = NAN;
            for (int64_t f = 0; f < nf[r]; f++) {
                int64_t c = r * mw + f;
                int64_t raw = (int64_t)((ot_words[k] >> fshift[c]) & fmask[c]);
                if (fhalf[c] > 0 && raw >= fhalf[c])
                    raw -= ffull[c];
                double v = (double)raw * fscale[c] + foff[c];
                ot_f[k * mw + f] = v;
                if (isnan(v) || v < flo[c] || v > fhi[c])
                    bad = 1;
                if (f == fmode[r])
                    mode_v = v;
                if (f == fspeed[r])
                    speed_v = v;
            }
            ot_bad[k] = (uint8_t)bad;
            if (bad || !motion[r])
                continue;
            ot_item[k] = 1;
            int64_t mode = fmode[r] >= 0 ? (int64_t)mode_v : 0;
            ot_speed[k] = mode >= 2 && fspeed[r] >= 0 ? speed_v : NAN;
        }
    }
    ri[R_MOTION] = any_motion;
    ri[R_CODE] = C_DONE;
    if (!ms && !any_motion)
        return 0; /* no piece: BatchDecoder._assemble gives the empty result, no staleness, no gate */

    /* BatchDecoder._assemble: the sample items with a good value in arrival order */
    int64_t *place = P(int64_t, S_PLACE), *a_counter = P(int64_t, S_A_COUNTER);
    const int64_t *row_node = P(int64_t, S_ROW_NODE);
    double *o_ts = buf, *o_vals = buf + 2 * n, *o_speed = buf + 8 * n;
    int64_t *o_node = (int64_t *)(buf + n), *o_status = (int64_t *)(buf + 9 * n);
    for (int64_t i = 0; i < n; i++)
        place[i] = -1;
    for (int64_t j = 0; j < ms; j++)
        if (any_ok[j])
            place[sm_idx[j]] = j;
    if (any_motion)
        for (int64_t k = 0; k < mo; k++)
            if (ot_item[k])
                place[ot_idx[k]] = -2 - k;
    int64_t ma = 0;
    for (int64_t i = 0; i < n; i++) {
        int64_t j = place[i];
        if (j == -1)
            continue;
        if (j < 0) { /* a GNSS motion item */
            int64_t k = -2 - j;
            o_ts[ma] = ot_t[k];
            o_node[ma] = -1;
            for (int c = 0; c < 6; c++)
                o_vals[ma * 6 + c] = NAN;
            o_speed[ma] = ot_speed[k];
            o_status[ma] = 0;
            a_counter[ma] = -1;
            ma++;
            continue;
        }
        o_ts[ma] = sm_t[j];
        o_node[ma] = row_node[sm_p[j]];
        memcpy(o_vals + ma * 6, vals + j * 6, 6 * sizeof(double));
        o_speed[ma] = NAN;
        o_status[ma] = sm_status[j];
        a_counter[ma] = sm_counter[j];
        ma++;
    }
    ri[R_M_A] = ma;

    /* BatchDecoder._staleness */
    uint8_t *st_seen = P(uint8_t, S_ST_SEEN);
    int64_t *st_per = P(int64_t, S_ST_PER);
    double *st_last = P(double, S_ST_LAST);
    ae_decode_staleness(ma, o_ts, o_node, nn, st_last, P(double, S_ST_TIMEOUT), st_seen, st_per);
    int64_t *nodes = rows + nspec * 10;
    for (int64_t q = 0; q < nn; q++) {
        nodes[q * 2] = st_seen[q];
        nodes[q * 2 + 1] = st_per[q];
        rf[2 + nspec + q] = st_last[q];
    }

    /* PlausibilityGate.check_arrays (the compiled form), the values checked in place */
    int64_t mf = ma;
    if (ctx[S_GATE_ON] && ma > 0) {
        const int64_t *g = ctx + S_G0;
        int64_t gnn = g[0];
        memset((void *)(intptr_t)g[21], 0, (size_t)(gnn * 6)); /* touched */
        memset((void *)(intptr_t)g[25], 0, (size_t)gnn); /* yaw_upd */
        memset((void *)(intptr_t)g[26], 0, (size_t)(gnn * 6) * sizeof(int64_t)); /* per */
        memset((void *)(intptr_t)g[27], 0, (size_t)gnn * sizeof(int64_t)); /* rebased */
        int64_t *g_out = (int64_t *)(intptr_t)g[28];
        g_out[0] = 0;
        uint8_t *keep = P(uint8_t, S_G_KEEP);
#define GP(T, k) ((T *)(intptr_t)g[k])
        ae_plaus_check(ma, o_ts, o_node, o_vals, o_status, a_counter, o_vals, keep, gnn,
                       GP(double, 1), GP(double, 2), GP(double, 3), GP(uint8_t, 4), GP(double, 5),
                       GP(uint8_t, 6), GP(int64_t, 7), g[8], GP(int64_t, 9), g[10], GP(double, 11),
                       GP(double, 12), GP(int64_t, 13), GP(uint8_t, 14), GP(double, 15),
                       GP(double, 16), GP(uint8_t, 17), GP(double, 18), GP(double, 19),
                       GP(int64_t, 20), GP(uint8_t, 21), GP(uint8_t, 22), GP(double, 23),
                       GP(double, 24), GP(uint8_t, 25), GP(int64_t, 26), GP(int64_t, 27), g_out);
#undef GP
        ri[R_FLAGGED] = g_out[0];
        const int64_t *rebased = (const int64_t *)(intptr_t)g[27];
        for (int64_t q = 0; q < gnn; q++)
            ri[R_REBASED] += rebased[q];
        mf = 0;
        for (int64_t k = 0; k < ma; k++) {
            if (!keep[k])
                continue;
            if (mf != k) {
                o_ts[mf] = o_ts[k];
                o_node[mf] = o_node[k];
                memmove(o_vals + mf * 6, o_vals + k * 6, 6 * sizeof(double));
                o_speed[mf] = o_speed[k];
                o_status[mf] = o_status[k];
            }
            mf++;
        }
    }
    ri[R_M_F] = mf;
    return 0;
}
