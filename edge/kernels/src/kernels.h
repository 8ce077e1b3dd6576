/* Compiled kernels of adhesion-edge's numerical stages: plain C99 on caller-owned, C-contiguous
 * float64 / int64 / uint8 arrays, no allocation of returned memory, no Python API. Each kernel
 * computes exactly what its pure Python/numpy reference computes (same formula, same order of the
 * per-element operations); results agree with the reference to 1e-12 relative or better. */
#ifndef ADHESION_EDGE_KERNELS_H
#define ADHESION_EDGE_KERNELS_H

#include <stdint.h>

int ae_abi_version(void);

#endif
