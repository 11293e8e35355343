/* The recipe's polynomial sincos for |x| <= pi (docs/physics.md section 5).
 * The same operations, in the same order, as stickles.engines.reference.sincos.
 */
#ifndef STICKLE_SINCOS_H
#define STICKLE_SINCOS_H

#include "stickle_types.h"

inline void stickle_sincos(realv x, realv *sin_out, realv *cos_out)
{
    realv n = MASK_TO_REAL(x > (realv)(PIO4)) + MASK_TO_REAL(x > (realv)(PIO4_3));
    n = n - MASK_TO_REAL(x < (realv)(-PIO4));
    n = n - MASK_TO_REAL(x < (realv)(-PIO4_3));
    realv r = (x - n * (realv)(PIO2_HI)) - n * (realv)(PIO2_LO);
    realv z = r * r;
#if defined(S7)
    realv ps = (realv)(S7);
    ps = (realv)(S6) + z * ps;
    ps = (realv)(S5) + z * ps;
    ps = (realv)(S4) + z * ps;
#else
    realv ps = (realv)(S4);
#endif
    ps = (realv)(S3) + z * ps;
    ps = (realv)(S2) + z * ps;
    ps = (realv)(S1) + z * ps;
    realv s = r + (r * z) * ps;
#if defined(C8)
    realv pc = (realv)(C8);
    pc = (realv)(C7) + z * pc;
    pc = (realv)(C6) + z * pc;
    pc = (realv)(C5) + z * pc;
#else
    realv pc = (realv)(C5);
#endif
    pc = (realv)(C4) + z * pc;
    pc = (realv)(C3) + z * pc;
    pc = (realv)(C2) + z * pc;
    realv c = (ONE - (realv)(HALF) * z) + (z * z) * pc;
    /* quadrant n in -2..2: n mod 4 picks (s, c), (c, -s), (-s, -c), (-c, s) */
    *sin_out = (n == ZERO) ? s : ((n == ONE) ? c : ((n == -ONE) ? -c : -s));
    *cos_out = (n == ZERO) ? c : ((n == ONE) ? -s : ((n == -ONE) ? s : -c));
}

#endif
