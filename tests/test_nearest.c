/*
 * test_nearest.c - the nearest-sample search of the hinged model's overlap
 * check (ko_nearest_sample, ko_nearest_sample_all in src/geom/nearest.h)
 * against the scan in index order it stands in for, bit for bit: the
 * index and the squared distance, for every window lo..hi and start.
 *
 * test_overlap compares the whole overlap check with the old algorithm on
 * realistic poses, where a wrong bound shows; but the order the search
 * visits samples in only matters on exact ties, and its fallback only for
 * a NaN or overflowing distance, where the check's depth is the same
 * whichever sample wins.  Here the curves are chosen for those cases:
 * samples on an integer grid and repeated samples with points on the grid
 * and halfway (exact ties), NaN and infinite coordinates of the point and
 * of samples, distances overflowing to infinity (all or some), windows
 * clipped by the ends and a last block of one sample; and smooth curves
 * with random points near and far.
 */
#include <setjmp.h>
#include <stdarg.h>
#include <stddef.h>
#include <stdint.h>
#include <cmocka.h>

#include <math.h>
#include <string.h>

#include "geom/nearest.h"

enum { NMAX = 130 };

/* The scan the search stands in for (the overlap check's before it). */
static int ref_nearest(const double *s, const double *q, int lo, int hi,
                       double *d2min)
{
    int best = lo;
    double bd = HUGE_VAL;
    for (int k = lo; k <= hi; k++) {
        double dx = s[2 * k] - q[0], dy = s[2 * k + 1] - q[1];
        double d2 = dx * dx + dy * dy;
        if (d2 < bd) {
            bd = d2;
            best = k;
        }
    }
    *d2min = bd;
    return best;
}

static double urand(uint64_t *s)
{
    *s ^= *s << 13;
    *s ^= *s >> 7;
    *s ^= *s << 17;
    return (double)(*s >> 11) / 9007199254740992.0;
}

typedef struct tally {
    long calls, ties, none;
} tally;

static void compare(int got, double gd, int want, double wd, const double *q,
                    int lo, int hi, int start)
{
    if (got != want || memcmp(&gd, &wd, sizeof gd) != 0)
        fail_msg("q (%.17g %.17g) lo %d hi %d start %d: %d at %.17g, the scan "
                 "%d at %.17g",
                 q[0], q[1], lo, hi, start, got, gd, want, wd);
}

/* Every window of the n samples s, from every start (every stride-th for
 * the long windows), and the whole-curve search, at point q. */
static void check_point(const double *s, const double *boxes, int n,
                        const double *q, tally *t)
{
    for (int lo = 0; lo < n; lo++)
        for (int hi = lo; hi < n; hi++) {
            double wd;
            const int want = ref_nearest(s, q, lo, hi, &wd);
            int tie = 0;
            for (int k = lo; k <= hi && wd < HUGE_VAL; k++) {
                const double dx = s[2 * k] - q[0], dy = s[2 * k + 1] - q[1];
                tie |= k != want && dx * dx + dy * dy == wd;
            }
            t->ties += tie;
            t->none += !(wd < HUGE_VAL);
            const int stride = hi - lo > 40 ? 7 : 1;
            for (int start = lo; start <= hi; start += stride) {
                double gd;
                const int got =
                    ko_nearest_sample(s, boxes, q, lo, hi, start, &gd);
                compare(got, gd, want, wd, q, lo, hi, start);
                t->calls++;
            }
        }
    double wd, gd;
    const int want = ref_nearest(s, q, 0, n - 1, &wd);
    const int got = ko_nearest_sample_all(s, boxes, n, q, &gd);
    compare(got, gd, want, wd, q, 0, n - 1, -1);
    t->calls++;
}

/* The points that make the cases: on the grid and halfway, random near
 * and far, non-finite and overflowing ones. */
