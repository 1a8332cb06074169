/*
 * test_lu.c - the structured 7x7 and 9x9 LUs of the Newton solver
 * (lu7_factor, lu7_apply_sparse, lu9_factor, lu9_apply_sparse in
 * src/solve/lu.h) against the dense LU with partial pivoting they stand
 * in for (lu_factor, lu_apply).
 *
 * The structured code claims the dense code's factors and solutions bit
 * for bit (but for the sign of a zero): it makes the same pivot
 * comparisons on the same values and leaves out only products with an
 * exact zero.  The independent reference is therefore the dense code,
 * compared with ==, on the hinged model's own weighted Jacobians at
 * random states, on matrices of the pattern with random entries (which
 * reach the fallback at every step, and singular ones), and on matrices
 * without the pattern (which must take the dense path); likewise the 9x9
 * on the natural model's Jacobians.  Also the dense elimination that
 * skips rows with a zero multiplier, on sparse random 9x9 matrices.
 */
#include <setjmp.h>
#include <stdarg.h>
#include <stddef.h>
#include <stdint.h>
#include <cmocka.h>

#include <math.h>
#include <string.h>

#include "kneeopt/hinged.h"
#include "kneeopt/model.h"
#include "kneeopt/natural.h"
#include "kneeopt/solver.h"
#include "kneeopt/status.h"
#include "solve/lu.h"

static double urand(uint64_t *s)
{
    *s ^= *s << 13;
    *s ^= *s >> 7;
    *s ^= *s << 17;
    return (double)(*s >> 11) / 9007199254740992.0;
}

typedef struct tally {
    long sparse, fallback, singular;
} tally;

/* Factors A both ways, solves for b both ways; every entry equal. */
static void same_as_dense(const double *A, const double *b, tally *t)
{
    double Ad[49], As[49], yd[7], ys[7], dd[7], ds[7];
    int pd[7], ps[7], sparse = -1;
    double amax = 0.0;
    for (int i = 0; i < 49; i++)
        amax = fmax(amax, fabs(A[i]));
    memcpy(Ad, A, sizeof Ad);
    memcpy(As, A, sizeof As);
    int rd = lu_factor(7, Ad, pd, dd, amax);
    int rs = lu7_factor(As, ps, ds, amax, &sparse);
    assert_int_equal(rs, rd);
    if (rd) {
        t->singular++;
        return;
    }
    for (int k = 0; k < 7; k++) {
        assert_int_equal(ps[k], pd[k]);
        assert_true(ds[k] == dd[k]);
    }
    for (int i = 0; i < 49; i++)
        assert_true(As[i] == Ad[i]);
    memcpy(yd, b, sizeof yd);
    memcpy(ys, b, sizeof ys);
    lu_apply(7, Ad, pd, dd, yd);
    if (sparse)
        lu7_apply_sparse(As, ps, ds, ys);
    else
        lu_apply(7, As, ps, ds, ys);
    for (int i = 0; i < 7; i++)
        assert_true(ys[i] == yd[i]);
    if (sparse)
        t->sparse++;
    else
        t->fallback++;
}

