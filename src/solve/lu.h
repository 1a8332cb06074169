/* lu.h - private: dense LU with partial pivoting for the small square
 * systems of the models (7x7, 9x9), shared by the Newton solver and the
 * design gradients (implicit function theorem). */
#ifndef KO_SOLVE_LU_H
#define KO_SOLVE_LU_H

#include <float.h>
#include <math.h>
#include <stdint.h>
#include <string.h>

/* The kernels below take the system size n as an argument and are forced
 * inline into one copy per model size (7: hinged, 9: natural) plus a
 * generic one, so that the compiler sees n as a constant and unrolls the
 * 7x7 loops: this halves the cost of a frame.  KO_NOINLINE keeps a rare
 * path's copy out of its hot caller. */
#if defined(__GNUC__) && !defined(__clang__)
#define KO_INLINE static inline __attribute__((always_inline))
#define KO_NOINLINE static __attribute__((noinline))
#define KO_PRAGMA_(x) _Pragma(#x)
#define KO_UNROLL KO_PRAGMA_(GCC unroll 16)
#elif defined(__clang__)
#define KO_INLINE static inline __attribute__((always_inline))
#define KO_NOINLINE static __attribute__((noinline))
#define KO_UNROLL _Pragma("unroll")
#else
#define KO_INLINE static inline
#define KO_NOINLINE static
#define KO_UNROLL
#endif

/* LU factorisation with partial pivoting, in place: A (n x n row-major)
 * becomes U in its upper triangle and the multipliers of L below it; piv
 * records the row swapped with row k at step k, and dinv the reciprocals
 * of U's diagonal (back substitution then multiplies: a division's latency
 * on the serial chain was a fifth of a frame).  amax is the largest
 * |A_ij|.  Returns 0, or 1 if A is singular to working precision.
 *
 * lu_factor_from does the steps k0.. of it, given tiny = amax * 64 eps;
 * with skip_zero it leaves out the update of a row whose multiplier is
 * zero (the Newton solver's sparse Jacobians: where lu7_factor and
 * lu9_factor below leave their structured paths, and any other size).
 * That update would subtract exact
 * zeros from a finite matrix, so the factors are the same bit for bit
 * but for the sign of a zero; a matrix with an infinity must not be
 * given to it (the Newton solver checks its Jacobians first). */
KO_INLINE int lu_factor_from(int n, double *A, int *piv, double *dinv,
                             double tiny, int k0, int skip_zero)
{
    KO_UNROLL
    for (int k = k0; k < n; k++) {
        int p = k;
        double best = fabs(A[k * n + k]);
        for (int i = k + 1; i < n; i++)
            if (fabs(A[i * n + k]) > best) {
                best = fabs(A[i * n + k]);
                p = i;
            }
        if (!(best > tiny))
            return 1;
        piv[k] = p;
        if (p != k)
            KO_UNROLL
        for (int j = 0; j < n; j++) {
            double t = A[k * n + j];
            A[k * n + j] = A[p * n + j];
            A[p * n + j] = t;
        }
        const double inv = 1.0 / A[k * n + k];
        dinv[k] = inv;
        KO_UNROLL
        for (int i = k + 1; i < n; i++) {
            double l = A[i * n + k] * inv;
            A[i * n + k] = l;
            if (skip_zero && l == 0.0)
                continue; /* the row would lose exact zeros */
            KO_UNROLL
            for (int j = k + 1; j < n; j++)
                A[i * n + j] -= l * A[k * n + j];
        }
    }
    return 0;
}

KO_INLINE int lu_factor(int n, double *A, int *piv, double *dinv, double amax)
{
    if (!(amax > 0.0))
        return 1;
    return lu_factor_from(n, A, piv, dinv, amax * 64.0 * DBL_EPSILON, 0, 0);
}

