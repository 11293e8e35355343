/* Stickleworld: one work-item moves VW stickles (one per SIMD lane) through
 * frames n0+1 .. n1 of a generation, as docs/physics.md specifies (from
 * t = 0 when `load` is 0, else from the state buffer). Every
 * expression mirrors host/stickles/engines/reference.py operation for
 * operation, so that both engines give the same bits.
 *
 * Buffers (offsets in the chunk table count REALs for rtab, ints for itab, and
 * vectors of VW REALs for coef, state and rec):
 *   chunks  per work-item: CH_* fields below
 *   itab    per body: n_bones, n_v, then per bone B_* fields, then per vertex
 *           its group bits (bit g: group g of stickles.limbs.GROUPS), then
 *           per DOF axis
 *   rtab    per body and actuator: per bone offset[3], ldir[3], weight; per
 *           DOF neutral, up, down, lo, hi, lim (the joint step, inf when
 *           unlimited). Per world: cushion, gravity, dt, acc, acc2 (the
 *           acceleration step and its double, 0 for a first-order actuator),
 *           then S[n][k], C[n][k]
 *   coef    per chunk: A[dof][k], B[dof][k] interleaved as [dof][k][2]
 *   state   per chunk: p[3], R[3][3], w[MAX_V][3], contact[MAX_V], com0,
 *           theta[MAX_DOF], omega[MAX_DOF]
 *   desc    per chunk, when built with N_GROUPS (the gait descriptors): per
 *           group, the number of frames n0+1 .. n1 in which a vertex of the
 *           group touches the ground (integer counters, stored as REALs)
 */
#include "stickle_types.h"
#include "stickle_sincos.h"

/* The layout of the chunks, bodies and worlds comes from the host's build
 * options (host/stickles/engines/layout.py, layout_defines): CH_<field> and
 * CH_INTS, B_<field> and B_INTS, BR_<real> and B_REALS, D_<real> and D_REALS,
 * W_<real> and W_REALS. */
#if !defined(CH_INTS) || !defined(B_INTS) || !defined(D_REALS) || !defined(W_REALS)
#error "build with the layout's -D options (stickles.engines.layout.layout_defines)"
#endif

#define ST_P 0
#define ST_R 3
#define ST_W 12
#define ST_C (ST_W + 3 * MAX_V)
#define ST_COM0 (ST_C + MAX_V)
#define ST_TH (ST_COM0 + 1)
#define ST_OM (ST_TH + MAX_DOF)
#define ST_LEN (ST_OM + MAX_DOF)

/* SPEC_ITAB: a body topology known at build time (every chunk of the launch
 * shares it), so that loops unroll and private arrays stay in registers. */
#if defined(SPEC_ITAB)
__constant int spec_itab[] = {SPEC_ITAB};
typedef __constant const int *itab_ptr;
#define UNROLL _Pragma("unroll")
#else
typedef __global const int *itab_ptr;
#define UNROLL
#endif

typedef struct {
    itab_ptr bi;              /* per bone ints */
    itab_ptr groups;          /* per vertex: its group bits */
    itab_ptr axis;            /* per DOF */
    __global const REAL *br;  /* per bone reals */
    __global const REAL *dr;  /* per DOF reals: neutral, up, down, lo, hi, lim */
    int nb, nv;
} body_t;

/* Joint angles th and velocities om at frame n (each follows the controller's
 * target under the actuator of physics.md section 2: first order when acc is
 * 0, else second order; at the first frame the angle is the target and the
 * velocity 0), then the vertex offsets r (3 x MAX_V) of that pose, from R. Every angle and its sine and cosine come
 * first: they are independent of one another, so the core overlaps them, and
 * the frames' chain from bone to bone follows with them at hand. */
