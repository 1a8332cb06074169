/*
 * test_spline1d.c - not-a-knot cubic splines on arbitrary knots (MATLAB
 * spline(x, y) semantics), used for the tibiofemoral contact table.
 *
 * Known answers: a not-a-knot spline reproduces any cubic exactly, on any
 * knots (the interpolant is unique and the cubic satisfies every
 * condition); it interpolates its knots; its derivative agrees with
 * central differences of its values; it refuses to extrapolate and refuses
 * knots that do not increase.
 */
#include <setjmp.h>
#include <stdarg.h>
#include <stddef.h>
#include <stdint.h>
#include <cmocka.h>

#include <math.h>
#include <stdlib.h>

#include "kneeopt/spline1d.h"
#include "kneeopt/status.h"

static double cubic(double x)
{
    return 1.5 - 0.8 * x + 0.07 * x * x - 0.004 * x * x * x;
}

static double cubic_d(double x)
{
    return -0.8 + 0.14 * x - 0.012 * x * x;
}

/* Non-uniform knots, ratios of neighbouring spacings from 1/8 to 6. */
static const double knots[] = {-3.0, -2.5, 0.0, 0.25, 1.75, 2.0,
                               6.0,  7.0,  7.1, 9.5,  15.0};
enum { NK = sizeof knots / sizeof knots[0] };

static ko_spline1d *make(double (*f)(double), size_t n)
{
    double xy[2 * NK];
    for (size_t i = 0; i < n; i++) {
        xy[2 * i] = knots[i];
        xy[2 * i + 1] = f(knots[i]);
    }
    ko_spline1d *s = NULL;
    assert_int_equal(ko_spline1d_create(xy, n, &s), KO_OK);
    return s;
}

static void spline1d_reproduces_a_cubic_on_non_uniform_knots(void **state)
{
    (void)state;
    /* n = 4 (both end rows at once), 5 (one interior row), all knots */
    size_t sizes[] = {4, 5, 6, NK};
    for (size_t k = 0; k < sizeof sizes / sizeof sizes[0]; k++) {
        ko_spline1d *s = make(cubic, sizes[k]);
        double a = ko_spline1d_xmin(s), b = ko_spline1d_xmax(s);
        assert_true(a == knots[0] && b == knots[sizes[k] - 1]);
        for (int i = 0; i <= 1000; i++) {
            double x = a + (b - a) * i / 1000.0, y, dy;
            assert_int_equal(ko_spline1d_eval(s, x, &y, &dy), KO_OK);
            assert_true(fabs(y - cubic(x)) < 1e-12 * (1.0 + fabs(cubic(x))));
            assert_true(fabs(dy - cubic_d(x)) < 1e-11);
        }
        ko_spline1d_destroy(s);
    }
}

static double bumpy(double x)
{
    return sin(x) + 0.1 * x * x;
}

static void spline1d_interpolates_its_knots(void **state)
{
    (void)state;
    ko_spline1d *s = make(bumpy, NK);
    assert_int_equal(ko_spline1d_npoints(s), NK);
    for (size_t i = 0; i < NK; i++) {
        double y;
        assert_int_equal(ko_spline1d_eval(s, knots[i], &y, NULL), KO_OK);
        assert_true(fabs(y - bumpy(knots[i])) < 1e-13);
    }
    ko_spline1d_destroy(s);
}

static void spline1d_derivative_matches_central_differences(void **state)
{
    (void)state;
    ko_spline1d *s = make(bumpy, NK);
    /* Away from the knots the spline is a cubic in x: a central
     * difference with step 1e-5 has an error of about 1e-10 times the
     * third derivative, well under the tolerance. */
    const double h = 1e-5;
    for (int i = 1; i < 2000; i++) {
        double x = -3.0 + 18.0 * i / 2000.0, y, dy, yp, ym;
        if (x - h < -3.0 || x + h > 15.0)
            continue;
        assert_int_equal(ko_spline1d_eval(s, x, &y, &dy), KO_OK);
        assert_int_equal(ko_spline1d_eval(s, x + h, &yp, NULL), KO_OK);
        assert_int_equal(ko_spline1d_eval(s, x - h, &ym, NULL), KO_OK);
        assert_true(fabs((yp - ym) / (2 * h) - dy) < 1e-7 * (1 + fabs(dy)));
    }
    ko_spline1d_destroy(s);
}

/* Value at x of the cubic through (xs[k], ys[k]), k = 0..3 (Lagrange). */
static double lagrange4(const double *xs, const double *ys, double x)
{
    double v = 0.0;
    for (int k = 0; k < 4; k++) {
        double l = 1.0;
        for (int j = 0; j < 4; j++)
            if (j != k)
                l *= (x - xs[j]) / (xs[k] - xs[j]);
        v += l * ys[k];
    }
    return v;
}

static void
spline1d_is_one_cubic_over_the_first_and_last_two_segments(void **state)
{
    (void)state;
    /* Not-a-knot: x_1 and x_{n-2} are not knots at all, so the spline on
     * [x_0, x_2] and on [x_{n-3}, x_{n-1}] is a single cubic (this tells
     * not-a-knot apart from other end conditions that cubics satisfy). */
    ko_spline1d *s = make(bumpy, NK);
    const double spans[2][2] = {{knots[0], knots[2]},
                                {knots[NK - 3], knots[NK - 1]}};
    for (int e = 0; e < 2; e++) {
        double a = spans[e][0], b = spans[e][1], xs[4], ys[4];
        for (int k = 0; k < 4; k++) {
            xs[k] = a + (b - a) * (0.05 + 0.3 * k);
            assert_int_equal(ko_spline1d_eval(s, xs[k], &ys[k], NULL), KO_OK);
        }
        for (int i = 0; i <= 50; i++) {
            double x = a + (b - a) * i / 50.0, y;
            assert_int_equal(ko_spline1d_eval(s, x, &y, NULL), KO_OK);
            assert_true(fabs(y - lagrange4(xs, ys, x)) < 1e-11);
        }
    }
    ko_spline1d_destroy(s);
}