/* The 7x7 Jacobian of the hinged model (src/model/hinged.c) has 17
 * structural zeros; rows and columns (unknowns Fr Fpl tp tf tx ty alpha):
 *
 *     f0..f2 (forces, moment)  X X X . X X X
 *     f3 (contact x)           . . X X X . X
 *     f4 (contact y)           . . X X . X X
 *     f5 (tangency)            . . X X . . X
 *     f6 (ligament length)     . . . . X X X
 *
 * lu7_factor checks the pattern (any finite 7x7 matrix may come in: the
 * claims below are for finite entries, and the Newton solver checks its
 * Jacobians before factoring them) and then
 * eliminates with partial pivoting as lu_factor does, skipping the
 * products with an entry known to be zero, for the pivot order of 99 % of
 * the factorisations of a design search (one of the first three rows,
 * the other of them, row 5, row 4, then whatever the 3x3 rest picks: over
 * 2,000 designs of problems/hinge_design.yaml 809,035 of 816,924).  At
 * the first step whose pivot differs it continues with lu_factor's dense
 * loop.  The pivots are chosen by the same comparisons on the same
 * values, and a skipped update would have subtracted an exact zero, so
 * the factors are lu_factor's bit for bit (but for the sign of a zero).
 * Returns as lu_factor, and sets *sparse when lu7_apply may skip the
 * zeros of the factors. */
enum { LU7_ZEROS = 17 };
static const unsigned char lu7_zero[LU7_ZEROS] = {
    0 * 7 + 3, 1 * 7 + 3, 2 * 7 + 3, 3 * 7 + 0, 3 * 7 + 1, 3 * 7 + 5,
    4 * 7 + 0, 4 * 7 + 1, 4 * 7 + 4, 5 * 7 + 0, 5 * 7 + 1, 5 * 7 + 4,
    5 * 7 + 5, 6 * 7 + 0, 6 * 7 + 1, 6 * 7 + 2, 6 * 7 + 3};

KO_INLINE void lu7_swap(double *A, int k, int p)
{
    KO_UNROLL
    for (int j = 0; j < 7; j++) {
        double t = A[k * 7 + j];
        A[k * 7 + j] = A[p * 7 + j];
        A[p * 7 + j] = t;
    }
}

KO_INLINE int lu7_factor(double *A, int *piv, double *dinv, double amax,
                         int *sparse)
{
    enum { n = 7 };
    *sparse = 0;
    if (!(amax > 0.0))
        return 1;
    const double tiny = amax * 64.0 * DBL_EPSILON;
    int nz = 0;
    KO_UNROLL
    for (int z = 0; z < LU7_ZEROS; z++)
        nz |= A[lu7_zero[z]] != 0.0;
    if (nz)
        return lu_factor_from(n, A, piv, dinv, tiny, 0, 1);
    /* k = 0: rows 0..2 hold column 0 (and the same pattern) */
    {
        int p = 0;
        double best = fabs(A[0]);
        if (fabs(A[7]) > best) {
            best = fabs(A[7]);
            p = 1;
        }
        if (fabs(A[14]) > best) {
            best = fabs(A[14]);
            p = 2;
        }
        if (!(best > tiny))
            return 1;
        piv[0] = p;
        if (p != 0)
            lu7_swap(A, 0, p);
        const double inv = 1.0 / A[0];
        dinv[0] = inv;
        KO_UNROLL
        for (int i = 1; i < 3; i++) {
            double l = A[i * n] * inv;
            A[i * n] = l;
            KO_UNROLL
            for (int j = 1; j < n; j++)
                if (j != 3)
                    A[i * n + j] -= l * A[j];
        }
    }
    /* k = 1: rows 1 and 2 */
    {
        int p = 1;
        double best = fabs(A[8]);
        if (fabs(A[15]) > best) {
            best = fabs(A[15]);
            p = 2;
        }
        if (!(best > tiny))
            return 1;
        piv[1] = p;
        if (p != 1)
            lu7_swap(A, 1, p);
        const double inv = 1.0 / A[8];
        dinv[1] = inv;
        double l = A[15] * inv;
        A[15] = l;
        A[16] -= l * A[9];
        A[18] -= l * A[11];
        A[19] -= l * A[12];
        A[20] -= l * A[13];
    }
    /* k = 2: rows 2..5; the usual pivot is row 5 (tangency, . . X X . . X) */
    {
        int p = 2;
        double best = fabs(A[2 * n + 2]);
        KO_UNROLL
        for (int i = 3; i < 6; i++)
            if (fabs(A[i * n + 2]) > best) {
                best = fabs(A[i * n + 2]);
                p = i;
            }
        if (p != 5)
            return lu_factor_from(n, A, piv, dinv, tiny, 2, 1);
        if (!(best > tiny))
            return 1;
        piv[2] = 5;
        lu7_swap(A, 2, 5);
        const double inv = 1.0 / A[2 * n + 2];
        dinv[2] = inv;
        KO_UNROLL
        for (int i = 3; i < 6; i++) {
            double l = A[i * n + 2] * inv;
            A[i * n + 2] = l;
            A[i * n + 3] -= l * A[2 * n + 3];
            A[i * n + 6] -= l * A[2 * n + 6];
        }
    }
    /* k = 3: rows 3..5; the usual pivot is row 4 (contact y, X . X X) */
    {
        int p = 3;
        double best = fabs(A[3 * n + 3]);
        KO_UNROLL
        for (int i = 4; i < 6; i++)
            if (fabs(A[i * n + 3]) > best) {
                best = fabs(A[i * n + 3]);
                p = i;
            }
        if (p != 4)
            return lu_factor_from(n, A, piv, dinv, tiny, 3, 1);
        if (!(best > tiny))
            return 1;
        piv[3] = 4;
        lu7_swap(A, 3, 4);
        const double inv = 1.0 / A[3 * n + 3];
        dinv[3] = inv;
        KO_UNROLL
        for (int i = 4; i < 6; i++) {
            double l = A[i * n + 3] * inv;
            A[i * n + 3] = l;
            A[i * n + 5] -= l * A[3 * n + 5];
            A[i * n + 6] -= l * A[3 * n + 6];
        }
    }
    *sparse = 1;
    return lu_factor_from(n, A, piv, dinv, tiny, 4, 0); /* dense: 3x3 */
}