static void check_curve(const double *s, int n, uint64_t *seed, tally *t)
{
    double boxes[8 * (NMAX / KO_NEAREST_BLOCK + 1)];
    assert_true(ko_nearest_boxes_len(n) <= sizeof boxes / sizeof boxes[0]);
    ko_nearest_boxes(s, n, boxes);
    static const double special[][2] = {
        {NAN, 0.0},         {0.0, NAN},         {NAN, NAN},
        {INFINITY, 1.0},    {1.0, -INFINITY},   {INFINITY, INFINITY},
        {1e155, 0.0},       {-1e155, 1e155},    {1e200, -1e200},
        {1.3e154, 0.0},     {0.0, -1.3e154},    {1e-300, -1e-300},
        {0.5, 0.5},         {1.0, 0.5},         {2.5, 1.0},
    };
    for (size_t i = 0; i < sizeof special / sizeof special[0]; i++)
        check_point(s, boxes, n, special[i], t);
    for (int i = 0; i < 12; i++) {
        /* grid and half-grid points over the curve's range */
        const double q[2] = {0.5 * (double)(int)(16.0 * urand(seed) - 2.0),
                             0.5 * (double)(int)(12.0 * urand(seed) - 2.0)};
        check_point(s, boxes, n, q, t);
    }
    for (int i = 0; i < 8; i++) {
        const double r = i < 6 ? 4.0 : 1000.0;
        const double q[2] = {r * (2.0 * urand(seed) - 1.0) + 3.0,
                             r * (2.0 * urand(seed) - 1.0) + 2.0};
        check_point(s, boxes, n, q, t);
    }
}

static void nearest_sample_is_the_index_order_scan_bit_for_bit(void **state)
{
    (void)state;
    uint64_t seed = 0x9E3779B97F4A7C15ull;
    tally t = {0, 0, 0};
    double s[2 * NMAX];
    static const int lens[] = {1, 2, 7, 8, 9, 16, 17, 33, 41, 121};
    for (size_t li = 0; li < sizeof lens / sizeof lens[0]; li++) {
        const int n = lens[li];
        /* a walk on the integer grid, revisiting points */
        for (int k = 0; k < n; k++) {
            s[2 * k] = (double)(k % 7);
            s[2 * k + 1] = (double)((3 * k) % 5);
        }
        check_curve(s, n, &seed, &t);
        /* each point three times */
        for (int k = 0; k < n; k++) {
            s[2 * k] = (double)((k / 3) % 6);
            s[2 * k + 1] = (double)((k / 3) % 4);
        }
        check_curve(s, n, &seed, &t);
        /* a circular arc, the overlap check's kind of curve */
        for (int k = 0; k < n; k++) {
            const double a = 0.05 * k;
            s[2 * k] = 3.0 + 5.0 * cos(a);
            s[2 * k + 1] = 2.0 + 5.0 * sin(a);
        }
        check_curve(s, n, &seed, &t);
        /* the grid walk with samples of NaN, infinite and huge coordinates */
        for (int k = 0; k < n; k++) {
            s[2 * k] = (double)(k % 7);
            s[2 * k + 1] = (double)((3 * k) % 5);
            if (k % 5 == 1)
                s[2 * k] = NAN;
            if (k % 11 == 3)
                s[2 * k + 1] = INFINITY;
            if (k % 13 == 4)
                s[2 * k] = -1e300;
        }
        check_curve(s, n, &seed, &t);
    }
    print_message("%ld searches, %ld windows with a tie, %ld with no distance "
                  "below HUGE_VAL\n",
                  t.calls, t.ties, t.none);
    /* the delicate cases were reached, many times each */
    assert_true(t.ties > 10000);
    assert_true(t.none > 10000);
}

int main(void)
{
    const struct CMUnitTest tests[] = {
        cmocka_unit_test(nearest_sample_is_the_index_order_scan_bit_for_bit),
    };
    return cmocka_run_group_tests(tests, NULL, NULL);
}