INLINE void pose(const body_t *b, __global const REAL *coef, int ns,
                 __global const REAL *tab, int ns_stride, int n, int first,
                 REAL acc, REAL acc2, realv th[MAX_DOF], realv om[MAX_DOF],
                 const realv R[9], realv rx[MAX_V], realv ry[MAX_V],
                 realv rz[MAX_V])
{
    realv fr[MAX_BONES][9]; /* bone frames, column-major: fr[b][3 * col + row] */
    realv sn[MAX_DOF], cs[MAX_DOF];
    __global const REAL *row = tab + 2 * ns_stride * n;
    const int second = acc > (REAL)0;
    const realv av = (realv)(acc), a2v = (realv)(acc2);
    UNROLL
    for (int bi = 0; bi < b->nb; bi++) {
        itab_ptr I = b->bi + B_INTS * bi;
        const int j0 = I[B_DOF_FIRST], j1 = j0 + I[B_DOF_COUNT];
        if (I[B_PARENT] < 0)
            continue;
        UNROLL
        for (int j = j0; j < j1; j++) {
            /* controller: F = sum_k A S + B C, clamped, mapped to the range */
            realv F = ZERO;
            UNROLL
            for (int k = 0; k < ns; k++) {
                const int e = 2 * (j * ns + k);
                F = F + VLOAD(coef, e) * (realv)(row[2 * k]);
                F = F + VLOAD(coef, e + 1) * (realv)(row[2 * k + 1]);
            }
            F = MINV(MAXV(F, -ONE), ONE);
            const realv Fp = MAXV(F, ZERO);
            const realv Fn = MAXV(-F, ZERO);
            __global const REAL *D = b->dr + D_REALS * j;
            const realv tgt = ((realv)(D[D_NEUTRAL]) + Fp * (realv)(D[D_UP]))
                              - Fn * (realv)(D[D_DOWN]);
            const realv lv = (realv)(D[D_LIM]);
            const realv d = tgt - th[j];
            if (first) {
                th[j] = tgt;
                om[j] = ZERO;
            } else if (!second) {
                /* first order: follow the target at most lim a frame */
                th[j] = (d > lv) ? th[j] + lv : ((d < -lv) ? th[j] - lv : tgt);
            } else {
                /* second order: speed bounded by lim and by the braking bound
                 * sqrt(acc2 |d|), changed by at most acc, zeroed at a limit */
                const realv m = (d < ZERO) ? -d : d;
                const realv sb = SQRT(a2v * m);
                const realv v = (sb < lv) ? sb : lv;
                const realv u = (d > v) ? v : ((d < -v) ? -v : d);
                const realv e = u - om[j];
                const realv w1 = (e > av) ? om[j] + av
                                          : ((e < -av) ? om[j] - av : u);
                const realv t1 = th[j] + w1;
                const realv lo = (realv)(D[D_LO]), hi = (realv)(D[D_HI]);
                const maskv above = t1 > hi, below = t1 < lo;
                th[j] = above ? hi : (below ? lo : t1);
                om[j] = (above | below) ? ZERO : w1;
            }
            stickle_sincos(th[j], &sn[j], &cs[j]);
        }
    }
    UNROLL
    for (int bi = 0; bi < b->nb; bi++) {
        itab_ptr I = b->bi + B_INTS * bi;
        __global const REAL *Q = b->br + B_REALS * bi;
        realv c[9];
        const int parent = I[B_PARENT];
        if (parent < 0) {
            UNROLL
            for (int col = 0; col < 3; col++)
                UNROLL
                for (int k = 0; k < 3; k++)
                    c[3 * col + k] = R[3 * k + col];
            rx[I[B_START]] = ZERO;
            ry[I[B_START]] = ZERO;
            rz[I[B_START]] = ZERO;
        } else {
            UNROLL
            for (int k = 0; k < 9; k++)
                c[k] = fr[parent][k];
            if (I[B_HAS_OFFSET]) {
                const int s = I[B_START], base = I[B_BASE];
                const REAL o0 = Q[BR_OFFSET], o1 = Q[BR_OFFSET + 1],
                           o2 = Q[BR_OFFSET + 2];
                rx[s] = rx[base] + ((c[0] * o0 + c[3] * o1) + c[6] * o2);
                ry[s] = ry[base] + ((c[1] * o0 + c[4] * o1) + c[7] * o2);
                rz[s] = rz[base] + ((c[2] * o0 + c[5] * o1) + c[8] * o2);
            }
            const int j0 = I[B_DOF_FIRST], j1 = j0 + I[B_DOF_COUNT];
            UNROLL
            for (int j = j0; j < j1; j++) {
                const int ax = b->axis[j];
                const int i1 = ax == 0 ? 1 : (ax == 1 ? 2 : 0);
                const int i2 = ax == 0 ? 2 : (ax == 1 ? 0 : 1);
                UNROLL
                for (int k = 0; k < 3; k++) {
                    const realv ci = c[3 * i1 + k], cj = c[3 * i2 + k];
                    c[3 * i1 + k] = cs[j] * ci + sn[j] * cj;
                    c[3 * i2 + k] = cs[j] * cj - sn[j] * ci;
                }
            }
        }
        UNROLL
        for (int k = 0; k < 9; k++)
            fr[bi][k] = c[k];
        const int s = I[B_START], e = I[B_END];
        const REAL l0 = Q[BR_LDIR], l1 = Q[BR_LDIR + 1], l2 = Q[BR_LDIR + 2];
        rx[e] = rx[s] + ((c[0] * l0 + c[3] * l1) + c[6] * l2);
        ry[e] = ry[s] + ((c[1] * l0 + c[4] * l1) + c[7] * l2);
        rz[e] = rz[s] + ((c[2] * l0 + c[5] * l1) + c[8] * l2);
    }
}

