/* The fused chunk decode (decode_chunk.c): the kernels of decode.c it chains, and the slots of its
 * context array. The context is an int64 array owned by BatchDecoder (edge/decode/batch.py,
 * _FusedChunk): each slot holds an array address or an integer; the Python side lists the same
 * slot names in the same order (_FusedChunk.SLOTS) and the tests check that both agree
 * (ae_decode_chunk_slots). */
#ifndef ADHESION_EDGE_DECODE_CHUNK_H
#define ADHESION_EDGE_DECODE_CHUNK_H

#include <stdint.h>

int ae_decode_lookup(int64_t n, const int64_t *key, const int64_t *length, const uint8_t *data,
                     int64_t width, int64_t nk, const int64_t *keys, const int64_t *spec_len,
                     const int64_t *spec_node, const int64_t *spec_crc0, const uint8_t *crc_table,
                     int64_t crc_xorout, int64_t *pos, uint8_t *known, uint8_t *known_len,
                     int64_t *node_code, uint8_t *crc_ok);
int ae_decode_timeline(int64_t n, const uint8_t *usable, const uint8_t *known_len, const double *ts,
                       const uint8_t *crc_ok, double now, double lag, double lead, double *dout,
                       int64_t *out);
int ae_decode_group(int64_t n, const uint8_t *usable, const uint8_t *known, const int64_t *pos,
                    int64_t nspec, const uint8_t *vec, int64_t *count, int64_t *s_idx,
                    int64_t *rare, int64_t *unk, int64_t *out);
int ae_decode_checks(int64_t ns, const int64_t *s_idx, const double *ts, const int64_t *flen,
                     const uint8_t *data, int64_t width, const uint8_t *known, const int64_t *pos,
                     const uint8_t *crc_ok, const uint8_t *tl_ok, const int64_t *gen,
                     int64_t nspec, const uint8_t *vec, const int64_t *length,
                     const double *timeout, const uint8_t *has_c, const uint64_t *c_shift,
                     const uint64_t *c_mask, const int64_t *c_half, const int64_t *c_full,
                     const double *last_ts, const int64_t *st_gen, const int64_t *prev_c,
                     const double *prev_c_ts, uint8_t *present, int64_t *cnt, uint8_t *has_last,
                     double *last_t, int64_t *last_c, uint8_t *keep, int64_t *o_idx,
                     double *o_t, uint64_t *o_words, int64_t *o_p, double *dout, int64_t *out);
int ae_decode_samples(int64_t m, const uint64_t *words, const int64_t *p, int64_t w,
                      const uint64_t *shift, const uint64_t *mask, const uint8_t *is_signed,
                      const int64_t *half, const int64_t *full, const double *scale,
                      const double *offset, const double *lo, const double *hi, const double *si,
                      const int64_t *col, const uint8_t *valid, const uint8_t *has_s,
                      const uint64_t *s_shift, const uint64_t *s_mask, const int64_t *s_half,
                      const int64_t *s_full, const uint8_t *has_c, const uint64_t *c_shift,
                      const uint64_t *c_mask, const int64_t *c_half, const int64_t *c_full,
                      double *vals, uint8_t *any_ok, int64_t *per_nan, int64_t *per_rng,
                      int64_t *acc, int64_t *status, int64_t *counter, int64_t *out);
int ae_decode_staleness(int64_t m, const double *ts, const int64_t *node, int64_t nn, double *last,
                        const double *timeout, uint8_t *seen, int64_t *per);
int ae_plaus_check(int64_t m, const double *ts, const int64_t *node, const double *values,
                   const int64_t *status, const int64_t *counter, double *values_out,
                   uint8_t *keep, int64_t nn, const double *sat_lo, const double *sat_hi,
                   const double *limit, const uint8_t *need, const double *coef,
                   const uint8_t *has_yaw, const int64_t *peers, int64_t kmax,
                   const int64_t *yaw_cols, int64_t ny, const double *rate, const double *prm,
                   const int64_t *iprm, uint8_t *g_has_ref, double *g_ref, double *g_ref_t,
                   uint8_t *g_has_rej, double *g_rej, double *g_rej_t, int64_t *g_rej_c,
                   uint8_t *g_touched, uint8_t *yaw_has, double *yaw_t, double *yaw_v,
                   uint8_t *yaw_upd, int64_t *per, int64_t *rebased, int64_t *out);

