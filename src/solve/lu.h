/* lu.h - private: dense LU with partial pivoting for the small square
 * systems of the models (7x7, 9x9), shared by the Newton solver and the
 * design gradients (implicit function theorem). */
#ifndef KO_SOLVE_LU_H
#define KO_SOLVE_LU_H

#include <float.h>
#include <math.h>

/* The kernels below take the system size n as an argument and are forced
 * inline into one copy per model size (7: hinged, 9: natural) plus a
 * generic one, so that the compiler sees n as a constant and unrolls the
 * 7x7 loops: this halves the cost of a frame. */
#if defined(__GNUC__) && !defined(__clang__)
#define KO_INLINE static inline __attribute__((always_inline))
#define KO_PRAGMA_(x) _Pragma(#x)
#define KO_UNROLL KO_PRAGMA_(GCC unroll 16)
#elif defined(__clang__)
#define KO_INLINE static inline __attribute__((always_inline))
#define KO_UNROLL _Pragma("unroll")
#else
#define KO_INLINE static inline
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
 * zero (the Newton solver's sparse Jacobians: most rows of the natural
 * model's 9x9 at the first steps).  That update would subtract exact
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