INLINE realv snap(int nv, const realv rz[MAX_V])
{
    realv m = rz[0];
    UNROLL
    for (int v = 1; v < nv; v++)
        m = (rz[v] < m) ? rz[v] : m;
    return -m;
}

INLINE void contacts(int nv, realv pz, const realv rz[MAX_V], REAL cushion,
                     maskv C[MAX_V])
{
    UNROLL
    for (int v = 0; v < nv; v++)
        C[v] = (pz + rz[v]) < (realv)(cushion);
}

/* G: centre of mass relative to the pelvis (x, y, z) from offsets r. */
INLINE void com(const body_t *b, const realv rx[MAX_V], const realv ry[MAX_V],
                const realv rz[MAX_V], realv G[3])
{
    G[0] = ZERO;
    G[1] = ZERO;
    G[2] = ZERO;
    UNROLL
    for (int bi = 0; bi < b->nb; bi++) {
        const int s = b->bi[B_INTS * bi + B_START], e = b->bi[B_INTS * bi + B_END];
        const realv m = (realv)(b->br[B_REALS * bi + BR_WEIGHT]);
        G[0] = G[0] + m * (rx[s] + rx[e]);
        G[1] = G[1] + m * (ry[s] + ry[e]);
        G[2] = G[2] + m * (rz[s] + rz[e]);
    }
}

INLINE realv com_x(const body_t *b, const realv wx[MAX_V])
{
    realv X = ZERO;
    UNROLL
    for (int bi = 0; bi < b->nb; bi++) {
        const int s = b->bi[B_INTS * bi + B_START], e = b->bi[B_INTS * bi + B_END];
        X = X + (realv)(b->br[B_REALS * bi + BR_WEIGHT]) * (wx[s] + wx[e]);
    }
    return X;
}