static void structured_lu_equals_dense_on_hinged_jacobians(void **state)
{
    (void)state;
    ko_hinged_params p;
    ko_model *m = NULL;
    char err[256];
    ko_hinged_params_thesis(&p);
    assert_int_equal(
        ko_model_create(ko_hinged_class(), &p, &m, err, sizeof err), KO_OK);
    double lb[7], ub[7], w[7], x0[7];
    m->cls->bounds(m->self, lb, ub);
    m->cls->defaults(m->self, w, x0);
    uint64_t seed = 0x2545F4914F6CDD1Dull;
    tally t = {0};
    for (int k = 0; k < 20000; k++) {
        double x[7], f[7], J[49], b[7];
        double theta = 90.0 * urand(&seed);
        x[0] = -500 + 3000 * urand(&seed);
        x[1] = -500 + 3000 * urand(&seed);
        x[2] = lb[2] + (ub[2] - lb[2]) * urand(&seed);
        x[3] = lb[3] + (ub[3] - lb[3]) * urand(&seed);
        x[4] = -3 + 3 * urand(&seed);
        x[5] = 5 + 8 * urand(&seed);
        x[6] = -40 + 120 * urand(&seed);
        ko_frame_ctx ctx;
        assert_int_equal(ko_model_frame(m, theta, 1000.0, &ctx), 0);
        if (m->cls->residual(m->self, &ctx, x, f, J) != 0)
            continue;
        for (int i = 0; i < 7; i++) {
            for (int j = 0; j < 7; j++)
                J[i * 7 + j] *= w[i]; /* as the solver weights it */
            b[i] = -w[i] * f[i];
        }
        same_as_dense(J, b, &t);
    }
    print_message("hinged: %ld structured, %ld dense, %ld singular\n",
                  t.sparse, t.fallback, t.singular);
    /* both paths exercised on real Jacobians */
    assert_true(t.sparse > 1000);
    assert_true(t.fallback > 100);
    ko_model_destroy(m);
}

static void structured_lu_equals_dense_on_random_matrices(void **state)
{
    (void)state;
    uint64_t seed = 0x9E3779B97F4A7C15ull;
    tally t = {0};
    for (int k = 0; k < 200000; k++) {
        double A[49], b[7];
        /* entries of widely varying size, so that every pivot choice of
         * every step occurs; a few rows or columns made (nearly) zero */
        for (int i = 0; i < 49; i++)
            A[i] = (urand(&seed) - 0.5) * pow(10.0, 4.0 * urand(&seed) - 2.0);
        for (int i = 0; i < 7; i++)
            b[i] = urand(&seed) - 0.5;
        if (k % 2 == 0) {
            for (int z = 0; z < LU7_ZEROS; z++)
                A[lu7_zero[z]] = 0.0;
            if (k % 4 == 0) { /* favour the usual pivots of steps 2, 3 */
                A[5 * 7 + 2] *= 1e3;
                A[4 * 7 + 3] *= 1e3;
            }
        }
        else if (k % 11 == 1)
            A[lu7_zero[k % LU7_ZEROS]] = 1e-300; /* the pattern broken */
        if (k % 13 == 0) {
            int j = (k / 13) % 7;
            for (int i = 0; i < 7; i++)
                A[i * 7 + j] *= 1e-20; /* singular to working precision */
        }
        same_as_dense(A, b, &t);
    }
    print_message("random: %ld structured, %ld dense, %ld singular\n",
                  t.sparse, t.fallback, t.singular);
    assert_true(t.sparse > 10000);
    assert_true(t.fallback > 10000);
    assert_true(t.singular > 1000);
}

/* lu_factor_from with skip_zero (the Newton solver's dense path, e.g. the
 * natural model's 9x9) against lu_factor, on sparse random 9x9 matrices:
 * the same factors and solutions. */
static void skipping_zero_multipliers_changes_nothing(void **state)
{
    (void)state;
    uint64_t seed = 0xD1B54A32D192ED03ull;
    long skipped_some = 0;
    for (int k = 0; k < 100000; k++) {
        enum { N = 9 };
        double A[N * N], Ad[N * N], As[N * N], b[N], yd[N], ys[N];
        double dd[N], ds[N], amax = 0.0;
        int pd[N], ps[N];
        const double keep = 0.2 + 0.7 * urand(&seed); /* density */
        int zero_col0 = 0;
        for (int i = 0; i < N * N; i++) {
            A[i] = urand(&seed) < keep ? (urand(&seed) - 0.5) *
                                             pow(10.0, 4.0 * urand(&seed) - 2.0)
                                       : 0.0;
            amax = fmax(amax, fabs(A[i]));
        }
        for (int i = 1; i < N; i++)
            zero_col0 += A[i * N] == 0.0;
        skipped_some += zero_col0 > 0;
        for (int i = 0; i < N; i++)
            b[i] = urand(&seed) - 0.5;
        memcpy(Ad, A, sizeof A);
        memcpy(As, A, sizeof A);
        int rd = lu_factor(N, Ad, pd, dd, amax);
        int rs = amax > 0.0 ? lu_factor_from(N, As, ps, ds,
                                             amax * 64.0 * DBL_EPSILON, 0, 1)
                            : 1;
        assert_int_equal(rs, rd);
        if (rd)
            continue;
        for (int i = 0; i < N; i++) {
            assert_int_equal(ps[i], pd[i]);
            assert_true(ds[i] == dd[i]);
        }
        for (int i = 0; i < N * N; i++)
            assert_true(As[i] == Ad[i]);
        memcpy(yd, b, sizeof b);
        memcpy(ys, b, sizeof b);
        lu_apply(N, Ad, pd, dd, yd);
        lu_apply(N, As, ps, ds, ys);
        for (int i = 0; i < N; i++)
            assert_true(ys[i] == yd[i]);
    }
    assert_true(skipped_some > 50000);
}

