/* Prototypes of the stage kernels the fused estimator block (estimator.c) calls in sequence: each is
 * defined in its stage's own file and documented there. */
#ifndef ADHESION_EDGE_ESTIMATOR_H
#define ADHESION_EDGE_ESTIMATOR_H

#include <stdint.h>

/* vehicle.c */
int ae_vehicle_node_masks(int64_t k_count, int64_t n, int64_t w_count, double *x, const int64_t *quality,
                          uint8_t *prev_bad, const uint8_t *blk_reset, const int64_t *ws_nodes,
                          int64_t missing_bit, int64_t held_bit, uint8_t *bad, uint8_t *held,
                          uint8_t *restart, uint8_t *ws);
int ae_vehicle_pool_write(int64_t s_count, int64_t n, int64_t c, int64_t cap, int64_t p0, int64_t keep,
                          int64_t r_last, const double *mm, const uint8_t *bad, const double *count,
                          const int64_t *quality, const int64_t *src, int64_t reset_bit, double *buf);
int ae_vehicle_pool_read(int64_t p_count, int64_t smax, int64_t m, int64_t c, int64_t cap, int64_t keep,
                         const int64_t *prow, const int64_t *psrc, const double *pgap, const int64_t *at,
                         const double *speed, double v_min, double dt, double window_len,
                         int64_t warmup_bit, const double *buf, double *mm_out, double *cnt_out,
                         double *used_out, int64_t *q, uint8_t *badw);

/* conditioning.c */
int ae_conditioning_stacked(int64_t n, int64_t nnodes, const double *x, int64_t sk, int64_t sn,
                            int64_t fma_sum, const int64_t *plan, const double *par, const int64_t *bsec,
                            const double *bsos, const double *bunit, double *bstate, int64_t bstride,
                            uint8_t *bunprimed, int64_t nk, const int64_t *soff, const double *sos,
                            const double *zunit, double *zi, uint8_t *unprimed, int64_t w,
                            const int64_t *idx, const double *lev, double *scratch, double *out);

/* kalman.c */
int ae_kalman_stacked_run(int64_t W, int64_t N, int64_t n, int64_t m, int64_t p, const double *Gt,
                          const double *G1t, const double *Dt, const double *IKHt, const double *Kt,
                          const double *Vinvt, const double *Vt, const double *lam, double *xi,
                          double *x, double *u_prev, uint8_t *has_prev, const double *u,
                          const double *z, double *out, int64_t flags);

/* assess.c */
int ae_assess_moments(int64_t w, int64_t n, const int64_t *rows, const int64_t *state, const double *F,
                      const double *M, const double *vy, const double *psi, const double *ya,
                      const double *speed, double *out, int64_t *iout);
int ae_assess_measure(int64_t K, int64_t ncol, const double *mm, const int64_t *ipar, const double *dpar,
                      double *measure, double *spread);
int ae_assess_classify(int64_t K, const double *measure, const double *spread, const double *count,
                       const int64_t *quality, const double *crms, const int64_t *tables, double *out,
                       int64_t *q_out, uint8_t *cls);

#endif
