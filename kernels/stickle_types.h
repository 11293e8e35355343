/* Types and helpers of the Stickleworld kernel.
 *
 * Build options (set by host/stickles/engines/opencl.py):
 *   REAL       float or double (the working precision)
 *   MASKT      int or long (the comparison result of a REAL vector)
 *   VW         stickles per work-item, in SIMD lanes (1, 2, 4, 8 or 16)
 *   MAX_V      vertices of the largest body in the batch
 *   MAX_BONES  bones of the largest body in the batch
 *   PIO4, PIO4_3, PIO2_HI, PIO2_LO, S1.., C2.., HALF, BIG, BALANCE_EPS,
 *   HULL_EPS   constants of docs/physics.md, as exact hexadecimal literals
 */
#ifndef STICKLE_TYPES_H
#define STICKLE_TYPES_H

#pragma OPENCL FP_CONTRACT OFF

#if defined(USE_FP64)
#pragma OPENCL EXTENSION cl_khr_fp64 : enable
#endif

#define CAT_(a, b) a##b
#define CAT(a, b) CAT_(a, b)

#if VW == 1
typedef REAL realv;
typedef int maskv;
#define ANY(m) (m)
#define VLOAD(p, i) ((p)[i])
#define VSTORE(v, p, i) ((p)[i] = (v))
#else
typedef CAT(REAL, VW) realv;
typedef CAT(MASKT, VW) maskv;
#define ANY(m) any(m)
#define VLOAD(p, i) CAT(vload, VW)((i), (p))
#define VSTORE(v, p, i) CAT(vstore, VW)((v), (i), (p))
#endif

#define ZERO ((realv)((REAL)0))
#define ONE ((realv)((REAL)1))

/* min and max as ternaries: PoCL does not inline the built-ins, and the
 * reference engine's np.where has the same signed-zero behaviour. */
#define MAXV(a, b) (((a) > (b)) ? (a) : (b))
#define MINV(a, b) (((a) < (b)) ? (a) : (b))
#define MASK_TO_REAL(m) ((m) ? ONE : ZERO)

#endif