/* lu_apply for factors from lu7_factor with *sparse set: the products
 * with L's and U's known zeros left out (each would subtract an exact
 * zero). */
KO_INLINE void lu7_apply_sparse(const double *LU, const int *piv,
                                const double *dinv, double *b)
{
    enum { n = 7 };
    KO_UNROLL
    for (int k = 0; k < n; k++) {
        int p = piv[k];
        if (p != k) {
            double t = b[k];
            b[k] = b[p];
            b[p] = t;
        }
    }
    /* L: rows 2 and 3 end as the tangency and contact-y rows, zero in
     * columns 0 and 1; rows 4..6 are taken dense (the pivots of steps 4
     * and 5 may exchange them).  Each b[i] is updated in the order of k,
     * as in lu_apply. */
    b[1] -= LU[1 * n + 0] * b[0];
    KO_UNROLL
    for (int i = 4; i < n; i++)
        b[i] -= LU[i * n + 0] * b[0];
    KO_UNROLL
    for (int i = 4; i < n; i++)
        b[i] -= LU[i * n + 1] * b[1];
    KO_UNROLL
    for (int k = 2; k < n; k++)
        KO_UNROLL
    for (int i = k + 1; i < n; i++)
        b[i] -= LU[i * n + k] * b[k];
    /* U: rows 4..6 dense; row 3 columns 5, 6; row 2 columns 3, 6; rows
     * 0 and 1 all but column 3 */
    b[6] = b[6] * dinv[6];
    b[5] = (b[5] - LU[5 * n + 6] * b[6]) * dinv[5];
    {
        double s = b[4];
        s -= LU[4 * n + 5] * b[5];
        s -= LU[4 * n + 6] * b[6];
        b[4] = s * dinv[4];
    }
    {
        double s = b[3];
        s -= LU[3 * n + 5] * b[5];
        s -= LU[3 * n + 6] * b[6];
        b[3] = s * dinv[3];
    }
    {
        double s = b[2];
        s -= LU[2 * n + 3] * b[3];
        s -= LU[2 * n + 6] * b[6];
        b[2] = s * dinv[2];
    }
    {
        double s = b[1];
        s -= LU[1 * n + 2] * b[2];
        s -= LU[1 * n + 4] * b[4];
        s -= LU[1 * n + 5] * b[5];
        s -= LU[1 * n + 6] * b[6];
        b[1] = s * dinv[1];
    }
    {
        double s = b[0];
        s -= LU[0 * n + 1] * b[1];
        s -= LU[0 * n + 2] * b[2];
        s -= LU[0 * n + 4] * b[4];
        s -= LU[0 * n + 5] * b[5];
        s -= LU[0 * n + 6] * b[6];
        b[0] = s * dinv[0];
    }
}

