/*
 * test_lu.c - the structured 7x7 LU of the Newton solver (lu7_factor,
 * lu7_apply_sparse in src/solve/lu.h) against the dense LU with partial
 * pivoting it stands in for (lu_factor, lu_apply).
 *
 * The structured code claims the dense code's factors and solutions bit
 * for bit (but for the sign of a zero): it makes the same pivot
 * comparisons on the same values and leaves out only products with an
 * exact zero.  The independent reference is therefore the dense code,
 * compared with ==, on the hinged model's own weighted Jacobians at
 * random states, on matrices of the pattern with random entries (which
 * reach the fallback at every step, and singular ones), and on matrices
 * without the pattern (which must take the dense path).  Likewise the
 * dense elimination that skips rows with a zero multiplier, on sparse
 * random 9x9 matrices.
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

int main(void)
{
    const struct CMUnitTest tests[] = {
        cmocka_unit_test(structured_lu_equals_dense_on_hinged_jacobians),
        cmocka_unit_test(structured_lu_equals_dense_on_random_matrices),
        cmocka_unit_test(skipping_zero_multipliers_changes_nothing),
        cmocka_unit_test(code_pattern_is_the_models),
        cmocka_unit_test(one_unexpected_nonzero_takes_the_dense_path),
        cmocka_unit_test(ties_and_exact_singular_pivots),
    };
    return cmocka_run_group_tests(tests, NULL, NULL);
}