/* Section 4: toppling. Updates p.xy, R and r where the stickle falls. */
INLINE void topple(const body_t *b, REAL gravity, REAL dt, realv p[3],
                   realv R[9], realv rx[MAX_V], realv ry[MAX_V], realv rz[MAX_V],
                   const maskv C[MAX_V])
{
    const int nv = b->nv;
    realv G[3];
    com(b, rx, ry, rz, G);
    realv ux[MAX_V], uy[MAX_V];
    UNROLL
    for (int v = 0; v < nv; v++) {
        ux[v] = rx[v] - G[0];
        uy[v] = ry[v] - G[1];
    }
    /* Each lane's contacts, compacted in vertex order into slots: the slot
     * pairs a <= b are that lane's contact pairs i <= j in the spec's scan
     * order, so the result is the spec's with far fewer pairs per chunk. Slot,
     * pair and balance counters are REAL vectors counted up, not converted
     * from the loop index at every iteration. */
    realv sx[MAX_V], sy[MAX_V];
    realv cnt = ZERO;
    int filled = 0;
    for (int v = 0; v < nv; v++) {
        if (!ANY(C[v]))
            continue;
        sx[filled] = ZERO;
        sy[filled] = ZERO;
        realv kv = ZERO;
        for (int k = 0; k <= filled; k++) {
            const maskv put = C[v] & (cnt == kv);
            sx[k] = put ? ux[v] : sx[k];
            sy[k] = put ? uy[v] : sy[k];
            kv = kv + ONE;
        }
        cnt = cnt + MASK_TO_REAL(C[v]);
        filled++;
    }
    /* slots at or past a lane's count are masked; none is past every lane's */
    const int top = (int)hmax(cnt);
    realv best = (realv)(BIG), Qx = ZERO, Qy = ZERO;
    realv av = ZERO;
    for (int a = 0; a < top; a++) {
        realv bv = av;
        for (int b2 = a; b2 < top; b2++) {
            const maskv valid = bv < cnt;
            bv = bv + ONE;
            const realv ex = sx[b2] - sx[a];
            const realv ey = sy[b2] - sy[a];
            const realv ee = ex * ex + ey * ey;
            const maskv pos = ee > ZERO;
            realv t = pos ? -(sx[a] * ex + sy[a] * ey) / (pos ? ee : ONE) : ZERO;
            t = MINV(MAXV(t, ZERO), ONE);
            const realv qx = sx[a] + t * ex;
            const realv qy = sy[a] + t * ey;
            const realv d2 = qx * qx + qy * qy;
            const maskv better = valid & (d2 < best);
            best = better ? d2 : best;
            Qx = better ? qx : Qx;
            Qy = better ? qy : Qy;
        }
        av = av + ONE;
    }
    const realv delta = SQRT(Qx * Qx + Qy * Qy);
    const realv ds = (delta > ZERO) ? delta : ONE;
    const realv hx = -Qx / ds;
    const realv hy = -Qy / ds;
    maskv inside = (maskv)(0);
    realv kv = ZERO;
    for (int k = 0; k < top; k++) {
        const realv dot = (sx[k] - Qx) * hx + (sy[k] - Qy) * hy;
        inside = inside | ((kv < cnt) & (dot > (realv)(HULL_EPS)));
        kv = kv + ONE;
    }
    const maskv falls = !((delta <= (realv)(BALANCE_EPS)) | inside);
    if (!ANY(falls))
        return;
    const realv H = p[2] + G[2];
    const realv L = SQRT(delta * delta + H * H);
    const realv Ls = (L > ZERO) ? L : ONE;
    realv phi = (SQRT((realv)(gravity) / Ls) * (delta / Ls)) * (realv)(dt);
    phi = MINV(phi, H / Ls);
    realv s, c;
    stickle_sincos(phi, &s, &c);
    const realv ax = -hy, ay = hx;
    const realv kk = ONE - c;
    const realv M01 = (ax * ay) * kk;
    const realv M[9] = {c + (ax * ax) * kk, M01, ay * s,
                        M01, c + (ay * ay) * kk, -(ax * s),
                        -(ay * s), ax * s, c};
    UNROLL
    for (int col = 0; col < 3; col++) {
        const realv x = R[col], y = R[3 + col], z = R[6 + col];
        UNROLL
        for (int i = 0; i < 3; i++) {
            const realv v = (M[3 * i] * x + M[3 * i + 1] * y) + M[3 * i + 2] * z;
            R[3 * i + col] = falls ? v : R[3 * i + col];
        }
    }
    UNROLL
    for (int v = 0; v < nv; v++) {
        const realv x = rx[v], y = ry[v], z = rz[v];
        const realv nx = (M[0] * x + M[1] * y) + M[2] * z;
        const realv ny = (M[3] * x + M[4] * y) + M[5] * z;
        const realv nz = (M[6] * x + M[7] * y) + M[8] * z;
        rx[v] = falls ? nx : x;
        ry[v] = falls ? ny : y;
        rz[v] = falls ? nz : z;
    }
    const realv px = G[0] + Qx, py = G[1] + Qy;
    const realv vx = -px, vy = -py, vz = p[2];
    const realv mvx = (M[0] * vx + M[1] * vy) + M[2] * vz;
    const realv mvy = (M[3] * vx + M[4] * vy) + M[5] * vz;
    p[0] = falls ? p[0] + (px + mvx) : p[0];
    p[1] = falls ? p[1] + (py + mvy) : p[1];
}

/* World positions w = p + r of every vertex. */
INLINE void place(int nv, const realv p[3], const realv rx[MAX_V],
                  const realv ry[MAX_V], const realv rz[MAX_V], realv wx[MAX_V],
                  realv wy[MAX_V], realv wz[MAX_V])
{
    UNROLL
    for (int v = 0; v < nv; v++) {
        wx[v] = p[0] + rx[v];
        wy[v] = p[1] + ry[v];
        wz[v] = p[2] + rz[v];
    }
}

