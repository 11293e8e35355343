/* Types and helpers of the Stickleworld kernel.
 *
 * Build options (set by host/stickles/engines/opencl.py):
 *   REAL       float or double (the working precision)
 *   MASKT      int or long (the comparison result of a REAL vector)
 *   VW         stickles per work-item, in SIMD lanes (1, 2, 4, 8 or 16)
 *   MAX_V      vertices of the largest body in the batch
 *   MAX_BONES  bones of the largest body in the batch
 *   N_GROUPS   when defined: count the frames each of N_GROUPS vertex groups
 *              touches the ground (the gait descriptors); undefined: no cost
 *   PIO4, PIO4_3, PIO2_HI, PIO2_LO, S1.., C2.., HALF, BIG, BALANCE_EPS,
 *   HULL_EPS   constants of docs/physics.md, as exact hexadecimal literals
 */
#ifndef STICKLE_TYPES_H
#define STICKLE_TYPES_H

/* FAST_MATH: the measured-against build (contraction, native sqrt, with
 * -cl-fast-relaxed-math from the host). It is NOT bit-identical to the
 * reference; the default build is. */
#if defined(FAST_MATH)
#pragma OPENCL FP_CONTRACT ON
#if defined(USE_FP64)
#define SQRT(x) sqrt(x)
#else
#define SQRT(x) native_sqrt(x)
#endif
#else
#pragma OPENCL FP_CONTRACT OFF
#define SQRT(x) sqrt(x)
#endif

#if defined(USE_FP64)
#pragma OPENCL EXTENSION cl_khr_fp64 : enable
#endif

#define CAT_(a, b) a##b
#define CAT(a, b) CAT_(a, b)

#if VW == 1
typedef REAL realv;
typedef int maskv;
/* a true comparison is 1 on scalars, -1 (all bits) on vectors */
#define MASK_ALL(m) (-(m))
#define COUNT_TO_REAL(n) ((REAL)(n))
#define ANY(m) (m)
#define VLOAD(p, i) ((p)[i])
#define VSTORE(v, p, i) ((p)[i] = (v))
#else
typedef CAT(REAL, VW) realv;
typedef CAT(MASKT, VW) maskv;
#define MASK_ALL(m) (m)
#define COUNT_TO_REAL(n) CAT(convert_, CAT(REAL, VW))(n)
/* Buffers are allocated by the runtime (aligned far beyond a vector) and every
 * offset counts whole vectors, so plain vector pointers are safe: PoCL does not
 * inline vloadN/vstoreN/any, and the calls cost more than the physics. */
#define VLOAD(p, i) (((__global const realv *)(p))[i])
#define VSTORE(v, p, i) (((__global realv *)(p))[i] = (v))
#if defined(__AVX__) && VW == 8 && !defined(USE_FP64)
/* one vmovmskps where the compiler targets AVX (PoCL on x86-64) */
#define ANY(m) (__builtin_ia32_movmskps256(as_float8(m)) != 0)
#elif defined(__AVX__) && VW == 4 && defined(USE_FP64)
#define ANY(m) (__builtin_ia32_movmskpd256(as_double4(m)) != 0)
#elif defined(__AVX__) && VW == 16 && !defined(USE_FP64)
/* 512-bit vectors (AVX-512): one or of the halves, then one vmovmskps */
#define ANY(m) (__builtin_ia32_movmskps256(as_float8((m).lo | (m).hi)) != 0)
#elif defined(__AVX__) && VW == 8 && defined(USE_FP64)
#define ANY(m) (__builtin_ia32_movmskpd256(as_double4((m).lo | (m).hi)) != 0)
#elif VW == 2
#define ANY(m) (((m).s0 | (m).s1) < 0)
#elif VW == 4
#define ANY(m) (((m).s0 | (m).s1 | (m).s2 | (m).s3) < 0)
#elif VW == 8
#define ANY(m) (((m).s0 | (m).s1 | (m).s2 | (m).s3 | (m).s4 | (m).s5 | (m).s6 \
                 | (m).s7) < 0)
#elif VW == 16
#define ANY(m) (((m).s0 | (m).s1 | (m).s2 | (m).s3 | (m).s4 | (m).s5 | (m).s6 \
                 | (m).s7 | (m).s8 | (m).s9 | (m).sa | (m).sb | (m).sc | (m).sd \
                 | (m).se | (m).sf) < 0)
#endif
#endif

/* Every helper is inlined: PoCL keeps calls otherwise, and inlining is what
 * lets a built-in body topology unroll the loops. */
#define INLINE __attribute__((always_inline)) static

#define ZERO ((realv)((REAL)0))
#define ONE ((realv)((REAL)1))

/* min and max as ternaries: PoCL does not inline the built-ins, and the
 * reference engine's np.where has the same signed-zero behaviour. */
#define MAXV(a, b) (((a) > (b)) ? (a) : (b))
#define MINV(a, b) (((a) < (b)) ? (a) : (b))
#define MASK_TO_REAL(m) ((m) ? ONE : ZERO)

/* The largest lane of v, by halving (ternaries, like MAXV). */
INLINE REAL hmax(realv v)
{
#if VW == 1
    return v;
#else
#if VW == 16
    CAT(REAL, 8) v8 = MAXV(v.lo, v.hi);
#elif VW == 8
    CAT(REAL, 8) v8 = v;
#endif
#if VW >= 8
    CAT(REAL, 4) v4 = MAXV(v8.lo, v8.hi);
#elif VW == 4
    CAT(REAL, 4) v4 = v;
#endif
#if VW >= 4
    CAT(REAL, 2) v2 = MAXV(v4.lo, v4.hi);
#else
    CAT(REAL, 2) v2 = v;
#endif
    return MAXV(v2.s0, v2.s1);
#endif
}

#endif