/* The 9x9 Jacobian of the natural model (src/model/natural.c) has 52
 * structural zeros; rows and columns (unknowns Fr Fpl h tx ty phi1 phi2
 * alpha beta):
 *
 *     f0, f1 (forces)          X X . . . . . X X
 *     f2 (moment)              . X X . . . . X X
 *     f3 (TF contact x)        . . . X . X . . .
 *     f4 (TF contact y)        . . . . X X . . .
 *     f5 (TF tangency)         . . . . . X . . .
 *     f6 (PF contact x)        . . X X . . X X X
 *     f7 (PF contact y)        . . X . X . X X X
 *     f8 (PF tangency)         . . . . . . X X .
 *
 * lu9_factor is lu7_factor's counterpart: it checks the pattern, then
 * eliminates with partial pivoting as lu_factor does, leaving out the
 * products with an entry known to be zero, for the pivot order of every
 * factorisation of the natural_yz sweep (piv = 0 or 1, 1, 7, 3, 4, 6, 8,
 * then whatever the 2x2 rest picks: the rows of PF contact y, TF contact
 * x and y, PF contact x and PF tangency take the pivots of steps 2..6 in
 * turn).  At the first step whose pivot differs it continues with
 * lu_factor's dense loop (skipping zero multipliers).  The pivots are
 * chosen by the same comparisons on the same values, and a skipped update
 * would have subtracted an exact zero, so the factors are lu_factor's bit
 * for bit (but for the sign of a zero).  Returns as lu_factor, and sets
 * *sparse when lu9_apply_sparse may skip the zeros of the factors. */
enum { LU9_ZEROS = 52 };
static const unsigned char lu9_zero[LU9_ZEROS] = {
    0 * 9 + 2, 0 * 9 + 3, 0 * 9 + 4, 0 * 9 + 5, 0 * 9 + 6,
    1 * 9 + 2, 1 * 9 + 3, 1 * 9 + 4, 1 * 9 + 5, 1 * 9 + 6,
    2 * 9 + 0, 2 * 9 + 3, 2 * 9 + 4, 2 * 9 + 5, 2 * 9 + 6,
    3 * 9 + 0, 3 * 9 + 1, 3 * 9 + 2, 3 * 9 + 4, 3 * 9 + 6, 3 * 9 + 7, 3 * 9 + 8,
    4 * 9 + 0, 4 * 9 + 1, 4 * 9 + 2, 4 * 9 + 3, 4 * 9 + 6, 4 * 9 + 7, 4 * 9 + 8,
    5 * 9 + 0, 5 * 9 + 1, 5 * 9 + 2, 5 * 9 + 3, 5 * 9 + 4, 5 * 9 + 6, 5 * 9 + 7,
    5 * 9 + 8,
    6 * 9 + 0, 6 * 9 + 1, 6 * 9 + 4, 6 * 9 + 5,
    7 * 9 + 0, 7 * 9 + 1, 7 * 9 + 3, 7 * 9 + 5,
    8 * 9 + 0, 8 * 9 + 1, 8 * 9 + 2, 8 * 9 + 3, 8 * 9 + 4, 8 * 9 + 5, 8 * 9 + 8};

/* Exchanges rows k and p of a 9x9 matrix in the columns of the bit mask
 * cols (a constant; the other columns hold zeros in both rows). */
KO_INLINE void lu9_swap(double *A, int k, int p, unsigned cols)
{
    KO_UNROLL
    for (int j = 0; j < 9; j++)
        if (cols >> j & 1u) {
            double t = A[k * 9 + j];
            A[k * 9 + j] = A[p * 9 + j];
            A[p * 9 + j] = t;
        }
}
#define LU9_COLS(a, b, c, d, e, f, g, h, i)                                    \
    (unsigned)((a) | (b) << 1 | (c) << 2 | (d) << 3 | (e) << 4 | (f) << 5 |    \
               (g) << 6 | (h) << 7 | (i) << 8)