/* The pattern of lu7_factor, written out here from the hinged model's
 * equations (rows f0..f6, columns Fr Fpl tp tf tx ty alpha) rather than
 * taken from lu7_zero, so that a position missing from (or wrong in) the
 * code's list fails below. */
static const char *const hinged_pattern[7] = {
    "XXX.XXX", "XXX.XXX", "XXX.XXX", "..XXX.X", "..XX.XX", "..XX..X",
    "....XXX"};

static void fill_pattern(double *A, uint64_t *seed, int small_ints)
{
    for (int i = 0; i < 7; i++)
        for (int j = 0; j < 7; j++) {
            double v = small_ints ? floor(5.0 * urand(seed)) - 2.0
                                  : (urand(seed) - 0.5) *
                                        pow(10.0, 4.0 * urand(seed) - 2.0);
            A[i * 7 + j] = hinged_pattern[i][j] == 'X' ? v : 0.0;
        }
}

static void code_pattern_is_the_models(void **state)
{
    (void)state;
    int zeros = 0;
    for (int i = 0; i < 7; i++)
        for (int j = 0; j < 7; j++) {
            int listed = 0;
            for (int z = 0; z < LU7_ZEROS; z++)
                listed |= lu7_zero[z] == i * 7 + j;
            assert_int_equal(listed, hinged_pattern[i][j] == '.');
            zeros += hinged_pattern[i][j] == '.';
        }
    assert_int_equal(zeros, LU7_ZEROS);
}

/* A matrix of the pattern but for one unexpected nonzero, at each of the
 * 17 positions in turn, of any size (1e-300 up): the check must send it
 * to the dense path (*sparse stays 0), with the dense factors.  A signed
 * zero in the pattern's places is a zero. */
static void one_unexpected_nonzero_takes_the_dense_path(void **state)
{
    (void)state;
    uint64_t seed = 0x123456789ABCDEFull;
    tally t = {0};
    for (int k = 0; k < 20000; k++) {
        double A[49], b[7];
        fill_pattern(A, &seed, 0);
        A[5 * 7 + 2] *= 1e3; /* the usual pivots, so that the */
        A[4 * 7 + 3] *= 1e3; /* structured path would run to its end */
        for (int i = 0; i < 7; i++)
            b[i] = urand(&seed) - 0.5;
        const int z = lu7_zero[k % LU7_ZEROS];
        const double v[4] = {1e-300, -1e-3, 1.0, 1e6};
        A[z] = v[(k / LU7_ZEROS) % 4];
        long before = t.fallback + t.singular;
        same_as_dense(A, b, &t);
        assert_int_equal(t.fallback + t.singular, before + 1);
    }
    assert_true(t.fallback > 15000);
    /* -0.0 in every structural place: the structured path, same result */
    tally u = {0};
    for (int k = 0; k < 2000; k++) {
        double A[49], b[7];
        fill_pattern(A, &seed, 0);
        A[5 * 7 + 2] *= 1e3;
        A[4 * 7 + 3] *= 1e3;
        for (int z = 0; z < LU7_ZEROS; z++)
            A[lu7_zero[z]] = -0.0;
        for (int i = 0; i < 7; i++)
            b[i] = urand(&seed) - 0.5;
        same_as_dense(A, b, &u);
    }
    assert_true(u.sparse > 1500);
}