/* context slots (keep in the order of _FusedChunk.SLOTS in edge/decode/batch.py) */
enum {
    /* lookup tables */
    S_NK, S_KEYS, S_SPEC_LEN, S_SPEC_NODE, S_SPEC_CRC0, S_CRC_TABLE, S_CRC_XOROUT,
    /* per-row tables (nspec rows: the decoder's sorted keys) */
    S_NSPEC, S_VEC, S_LENGTH, S_TIMEOUT, S_HAS_C, S_C_SHIFT, S_C_MASK, S_C_HALF, S_C_FULL,
    S_SAMPLE, S_MOTION, S_ROW_NODE,
    /* sample layouts (nspec, w) */
    S_W, S_SHIFT, S_MASK, S_SIGNED, S_HALF, S_FULL, S_SCALE, S_OFFSET, S_LO, S_HI, S_SI, S_COL,
    S_VALID, S_HAS_S, S_S_SHIFT, S_S_MASK, S_S_HALF, S_S_FULL,
    /* the ids' carried state in: (nspec, 4) float64 last_ts, gen, counter, counter time (the
     * _IdState's fields, NaN for None); unpacked into the next four as decode_compiled packs them */
    S_IDSTATE, S_LAST_TS, S_ST_GEN, S_PREV_C, S_PREV_C_TS,
    /* per-row results of the checks and samples */
    S_PRESENT, S_CNT, S_HAS_LAST, S_LAST_T, S_LAST_C, S_PER_NAN, S_PER_RNG, S_ACC, S_COUNT,
    /* staleness (nn nodes) */
    S_NN, S_ST_LAST, S_ST_TIMEOUT, S_ST_SEEN, S_ST_PER,
    /* timeline: lag, lead (float64 [2]) */
    S_TL_PRM,
    /* GNSS rows: per row (nspec, S_MOT_W) the fields _decode_other checks (count MOT_NF, 0: not a
     * GNSS row), their layouts and limits (-inf / inf: none), the FixMode and Speed fields (-1: none) */
    S_MOT_W, S_MOT_NF, S_MOT_SHIFT, S_MOT_MASK, S_MOT_HALF, S_MOT_FULL, S_MOT_SCALE, S_MOT_OFFSET,
    S_MOT_LO, S_MOT_HI, S_MOT_MODE, S_MOT_SPEED,
    /* the gate: on, then ae_plaus_check's arguments from nn on (PlausibilityGate._k_fixed) */
    S_GATE_ON, S_G0,
    /* per-frame scratch, capacity S_CAP frames */
    S_CAP = S_G0 + 29, S_POS, S_KNOWN, S_KNOWN_LEN, S_NODE_CODE, S_CRC_OK, S_USABLE, S_TL_OK,
    S_GEN, S_S_IDX, S_RARE, S_UNK, S_KEEP, S_O_IDX, S_O_T, S_O_WORDS, S_O_P, S_SM_IDX, S_SM_T,
    S_SM_WORDS, S_SM_P, S_OT_IDX, S_OT_T, S_OT_WORDS, S_OT_P, S_VALS, S_ANY_OK, S_SM_STATUS,
    S_SM_COUNTER, S_PLACE, S_A_COUNTER, S_G_KEEP, S_OT_SPEED, S_OT_ITEM, S_OT_F, S_OT_BAD,
    /* the report: int64 (R_ROWS + 10 * nspec + 2 * nn), float64 (2 + nspec + nn) */
    S_REP_I, S_REP_F,
    S_N_SLOTS
};

/* the report's int64 header */
enum {
    R_CODE, R_N_ERR, R_N_REM, R_TL_K, R_N_S, R_N_R, R_N_U, R_M, R_ANY_CNT, R_MS, R_MO, R_BAD,
    R_M_A, R_M_F, R_FLAGGED, R_REBASED, R_MOTION, R_ROWS = 20
};

/* codes */
enum { C_DONE = 0, C_FALLBACK = 1, C_NO_VEC = 2, C_PARTIAL = 3 };

int ae_decode_chunk_slots(void);
int ae_decode_chunk(const int64_t *ctx, int64_t n, const double *ts, const int64_t *key,
                    const int64_t *flen, const uint8_t *data, int64_t width, const uint8_t *error,
                    const uint8_t *remote, double now, int64_t generation, double *buf);

#endif