#if defined(N_GROUPS)
/* The descriptor counters. A lane's touching groups gather as bits (bit g:
 * a vertex of group g touches, a union over the group's vertices; one and and
 * one or per vertex, inside the friction loop that reads the contacts
 * anyway), then each counter dc[g] takes its bit. */
#define GATHER_HITS(hit, groups, c) ((hit) | (MASK_ALL(c) & (maskv)(groups)))

INLINE void add_hits(maskv hit, maskv dc[N_GROUPS])
{
    UNROLL
    for (int g = 0; g < N_GROUPS; g++)
        dc[g] = dc[g] + ((hit >> g) & (maskv)(1));
}

INLINE maskv group_hits(const body_t *b, int nv, const maskv C[MAX_V])
{
    maskv hit = (maskv)(0);
    UNROLL
    for (int v = 0; v < nv; v++)
        hit = GATHER_HITS(hit, b->groups[v], C[v]);
    return hit;
}
#endif

/* One recorded frame: x, y, z and the contact flag of every vertex. */
INLINE void record_frame(__global REAL *out, int nv, const realv wx[MAX_V],
                         const realv wy[MAX_V], const realv wz[MAX_V],
                         const maskv C[MAX_V])
{
    UNROLL
    for (int v = 0; v < nv; v++) {
        VSTORE(wx[v], out, 4 * v);
        VSTORE(wy[v], out, 4 * v + 1);
        VSTORE(wz[v], out, 4 * v + 2);
        VSTORE(MASK_TO_REAL(C[v]), out, 4 * v + 3);
    }
}