/* Small integer entries: ties between candidate pivots (the first row
 * wins in both), exact cancellations and exactly singular matrices
 * (a pivot of exactly zero) at every step. */
static void ties_and_exact_singular_pivots(void **state)
{
    (void)state;
    uint64_t seed = 0xFEDCBA9876543210ull;
    tally t = {0};
    for (int k = 0; k < 100000; k++) {
        double A[49], b[7];
        fill_pattern(A, &seed, 1);
        for (int i = 0; i < 7; i++)
            b[i] = floor(5.0 * urand(&seed)) - 2.0;
        same_as_dense(A, b, &t);
    }
    print_message("integers: %ld structured, %ld dense, %ld singular\n",
                  t.sparse, t.fallback, t.singular);
    assert_true(t.sparse > 1000);
    assert_true(t.fallback > 1000);
    assert_true(t.singular > 1000);
}

/* ---- the natural model's 9x9 (lu9_factor, lu9_apply_sparse) ---- */

typedef struct tally9 {
    long sparse, fallback, singular;
    long first_other[9]; /* dense pivots first leaving the usual order at k */
} tally9;

/* The usual pivot order of lu9_factor (step 0 may take row 0 or 1, and
 * steps 7 and 8 are the dense rest): -1 where any row will do. */
static const int usual9[9] = {-1, 1, 7, 3, 4, 6, 8, -1, -1};

/* Factors A both ways, solves for b both ways; every entry equal. */
static void same_as_dense9(const double *A, const double *b, tally9 *t)
{
    enum { N = 9 };
    double Ad[N * N], As[N * N], yd[N], ys[N], dd[N], ds[N];
    int pd[N], ps[N], sparse = -1;
    double amax = 0.0;
    for (int i = 0; i < N * N; i++)
        amax = fmax(amax, fabs(A[i]));
    memcpy(Ad, A, sizeof Ad);
    memcpy(As, A, sizeof As);
    int rd = lu_factor(N, Ad, pd, dd, amax);
    int rs = lu9_factor(As, ps, ds, amax, &sparse);
    assert_int_equal(rs, rd);
    assert_true(sparse == 0 || sparse == 1);
    if (rd) {
        assert_int_equal(sparse, 0); /* never set for a singular matrix */
        t->singular++;
        return;
    }
    for (int k = 0; k < N; k++) {
        assert_int_equal(ps[k], pd[k]);
        assert_true(ds[k] == dd[k]);
    }
    for (int i = 0; i < N * N; i++)
        assert_true(As[i] == Ad[i]);
    memcpy(yd, b, sizeof yd);
    memcpy(ys, b, sizeof ys);
    lu_apply(N, Ad, pd, dd, yd);
    if (sparse)
        lu9_apply_sparse(As, ps, ds, ys);
    else
        lu_apply(N, As, ps, ds, ys);
    for (int i = 0; i < N; i++)
        assert_true(ys[i] == yd[i]);
    if (sparse)
        t->sparse++;
    else
        t->fallback++;
    for (int k = 0; k < N; k++)
        if (usual9[k] >= 0 && pd[k] != usual9[k]) {
            t->first_other[k]++;
            break;
        }
}

/* The pattern of lu9_factor, written out here from the natural model's
 * equations (src/model/natural.c: rows f0..f8, columns Fr Fpl h tx ty
 * phi1 phi2 alpha beta) rather than taken from lu9_zero, so that a
 * position missing from (or wrong in) the code's list fails below. */