KO_INLINE int lu9_factor(double *A, int *piv, double *dinv, double amax,
                         int *sparse)
{
    enum { n = 9 };
#define A_(i, j) A[(i) * n + (j)]
    *sparse = 0;
    if (!(amax > 0.0))
        return 1;
    const double tiny = amax * 64.0 * DBL_EPSILON;
    /* The pattern: the entries' bits or-ed together, the sign bit left
     * out (a -0.0 is a zero); an entry != 0.0, a NaN too, sets another
     * bit.  This is A[z] != 0.0 for every z at a fifth of the cost (about
     * one instruction an entry instead of a comparison, a flag and an or:
     * 65 instructions a check against 314, callgrind). */
    uint64_t bits = 0;
    KO_UNROLL
    for (int z = 0; z < LU9_ZEROS; z++) {
        uint64_t u;
        memcpy(&u, &A[lu9_zero[z]], sizeof u);
        bits |= u;
    }
    if (bits << 1)
        return lu_factor_from(n, A, piv, dinv, tiny, 0, 1);
    /* k = 0: rows 0 and 1 hold column 0 (and the same pattern) */
    {
        int p = 0;
        double best = fabs(A_(0, 0));
        if (fabs(A_(1, 0)) > best) {
            best = fabs(A_(1, 0));
            p = 1;
        }
        if (!(best > tiny))
            return 1;
        piv[0] = p;
        if (p != 0)
            lu9_swap(A, 0, 1, LU9_COLS(1, 1, 0, 0, 0, 0, 0, 1, 1));
        const double inv = 1.0 / A_(0, 0);
        dinv[0] = inv;
        const double l = A_(1, 0) * inv;
        A_(1, 0) = l;
        A_(1, 1) -= l * A_(0, 1);
        A_(1, 7) -= l * A_(0, 7);
        A_(1, 8) -= l * A_(0, 8);
    }
    /* k = 1: rows 1 and 2; the usual pivot is row 1 */
    {
        if (fabs(A_(2, 1)) > fabs(A_(1, 1)))
            return lu_factor_from(n, A, piv, dinv, tiny, 1, 1);
        if (!(fabs(A_(1, 1)) > tiny))
            return 1;
        piv[1] = 1;
        const double inv = 1.0 / A_(1, 1);
        dinv[1] = inv;
        const double l = A_(2, 1) * inv;
        A_(2, 1) = l;
        A_(2, 7) -= l * A_(1, 7);
        A_(2, 8) -= l * A_(1, 8);
    }
    /* k = 2: rows 2, 6 and 7; the usual pivot is row 7 (PF contact y,
     * . . X . X . X X X), swapped with the moment row */
    {
        int p = 2;
        double best = fabs(A_(2, 2));
        if (fabs(A_(6, 2)) > best) {
            best = fabs(A_(6, 2));
            p = 6;
        }
        if (fabs(A_(7, 2)) > best) {
            best = fabs(A_(7, 2));
            p = 7;
        }
        if (p != 7)
            return lu_factor_from(n, A, piv, dinv, tiny, 2, 1);
        if (!(best > tiny))
            return 1;
        piv[2] = 7;
        lu9_swap(A, 2, 7, LU9_COLS(0, 1, 1, 0, 1, 0, 1, 1, 1));
        const double inv = 1.0 / A_(2, 2);
        dinv[2] = inv;
        KO_UNROLL
        for (int i = 6; i < 8; i++) {
            const double l = A_(i, 2) * inv;
            A_(i, 2) = l;
            A_(i, 4) -= l * A_(2, 4);
            A_(i, 6) -= l * A_(2, 6);
            A_(i, 7) -= l * A_(2, 7);
            A_(i, 8) -= l * A_(2, 8);
        }
    }
    /* k = 3: rows 3 and 6; the usual pivot is row 3 (TF contact x,
     * . . . X . X) */
    {
        if (fabs(A_(6, 3)) > fabs(A_(3, 3)))
            return lu_factor_from(n, A, piv, dinv, tiny, 3, 1);
        if (!(fabs(A_(3, 3)) > tiny))
            return 1;
        piv[3] = 3;
        const double inv = 1.0 / A_(3, 3);
        dinv[3] = inv;
        const double l = A_(6, 3) * inv;
        A_(6, 3) = l;
        A_(6, 5) -= l * A_(3, 5);
    }
    /* k = 4: rows 4, 6 and 7; the usual pivot is row 4 (TF contact y,
     * . . . . X X) */
    {
        int p = 4;
        double best = fabs(A_(4, 4));
        KO_UNROLL
        for (int i = 6; i < 8; i++)
            if (fabs(A_(i, 4)) > best) {
                best = fabs(A_(i, 4));
                p = i;
            }
        if (p != 4)
            return lu_factor_from(n, A, piv, dinv, tiny, 4, 1);
        if (!(best > tiny))
            return 1;
        piv[4] = 4;
        const double inv = 1.0 / A_(4, 4);
        dinv[4] = inv;
        KO_UNROLL
        for (int i = 6; i < 8; i++) {
            const double l = A_(i, 4) * inv;
            A_(i, 4) = l;
            A_(i, 5) -= l * A_(4, 5);
        }
    }
    /* k = 5: rows 5, 6 and 7; the usual pivot is row 6 (what is left of
     * PF contact x, . . . . . X X X X), swapped with the TF tangency */
    {
        int p = 5;
        double best = fabs(A_(5, 5));
        KO_UNROLL
        for (int i = 6; i < 8; i++)
            if (fabs(A_(i, 5)) > best) {
                best = fabs(A_(i, 5));
                p = i;
            }
        if (p != 6)
            return lu_factor_from(n, A, piv, dinv, tiny, 5, 1);
        if (!(best > tiny))
            return 1;
        piv[5] = 6;
        lu9_swap(A, 5, 6, LU9_COLS(0, 0, 1, 1, 1, 1, 1, 1, 1));
        const double inv = 1.0 / A_(5, 5);
        dinv[5] = inv;
        KO_UNROLL
        for (int i = 6; i < 8; i++) {
            const double l = A_(i, 5) * inv;
            A_(i, 5) = l;
            A_(i, 6) -= l * A_(5, 6);
            A_(i, 7) -= l * A_(5, 7);
            A_(i, 8) -= l * A_(5, 8);
        }
    }
    /* k = 6: rows 6..8; the usual pivot is row 8 (PF tangency,
     * . . . . . . X X .), swapped with the TF tangency */
    {
        int p = 6;
        double best = fabs(A_(6, 6));
        KO_UNROLL
        for (int i = 7; i < 9; i++)
            if (fabs(A_(i, 6)) > best) {
                best = fabs(A_(i, 6));
                p = i;
            }
        if (p != 8)
            return lu_factor_from(n, A, piv, dinv, tiny, 6, 1);
        if (!(best > tiny))
            return 1;
        piv[6] = 8;
        lu9_swap(A, 6, 8, LU9_COLS(0, 0, 0, 0, 0, 1, 1, 1, 1));
        const double inv = 1.0 / A_(6, 6);
        dinv[6] = inv;
        KO_UNROLL
        for (int i = 7; i < 9; i++) {
            const double l = A_(i, 6) * inv;
            A_(i, 6) = l;
            A_(i, 7) -= l * A_(6, 7);
        }
    }
    /* k = 7, 8: the 2x2 rest, dense; its rows are zero in columns 0 and 3 */
    {
        int p = 7;
        double best = fabs(A_(7, 7));
        if (fabs(A_(8, 7)) > best) {
            best = fabs(A_(8, 7));
            p = 8;
        }
        if (!(best > tiny))
            return 1;
        piv[7] = p;
        if (p != 7)
            lu9_swap(A, 7, 8, LU9_COLS(0, 1, 1, 0, 1, 1, 1, 1, 1));
        const double inv = 1.0 / A_(7, 7);
        dinv[7] = inv;
        const double l = A_(8, 7) * inv;
        A_(8, 7) = l;
        A_(8, 8) -= l * A_(7, 8);
        if (!(fabs(A_(8, 8)) > tiny))
            return 1;
        piv[8] = 8;
        dinv[8] = 1.0 / A_(8, 8);
    }
#undef A_
    *sparse = 1;
    return 0;
}
#undef LU9_COLS

