/* Recorded-log parsing: the fixed-column candump -L lines of edge.decode.batch._parse_fixed.
 *
 * Every line of the block has the layout of its first line (the caller finds the columns there and
 * checks what does not depend on the row); the kernel checks each row's fixed characters, digits
 * and hex digits and computes the same integers as the numpy reference: the time in whole
 * microseconds (exact int64 arithmetic, then one conversion to double), the identifier and the
 * payload bytes. Any row that does not fit makes the whole block fail (return 1, outputs partly
 * written), as the reference returns None. */
#include <stdint.h>

#include "kernels.h"

/* hex digit value of each character; 255: not a hex digit (the reference's _HEX table) */
static const uint8_t HEX[256] = {
    255, 255, 255, 255, 255, 255, 255, 255, 255, 255, 255, 255, 255, 255, 255, 255,
    255, 255, 255, 255, 255, 255, 255, 255, 255, 255, 255, 255, 255, 255, 255, 255,
    255, 255, 255, 255, 255, 255, 255, 255, 255, 255, 255, 255, 255, 255, 255, 255,
    0, 1, 2, 3, 4, 5, 6, 7, 8, 9, 255, 255, 255, 255, 255, 255,
    255, 10, 11, 12, 13, 14, 15, 255, 255, 255, 255, 255, 255, 255, 255, 255,
    255, 255, 255, 255, 255, 255, 255, 255, 255, 255, 255, 255, 255, 255, 255, 255,
    255, 10, 11, 12, 13, 14, 15, 255, 255, 255, 255, 255, 255, 255, 255, 255,
    255, 255, 255, 255, 255, 255, 255, 255, 255, 255, 255, 255, 255, 255, 255, 255,
    255, 255, 255, 255, 255, 255, 255, 255, 255, 255, 255, 255, 255, 255, 255, 255,
    255, 255, 255, 255, 255, 255, 255, 255, 255, 255, 255, 255, 255, 255, 255, 255,
    255, 255, 255, 255, 255, 255, 255, 255, 255, 255, 255, 255, 255, 255, 255, 255,
    255, 255, 255, 255, 255, 255, 255, 255, 255, 255, 255, 255, 255, 255, 255, 255,
    255, 255, 255, 255, 255, 255, 255, 255, 255, 255, 255, 255, 255, 255, 255, 255,
    255, 255, 255, 255, 255, 255, 255, 255, 255, 255, 255, 255, 255, 255, 255, 255,
    255, 255, 255, 255, 255, 255, 255, 255, 255, 255, 255, 255, 255, 255, 255, 255,
    255, 255, 255, 255, 255, 255, 255, 255, 255, 255, 255, 255, 255, 255, 255, 255,
};

/* rows: n rows, `stride` bytes apart. Columns as the reference names them:
 * dot, close (')'), sp1 (the space after it), chan_end (the space after the channel name), hash_
 * ('#'), end (end of the hex payload); tail: 1 when a " R"/" T" flag follows the payload.
 * err_flag: the identifier bit of an error frame (a block with one fails: the careful reader takes
 * it); extended_flag: the key bit of a 29-bit identifier. pow_frac: 10**(6 - digits after the dot).
 * Outputs: ts_us[n] (double), key[n] (int64), data[n*8] (uint8, zeroed by the caller). */
int ae_logparse_candump_fixed(int64_t n, int64_t stride, const uint8_t *rows, int64_t dot, int64_t close,
                              int64_t sp1, int64_t chan_end, int64_t hash_, int64_t end, int64_t tail,
                              int64_t pow_frac, int64_t err_flag, int64_t extended_flag, double *ts_us,
                              int64_t *key, uint8_t *data) {
    const int64_t id_start = chan_end + 1;
    const int64_t id_digits = hash_ - id_start;
    const int64_t nbytes = (end - hash_ - 1) / 2;
    for (int64_t r = 0; r < n; r++) {
        const uint8_t *m = rows + r * stride;
        if (m[0] != '(' || m[dot] != '.' || m[close] != ')' || m[sp1] != ' ' || m[hash_] != '#') return 1;
        if (tail && (m[end] != ' ' || (m[end + 1] != 'R' && m[end + 1] != 'T'))) return 1;
        if (m[chan_end] != ' ') return 1;
        int64_t ip = 0, fp = 0;
        for (int64_t c = 1; c < dot; c++) {
            uint8_t d = (uint8_t)(m[c] - 48);  /* wraps as the reference's uint8 subtraction */
            if (d > 9) return 1;
            ip = ip * 10 + d;
        }
        for (int64_t c = dot + 1; c < close; c++) {
            uint8_t d = (uint8_t)(m[c] - 48);
            if (d > 9) return 1;
            fp = fp * 10 + d;
        }
        int64_t arb = 0;
        for (int64_t c = id_start; c < hash_; c++) {
            uint8_t h = HEX[m[c]];
            if (h == 255) return 1;
            arb = arb * 16 + h;
        }
        uint8_t *out = data + r * 8;
        for (int64_t b = 0; b < nbytes; b++) {
            uint8_t hi = HEX[m[hash_ + 1 + 2 * b]], lo = HEX[m[hash_ + 2 + 2 * b]];
            if (hi == 255 || lo == 255) return 1;
            out[b] = (uint8_t)((hi << 4) | lo);
        }
        if (id_digits == 8) {
            if (arb & err_flag) return 1;
            arb |= extended_flag;
        }
        ts_us[r] = (double)(ip * 1000000 + fp * pow_frac);
        key[r] = arb;
    }
    return 0;
}