static const char *const natural_pattern[9] = {
    "XX.....XX", /* f0: -ca Fr - sb Fpl + st fq */
    "XX.....XX", /* f1: sa Fr - cb Fpl + ct fq */
    ".XX....XX", /* f2: moment, Fpl and h with alpha, beta */
    "...X.X...", /* f3: TF contact x: tx, phi1 */
    "....XX...", /* f4: TF contact y: ty, phi1 */
    ".....X...", /* f5: TF tangency: phi1 */
    "..XX..XXX", /* f6: PF contact x: h, tx, phi2, alpha, beta */
    "..X.X.XXX", /* f7: PF contact y: h, ty, phi2, alpha, beta */
    "......XX."}; /* f8: PF tangency: phi2, alpha */

static void fill_pattern9(double *A, uint64_t *seed, int small_ints)
{
    for (int i = 0; i < 9; i++)
        for (int j = 0; j < 9; j++) {
            double v = small_ints ? floor(5.0 * urand(seed)) - 2.0
                                  : (urand(seed) - 0.5) *
                                        pow(10.0, 4.0 * urand(seed) - 2.0);
            A[i * 9 + j] = natural_pattern[i][j] == 'X' ? v : 0.0;
        }
}

/* Makes the usual pivots of steps 1..6 likely, so that a matrix of the
 * pattern runs through the structured path to its end: the pivots of
 * steps 1..4 and 6 scaled up by s^2; at step 5 the TF tangency's entry
 * scaled down by s^2 and the fill-in of the PF contact x row (through
 * row 3's column 5) up by s (s a power of 2 keeps integers exact). */
static void favour_usual9(double *A, double s)
{
    A[1 * 9 + 1] *= s * s;
    A[7 * 9 + 2] *= s * s;
    A[3 * 9 + 3] *= s * s;
    A[6 * 9 + 3] *= s;
    A[3 * 9 + 5] *= s;
    A[4 * 9 + 4] *= s * s;
    A[5 * 9 + 5] /= s * s;
    A[8 * 9 + 6] *= s * s;
}

static void code_pattern9_is_the_models(void **state)
{
    (void)state;
    int zeros = 0;
    for (int i = 0; i < 9; i++)
        for (int j = 0; j < 9; j++) {
            int listed = 0;
            for (int z = 0; z < LU9_ZEROS; z++)
                listed |= lu9_zero[z] == i * 9 + j;
            assert_int_equal(listed, natural_pattern[i][j] == '.');
            zeros += natural_pattern[i][j] == '.';
        }
    assert_int_equal(zeros, LU9_ZEROS);
    assert_int_equal(zeros, 52);
}

/* The model's own weighted Jacobians: at random states (any pivot order,
 * so both paths), their pattern is the written-out one (every X nonzero
 * somewhere, every . zero everywhere), and the factors are the dense
 * ones. */
static void structured_lu9_equals_dense_on_natural_jacobians(void **state)
{
    (void)state;
    ko_natural_params p;
    ko_model *m = NULL;
    char err[256];
    ko_natural_params_thesis(&p);
    assert_int_equal(
        ko_model_create(ko_natural_class(), &p, &m, err, sizeof err), KO_OK);
    double lb[9], ub[9], w[9], x0[9];
    m->cls->bounds(m->self, lb, ub);
    m->cls->defaults(m->self, w, x0);
    uint64_t seed = 0x5DEECE66Dull;
    tally9 t = {0};
    int seen[81] = {0};
    for (int k = 0; k < 20000; k++) {
        double x[9], f[9], J[81], b[9];
        double theta = 90.0 * urand(&seed);
        x[0] = -500 + 3000 * urand(&seed);
        x[1] = -500 + 3000 * urand(&seed);
        x[2] = lb[2] + (ub[2] - lb[2]) * urand(&seed);
        x[3] = -3 + 6 * urand(&seed);
        x[4] = -3 + 6 * urand(&seed);
        x[5] = lb[5] + (ub[5] - lb[5]) * urand(&seed);
        x[6] = lb[6] + (ub[6] - lb[6]) * urand(&seed);
        x[7] = -90 + 180 * urand(&seed);
        x[8] = -90 + 180 * urand(&seed);
        ko_frame_ctx ctx;
        assert_int_equal(ko_model_frame(m, theta, 1000.0, &ctx), 0);
        if (m->cls->residual(m->self, &ctx, x, f, J) != 0)
            continue;
        for (int i = 0; i < 9; i++) {
            for (int j = 0; j < 9; j++) {
                J[i * 9 + j] *= w[i]; /* as the solver weights it */
                seen[i * 9 + j] |= J[i * 9 + j] != 0.0;
            }
            b[i] = -w[i] * f[i];
        }
        same_as_dense9(J, b, &t);
    }
    for (int i = 0; i < 81; i++)
        assert_int_equal(seen[i], natural_pattern[i / 9][i % 9] == 'X');
    print_message("natural: %ld structured, %ld dense, %ld singular\n",
                  t.sparse, t.fallback, t.singular);
    assert_true(t.sparse > 500);
    assert_true(t.fallback > 1000);
    ko_model_destroy(m);
}