/* lu_apply for factors from lu9_factor with *sparse set: the products
 * with L's and U's known zeros left out (each would subtract an exact
 * zero).  Each b[i] is updated in the order of k, and each sum of back
 * substitution taken in the order of j, as in lu_apply.  So y is
 * lu_apply's but for the sign of a zero: where b holds a -0.0 (the
 * Newton step -f of a residual that is exactly +0.0), the skipped
 * x - (+-0) can leave a zero of y with the other sign (about 1 % of
 * random pattern matrices with such a b; no sweep output changed). */
KO_INLINE void lu9_apply_sparse(const double *LU, const int *piv,
                                const double *dinv, double *b)
{
    enum { n = 9 };
#define U_(i, j) LU[(i) * n + (j)]
#define SWAP_(i, j)                                                            \
    do {                                                                       \
        double t = b[i];                                                       \
        b[i] = b[j];                                                           \
        b[j] = t;                                                              \
    } while (0)
    /* the interchanges in the order of k; lu9_factor's structured path
     * leaves only those of steps 0 and 7 open */
    if (piv[0] != 0)
        SWAP_(0, 1);
    SWAP_(2, 7);
    SWAP_(5, 6);
    SWAP_(6, 8);
    if (piv[7] != 7)
        SWAP_(7, 8);
#undef SWAP_
    /* L: row 1 column 0; row 5 (PF contact x) columns 2..4; rows 7 and 8
     * (the moment row and the TF tangency, in the order of the last
     * pivot) all but columns 0 and 3; rows 2, 3, 4 and 6 none */
    b[1] -= U_(1, 0) * b[0];
    b[5] -= U_(5, 2) * b[2];
    b[5] -= U_(5, 3) * b[3];
    b[5] -= U_(5, 4) * b[4];
    KO_UNROLL
    for (int i = 7; i < n; i++) {
        b[i] -= U_(i, 1) * b[1];
        b[i] -= U_(i, 2) * b[2];
        b[i] -= U_(i, 4) * b[4];
        b[i] -= U_(i, 5) * b[5];
        b[i] -= U_(i, 6) * b[6];
    }
    b[8] -= U_(8, 7) * b[7];
    /* U: rows 7, 8 dense; row 6 column 7; row 5 columns 6..8; rows 4 and
     * 3 column 5; row 2 columns 4, 6..8; rows 1 and 0 columns 7, 8 (and
     * row 0 column 1) */
    b[8] = b[8] * dinv[8];
    b[7] = (b[7] - U_(7, 8) * b[8]) * dinv[7];
    b[6] = (b[6] - U_(6, 7) * b[7]) * dinv[6];
    {
        double s = b[5];
        s -= U_(5, 6) * b[6];
        s -= U_(5, 7) * b[7];
        s -= U_(5, 8) * b[8];
        b[5] = s * dinv[5];
    }
    b[4] = (b[4] - U_(4, 5) * b[5]) * dinv[4];
    b[3] = (b[3] - U_(3, 5) * b[5]) * dinv[3];
    {
        double s = b[2];
        s -= U_(2, 4) * b[4];
        s -= U_(2, 6) * b[6];
        s -= U_(2, 7) * b[7];
        s -= U_(2, 8) * b[8];
        b[2] = s * dinv[2];
    }
    {
        double s = b[1];
        s -= U_(1, 7) * b[7];
        s -= U_(1, 8) * b[8];
        b[1] = s * dinv[1];
    }
    {
        double s = b[0];
        s -= U_(0, 1) * b[1];
        s -= U_(0, 7) * b[7];
        s -= U_(0, 8) * b[8];
        b[0] = s * dinv[0];
    }
#undef U_
}

/* Solves A y = b with the factors from lu_factor; b becomes y. */
KO_INLINE void lu_apply(int n, const double *LU, const int *piv,
                        const double *dinv, double *b)
{
    /* The factorisation swapped whole rows, L's multipliers included, so
     * all interchanges come first (as LAPACK's getrs), then L y = P b. */
    for (int k = 0; k < n; k++) {
        int p = piv[k];
        if (p != k) {
            double t = b[k];
            b[k] = b[p];
            b[p] = t;
        }
    }
    KO_UNROLL
    for (int k = 0; k < n; k++)
        KO_UNROLL
    for (int i = k + 1; i < n; i++)
        b[i] -= LU[i * n + k] * b[k];
    KO_UNROLL
    for (int k = n - 1; k >= 0; k--) {
        double s = b[k];
        KO_UNROLL
        for (int j = k + 1; j < n; j++)
            s -= LU[k * n + j] * b[j];
        b[k] = s * dinv[k];
    }
}

#endif