__kernel void stickleworld(__global const int *chunks, __global const int *itab,
                           __global const REAL *rtab, __global const REAL *coef,
                           __global REAL *state, __global REAL *fitness,
                           __global REAL *rec, __global REAL *desc,
                           const int load, const int n0,
                           const int n1, const int n_chunks)
{
    const int gid = get_global_id(0);
    if (gid >= n_chunks)
        return;
    __global const int *ch = chunks + CH_INTS * gid;
#if defined(SPEC_ITAB)
    itab_ptr ib = spec_itab;
#else
    itab_ptr ib = itab + ch[CH_IBODY];
#endif
    body_t b;
    b.nb = ib[0];
    b.nv = ib[1];
    b.bi = ib + 2;
    b.groups = ib + 2 + B_INTS * b.nb;
    b.axis = b.groups + b.nv;
    b.br = rtab + ch[CH_RBODY];
    b.dr = b.br + B_REALS * b.nb;
    __global const REAL *wt = rtab + ch[CH_WORLD];
    const REAL cushion = wt[W_CUSHION], gravity = wt[W_GRAVITY], dt = wt[W_DT];
    const REAL acc = wt[W_ACC], acc2 = wt[W_ACC2];
    __global const REAL *tab = wt + W_REALS;
#if defined(SPEC_NS)
    const int ns = SPEC_NS, ns_stride = SPEC_NS;
#else
    const int ns = ch[CH_NS], ns_stride = ch[CH_NS_STRIDE];
#endif
    const int rotation = ch[CH_ROTATION];
    const int last = min(n1, ch[CH_FRAMES]);
    __global const REAL *g = coef + (size_t)ch[CH_COEF] * VW;
    __global REAL *st = state + (size_t)gid * ST_LEN * VW;
    __global REAL *rc = rec + (size_t)(ch[CH_REC] < 0 ? 0 : ch[CH_REC]) * VW;
    const int nv = b.nv;

    realv p[3], R[9], wx[MAX_V], wy[MAX_V], wz[MAX_V], th[MAX_DOF], om[MAX_DOF];
    realv rx[MAX_V], ry[MAX_V], rz[MAX_V];
    maskv C[MAX_V];
    realv com0;
    if (!load) {
        UNROLL
        for (int k = 0; k < 9; k++)
            R[k] = (k % 4 == 0) ? ONE : ZERO;
        p[0] = ZERO;
        p[1] = ZERO;
        pose(&b, g, ns, tab, ns_stride, 0, 1, acc, acc2, th, om, R, rx, ry, rz);
        p[2] = snap(nv, rz);
        contacts(nv, p[2], rz, cushion, C);
        place(nv, p, rx, ry, rz, wx, wy, wz);
        com0 = com_x(&b, wx);
    } else {
        UNROLL
        for (int k = 0; k < 3; k++)
            p[k] = VLOAD(st, ST_P + k);
        UNROLL
        for (int k = 0; k < 9; k++)
            R[k] = VLOAD(st, ST_R + k);
        UNROLL
        for (int v = 0; v < nv; v++) {
            wx[v] = VLOAD(st, ST_W + 3 * v);
            wy[v] = VLOAD(st, ST_W + 3 * v + 1);
            wz[v] = VLOAD(st, ST_W + 3 * v + 2);
            C[v] = VLOAD(st, ST_C + v) > ZERO;
        }
        com0 = VLOAD(st, ST_COM0);
        UNROLL
        for (int j = 0; j < MAX_DOF; j++) {
            th[j] = VLOAD(st, ST_TH + j);
            om[j] = VLOAD(st, ST_OM + j);
        }
    }
#if defined(N_GROUPS)
    maskv dc[N_GROUPS];
    UNROLL
    for (int g = 0; g < N_GROUPS; g++)
        dc[g] = (maskv)(0);
#endif
    const int recording = ch[CH_REC] >= 0;
    if (recording && !load)
        record_frame(rc, nv, wx, wy, wz, C);

    for (int n = n0 + 1; n <= last; n++) {
        pose(&b, g, ns, tab, ns_stride, n, 0, acc, acc2, th, om, R, rx, ry, rz);
        /* friction: mean slip of the previous contacts */
        realv cnt = ZERO, sx = ZERO, sy = ZERO;
#if defined(N_GROUPS)
        maskv hit = (maskv)(0);
#endif
        UNROLL
        for (int v = 0; v < nv; v++) {
            cnt = cnt + MASK_TO_REAL(C[v]);
            sx = sx + (C[v] ? wx[v] - (p[0] + rx[v]) : ZERO);
            sy = sy + (C[v] ? wy[v] - (p[1] + ry[v]) : ZERO);
#if defined(N_GROUPS)
            hit = GATHER_HITS(hit, b.groups[v], C[v]);
#endif
        }
#if defined(N_GROUPS)
        /* these are frame n - 1's contacts: counted from frame n0 + 1 on */
        if (n > n0 + 1)
            add_hits(hit, dc);
#endif
        const maskv some = cnt > ZERO;
        const realv safe = some ? cnt : ONE;
        p[0] = p[0] + (some ? sx / safe : ZERO);
        p[1] = p[1] + (some ? sy / safe : ZERO);
        p[2] = snap(nv, rz);
        contacts(nv, p[2], rz, cushion, C);
        if (rotation) {
            topple(&b, gravity, dt, p, R, rx, ry, rz, C);
            p[2] = snap(nv, rz);
            contacts(nv, p[2], rz, cushion, C);
        }
        place(nv, p, rx, ry, rz, wx, wy, wz);
        if (recording)
            record_frame(rc + (size_t)n * 4 * nv * VW, nv, wx, wy, wz, C);
    }

#if defined(N_GROUPS)
    if (last > n0)
        add_hits(group_hits(&b, nv, C), dc); /* the last frame's contacts */
#endif
    UNROLL
    for (int k = 0; k < 3; k++)
        VSTORE(p[k], st, ST_P + k);
    UNROLL
    for (int k = 0; k < 9; k++)
        VSTORE(R[k], st, ST_R + k);
    UNROLL
    for (int v = 0; v < nv; v++) {
        VSTORE(wx[v], st, ST_W + 3 * v);
        VSTORE(wy[v], st, ST_W + 3 * v + 1);
        VSTORE(wz[v], st, ST_W + 3 * v + 2);
        VSTORE(MASK_TO_REAL(C[v]), st, ST_C + v);
    }
    VSTORE(com0, st, ST_COM0);
    UNROLL
    for (int j = 0; j < MAX_DOF; j++) {
        VSTORE(th[j], st, ST_TH + j);
        VSTORE(om[j], st, ST_OM + j);
    }
    VSTORE(com_x(&b, wx) - com0, fitness, gid);
#if defined(N_GROUPS)
    UNROLL
    for (int g = 0; g < N_GROUPS; g++)
        VSTORE(COUNT_TO_REAL(dc[g]), desc, (size_t)gid * N_GROUPS + g);
#endif
}