/* The states a natural sweep meets: 0..90 deg solved by the Newton
 * solver from frame to frame; the Jacobians at its converged states all
 * take the structured path to its end (the pivot orders the brief
 * measured over natural_yz's frames). */
static void natural_sweep_jacobians_take_the_structured_path(void **state)
{
    (void)state;
    ko_natural_params p;
    ko_model *m = NULL;
    char err[256];
    ko_natural_params_thesis(&p);
    assert_int_equal(
        ko_model_create(ko_natural_class(), &p, &m, err, sizeof err), KO_OK);
    double lb[9], ub[9], w[9], x[9];
    m->cls->bounds(m->self, lb, ub);
    m->cls->defaults(m->self, w, x);
    ko_solver_opts o;
    assert_int_equal(ko_solver_opts_resolve(NULL, &o), KO_OK);
    tally9 t = {0};
    for (int deg = 0; deg <= 90; deg++) {
        ko_frame_ctx ctx;
        ko_solve_info info;
        assert_int_equal(ko_model_frame(m, deg, 250.0, &ctx), 0);
        if (deg == 0) /* the first assembly, as the sweep's */
            assert_int_equal(ko_lm_solve(m, 0.0, 250.0, w, lb, ub, x, &o,
                                         &info),
                             KO_OK);
        assert_int_equal(
            ko_newton_solve_frame(m, &ctx, w, lb, ub, x, &o, &info), KO_OK);
        assert_true(info.converged);
        double f[9], J[81], b[9];
        assert_int_equal(m->cls->residual(m->self, &ctx, x, f, J), 0);
        for (int i = 0; i < 9; i++) {
            for (int j = 0; j < 9; j++)
                J[i * 9 + j] *= w[i];
            b[i] = 1.0 + i;
        }
        same_as_dense9(J, b, &t);
    }
    assert_int_equal(t.sparse, 91);
    ko_model_destroy(m);
}

/* Matrices of the pattern with random entries: every pivot choice of
 * every step occurs, so the fallback from each of steps 1..6 is taken
 * (counted by where the dense pivots first leave the usual order), and
 * singular ones. */
static void structured_lu9_equals_dense_on_random_matrices(void **state)
{
    (void)state;
    uint64_t seed = 0xC2B2AE3D27D4EB4Full;
    tally9 t = {0};
    for (int k = 0; k < 200000; k++) {
        double A[81], b[9];
        fill_pattern9(A, &seed, 0);
        if (k % 3 == 0)
            favour_usual9(A, 1024.0);
        for (int i = 0; i < 9; i++)
            b[i] = urand(&seed) - 0.5;
        if (k % 13 == 0) {
            int j = (k / 13) % 9;
            for (int i = 0; i < 9; i++)
                A[i * 9 + j] *= 1e-20; /* singular to working precision */
        }
        same_as_dense9(A, b, &t);
    }
    print_message("random 9x9: %ld structured, %ld dense, %ld singular; "
                  "first off the usual order at step 1..6: %ld %ld %ld "
                  "%ld %ld %ld\n",
                  t.sparse, t.fallback, t.singular, t.first_other[1],
                  t.first_other[2], t.first_other[3], t.first_other[4],
                  t.first_other[5], t.first_other[6]);
    assert_true(t.sparse > 20000);
    assert_true(t.fallback > 20000);
    assert_true(t.singular > 5000);
    for (int k = 1; k <= 6; k++)
        assert_true(t.first_other[k] > 500);
}