static void spline1d_refuses_to_extrapolate(void **state)
{
    (void)state;
    ko_spline1d *s = make(bumpy, NK);
    double y = 42.0, dy = 42.0;
    assert_int_equal(ko_spline1d_eval(s, -3.0 - 1e-12, &y, &dy), KO_ERR_RANGE);
    assert_int_equal(ko_spline1d_eval(s, 15.0 + 1e-12, &y, &dy), KO_ERR_RANGE);
    assert_int_equal(ko_spline1d_eval(s, NAN, &y, &dy), KO_ERR_RANGE);
    assert_int_equal(ko_spline1d_eval(s, INFINITY, &y, &dy), KO_ERR_RANGE);
    assert_true(y == 42.0 && dy == 42.0); /* nothing written */
    /* the end knots themselves are inside */
    assert_int_equal(ko_spline1d_eval(s, -3.0, &y, NULL), KO_OK);
    assert_int_equal(ko_spline1d_eval(s, 15.0, &y, NULL), KO_OK);
    ko_spline1d_destroy(s);
}

/* The cursor evaluation is ko_spline1d_eval's bits for any guess of the
 * segment (each of them, past the end, SIZE_MAX), at every knot, between
 * the knots and near them, and reports the segment whose cubic it used
 * (x_i <= x < x_{i+1}, the last knot in the last segment: independent of
 * the code, from the knots); out of range it fails and writes nothing. */
static void spline1d_cursor_evaluation_is_the_plain_one(void **state)
{
    (void)state;
    ko_spline1d *s = make(bumpy, NK);
    double xs[8 * NK];
    size_t nx = 0;
    for (size_t i = 0; i < NK; i++) {
        xs[nx++] = knots[i];
        if (i > 0)
            xs[nx++] = nextafter(knots[i], -INFINITY);
        if (i + 1 < NK) {
            xs[nx++] = nextafter(knots[i], INFINITY);
            xs[nx++] = 0.5 * (knots[i] + knots[i + 1]);
            xs[nx++] = knots[i] + 0.9 * (knots[i + 1] - knots[i]);
        }
    }
    const size_t guesses[] = {0,      1,      2,  5,    NK - 3,
                              NK - 2, NK - 1, NK, 1000, SIZE_MAX};
    for (size_t k = 0; k < nx; k++) {
        size_t want = 0;
        while (want + 2 < NK && knots[want + 1] <= xs[k])
            want++;
        double y0, d0;
        assert_int_equal(ko_spline1d_eval(s, xs[k], &y0, &d0), KO_OK);
        for (size_t g = 0; g < sizeof guesses / sizeof guesses[0]; g++) {
            size_t seg = guesses[g];
            double y, d;
            assert_int_equal(ko_spline1d_eval_from(s, xs[k], &seg, &y, &d),
                             KO_OK);
            assert_memory_equal(&y, &y0, sizeof y);
            assert_memory_equal(&d, &d0, sizeof d);
            assert_int_equal(seg, want);
        }
    }
    size_t seg = 3;
    double y = 42.0;
    assert_int_equal(ko_spline1d_eval_from(s, 15.0 + 1e-12, &seg, &y, NULL),
                     KO_ERR_RANGE);
    assert_int_equal(ko_spline1d_eval_from(s, NAN, &seg, &y, NULL),
                     KO_ERR_RANGE);
    assert_true(y == 42.0 && seg == 3);
    ko_spline1d_destroy(s);
}

static void spline1d_rejects_bad_knots(void **state)
{
    (void)state;
    ko_spline1d *s = (ko_spline1d *)1;
    const double rep[] = {0, 1, 1, 2, 1, 3, 2, 4}; /* x repeats */
    const double dec[] = {0, 1, 2, 2, 1, 3, 3, 4}; /* x decreases */
    const double nan_[] = {0, 1, 1, NAN, 2, 3, 3, 4};
    const double ok[] = {0, 1, 1, 2, 2, 3, 3, 4};
    assert_int_equal(ko_spline1d_create(rep, 4, &s), KO_ERR_INPUT);
    assert_null(s);
    assert_int_equal(ko_spline1d_create(dec, 4, &s), KO_ERR_INPUT);
    assert_int_equal(ko_spline1d_create(nan_, 4, &s), KO_ERR_NONFINITE);
    assert_int_equal(ko_spline1d_create(ok, 3, &s), KO_ERR_ARG);
    assert_int_equal(ko_spline1d_create(NULL, 4, &s), KO_ERR_ARG);
    assert_int_equal(ko_spline1d_create(ok, 4, NULL), KO_ERR_ARG);
    ko_spline1d_destroy(NULL); /* a no-op */
}

int main(void)
{
    const struct CMUnitTest tests[] = {
        cmocka_unit_test(spline1d_reproduces_a_cubic_on_non_uniform_knots),
        cmocka_unit_test(spline1d_interpolates_its_knots),
        cmocka_unit_test(spline1d_derivative_matches_central_differences),
        cmocka_unit_test(
            spline1d_is_one_cubic_over_the_first_and_last_two_segments),
        cmocka_unit_test(spline1d_refuses_to_extrapolate),
        cmocka_unit_test(spline1d_cursor_evaluation_is_the_plain_one),
        cmocka_unit_test(spline1d_rejects_bad_knots),
    };
    return cmocka_run_group_tests(tests, NULL, NULL);
}