/* A matrix of the pattern but for one unexpected nonzero, at each of the
 * 52 positions in turn, of any size (1e-300 up): the check must send it
 * to the dense path (*sparse stays 0), with the dense factors.  A signed
 * zero in the pattern's places is a zero. */
static void lu9_one_unexpected_nonzero_takes_the_dense_path(void **state)
{
    (void)state;
    uint64_t seed = 0x0123456789ABCDEFull;
    tally9 t = {0};
    for (int k = 0; k < 52 * 400; k++) {
        double A[81], b[9];
        fill_pattern9(A, &seed, 0);
        favour_usual9(A, 1024.0);
        for (int i = 0; i < 9; i++)
            b[i] = urand(&seed) - 0.5;
        const int z = lu9_zero[k % LU9_ZEROS];
        const double v[5] = {1e-300, -1e-3, 1.0, 1e6, 4.9e-324};
        A[z] = v[(k / LU9_ZEROS) % 5];
        long before = t.fallback + t.singular;
        same_as_dense9(A, b, &t);
        assert_int_equal(t.fallback + t.singular, before + 1);
    }
    print_message("9x9, one nonzero off the pattern: %ld dense, %ld "
                  "singular\n",
                  t.fallback, t.singular);
    assert_int_equal(t.sparse, 0);
    assert_true(t.fallback > 52 * 200);
    /* -0.0 in every structural place: the structured path, same result */
    tally9 u = {0};
    for (int k = 0; k < 2000; k++) {
        double A[81], b[9];
        fill_pattern9(A, &seed, 0);
        favour_usual9(A, 1024.0);
        for (int z = 0; z < LU9_ZEROS; z++)
            A[lu9_zero[z]] = -0.0;
        for (int i = 0; i < 9; i++)
            b[i] = urand(&seed) - 0.5;
        same_as_dense9(A, b, &u);
    }
    assert_true(u.sparse > 1000);
}

/* A non-finite or subnormal value in a structural zero's place: lu9_factor
 * tests the pattern on the entries' bits (sign left out), and claims that
 * this is A[z] != 0.0 for every z, a NaN too.  So a NaN of either sign and
 * any payload (quiet or signalling), an infinity and the smallest
 * subnormal of either sign must each send the matrix to the dense path
 * (*sparse stays 0) with the dense code's pivots, return value and factors
 * (NaN where the dense one has NaN).  A test of the value instead of the
 * bits that a NaN passes (fabs(a) > 0.0, say) fails here.  The Newton
 * solver never factors a non-finite Jacobian (eval checks it first); this
 * guards the kernel's own claim. */
static int same_or_both_nan(double a, double b)
{
    return a == b || (isnan(a) && isnan(b));
}

static void lu9_nonfinite_off_the_pattern_takes_the_dense_path(void **state)
{
    (void)state;
    static const uint64_t odd[] = {
        0x7ff8000000000000ull, /* quiet NaN */
        0xfff8000000000000ull, /* -NaN */
        0x7ff0000000000001ull, /* signalling NaN, payload 1 */
        0x7ff4000000000000ull, /* signalling NaN, high payload bit */
        0xfff0000000000001ull, /* -signalling NaN */
        0x7ff0000000000000ull, /* +inf */
        0xfff0000000000000ull, /* -inf */
        0x0000000000000001ull, /* smallest subnormal */
        0x8000000000000001ull, /* its negative */
        0x000fffffffffffffull, /* largest subnormal */
    };
    enum { NODD = sizeof odd / sizeof odd[0] };
    uint64_t seed = 0x9E3779B97F4A7C15ull;
    long structured_without = 0;
    for (int k = 0; k < LU9_ZEROS * NODD * 4; k++) {
        double A[81], Ad[81], As[81], dd[9], ds[9];
        int pd[9], ps[9], sparse = -1;
        fill_pattern9(A, &seed, 0);
        favour_usual9(A, 1024.0);
        double amax = 0.0;
        for (int i = 0; i < 81; i++)
            amax = fmax(amax, fabs(A[i]));
        /* the same matrix without the odd entry takes the structured
         * path now and then: the odd entry is what sends it away */
        memcpy(As, A, sizeof As);
        (void)lu9_factor(As, ps, ds, amax, &sparse);
        structured_without += sparse == 1;
        const int z = lu9_zero[k % LU9_ZEROS];
        const uint64_t u = odd[(k / LU9_ZEROS) % NODD];
        memcpy(&A[z], &u, sizeof u);
        /* amax as the Newton solver would gather it (fmax skips a NaN) */
        amax = fmax(amax, fabs(A[z]));
        memcpy(Ad, A, sizeof Ad);
        memcpy(As, A, sizeof As);
        sparse = -1;
        /* the dense loop lu9_factor falls back to (skipping zero
         * multipliers), from step 0 */
        const int rd =
            lu_factor_from(9, Ad, pd, dd, amax * 64.0 * DBL_EPSILON, 0, 1);
        const int rs = lu9_factor(As, ps, ds, amax, &sparse);
        assert_int_equal(sparse, 0);
        assert_int_equal(rs, rd);
        if (rd)
            continue;
        for (int i = 0; i < 9; i++) {
            assert_int_equal(ps[i], pd[i]);
            assert_true(same_or_both_nan(ds[i], dd[i]));
        }
        for (int i = 0; i < 81; i++)
            assert_true(same_or_both_nan(As[i], Ad[i]));
    }
    assert_true(structured_without > LU9_ZEROS * NODD);
}

/* Small integer entries: ties between candidate pivots (the first row
 * wins in both), exact cancellations and exactly singular matrices (a
 * pivot of exactly zero) at every step. */
static void lu9_ties_and_exact_singular_pivots(void **state)
{
    (void)state;
    uint64_t seed = 0x243F6A8885A308D3ull;
    tally9 t = {0};
    for (int k = 0; k < 100000; k++) {
        double A[81], b[9];
        fill_pattern9(A, &seed, 1);
        if (k % 2 == 0)
            favour_usual9(A, 8.0);
        for (int i = 0; i < 9; i++)
            b[i] = floor(5.0 * urand(&seed)) - 2.0;
        same_as_dense9(A, b, &t);
    }
    print_message("integers 9x9: %ld structured, %ld dense, %ld singular\n",
                  t.sparse, t.fallback, t.singular);
    assert_true(t.sparse > 1000);
    assert_true(t.fallback > 1000);
    assert_true(t.singular > 1000);
}

int main(void)
{
    const struct CMUnitTest tests[] = {
        cmocka_unit_test(structured_lu_equals_dense_on_hinged_jacobians),
        cmocka_unit_test(structured_lu_equals_dense_on_random_matrices),
        cmocka_unit_test(skipping_zero_multipliers_changes_nothing),
        cmocka_unit_test(code_pattern_is_the_models),
        cmocka_unit_test(one_unexpected_nonzero_takes_the_dense_path),
        cmocka_unit_test(ties_and_exact_singular_pivots),
        cmocka_unit_test(code_pattern9_is_the_models),
        cmocka_unit_test(structured_lu9_equals_dense_on_natural_jacobians),
        cmocka_unit_test(natural_sweep_jacobians_take_the_structured_path),
        cmocka_unit_test(structured_lu9_equals_dense_on_random_matrices),
        cmocka_unit_test(lu9_one_unexpected_nonzero_takes_the_dense_path),
        cmocka_unit_test(lu9_nonfinite_off_the_pattern_takes_the_dense_path),
        cmocka_unit_test(lu9_ties_and_exact_singular_pivots),
    };
    return cmocka_run_group_tests(tests, NULL, NULL);
}
