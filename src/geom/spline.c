/*
 * spline.c - not-a-knot interpolating cubic splines with knots at 0..n-1.
 *
 * With unit knot spacing the second derivatives M_i at the knots satisfy,
 * for the interior knots i = 1..n-2 (continuity of the first derivative),
 *     M_{i-1} + 4 M_i + M_{i+1} = 6 (y_{i+1} - 2 y_i + y_{i-1}) =: r_i,
 * and the not-a-knot conditions (continuous third derivative at knots 1 and
 * n-2) read M_0 - 2 M_1 + M_2 = 0 and M_{n-3} - 2 M_{n-2} + M_{n-1} = 0.
 * Substituting M_0 = 2 M_1 - M_2 into the row i = 1 gives 6 M_1 = r_1, and
 * likewise 6 M_{n-2} = r_{n-2}: the remaining unknowns M_2..M_{n-3} form a
 * strictly diagonally dominant tridiagonal system, solved by the Thomas
 * algorithm without pivoting.  Each segment is then stored as a cubic
 * polynomial in the local coordinate s = t - i.
 */
#include "kneeopt/spline.h"
#include "kneeopt/status.h"
#include "geom/spline_impl.h"

#include <math.h>
#include <stdlib.h>
#include <string.h>


/* Second derivatives for one coordinate; y and m have n entries strided by
 * 2 (interleaved x, y); work has n doubles. */
static void second_derivs(const double *y, size_t n, double *m, double *work)
{
    double *r = work;
    for (size_t i = 1; i + 1 < n; i++)
        r[i] = 6.0 * (y[2 * (i + 1)] - 2.0 * y[2 * i] + y[2 * (i - 1)]);

    m[2 * 1] = r[1] / 6.0;
    m[2 * (n - 2)] = r[n - 2] / 6.0;
    if (n > 4) {
        /* Tridiagonal system for M_2..M_{n-3}: diagonal 4, off-diagonals 1,
         * with the known M_1 and M_{n-2} moved to the right-hand side.  The
         * modified diagonal is kept in c[] and the modified
         * right-hand side in r[]. */
        size_t lo = 2, hi = n - 3;
        r[lo] -= m[2 * 1];
        r[hi] -= m[2 * (n - 2)];
        double *c = work + n; /* modified diagonal */
        c[lo] = 4.0;
        for (size_t i = lo + 1; i <= hi; i++) {
            double w = 1.0 / c[i - 1];
            c[i] = 4.0 - w;
            r[i] -= w * r[i - 1];
        }
        m[2 * hi] = r[hi] / c[hi];
        for (size_t i = hi; i-- > lo;)
            m[2 * i] = (r[i] - m[2 * (i + 1)]) / c[i];
    }
    m[0] = 2.0 * m[2 * 1] - m[2 * 2];
    m[2 * (n - 1)] = 2.0 * m[2 * (n - 2)] - m[2 * (n - 3)];
}

int ko_spline_create(const double *pts, size_t n, ko_spline **out)
{
    ko_spline *s = NULL;
    double *m = NULL, *work = NULL;
    int status = KO_ERR_NOMEM;

    if (!out)
        return KO_ERR_ARG;
    *out = NULL;
    if (!pts || n < KO_SPLINE_MIN_POINTS)
        return KO_ERR_ARG;
    for (size_t i = 0; i < 2 * n; i++)
        if (!isfinite(pts[i]))
            return KO_ERR_NONFINITE;

    s = calloc(1, sizeof *s);
    if (!s)
        goto fail;
    s->n = n;
    s->pts = malloc(2 * n * sizeof *s->pts);
    s->coef = malloc(8 * (n - 1) * sizeof *s->coef);
    m = malloc(2 * n * sizeof *m);
    work = malloc(2 * n * sizeof *work);
    if (!s->pts || !s->coef || !m || !work)
        goto fail;
    memcpy(s->pts, pts, 2 * n * sizeof *pts);

    for (int d = 0; d < 2; d++)
        second_derivs(pts + d, n, m + d, work);

    /* On [i, i+1] with s = t - i (unit spacing):
     * y(s) = y_i + b s + (M_i/2) s^2 + ((M_{i+1}-M_i)/6) s^3,
     * b = (y_{i+1} - y_i) - (2 M_i + M_{i+1}) / 6. */
    for (size_t i = 0; i + 1 < n; i++) {
        for (int d = 0; d < 2; d++) {
            double y0 = pts[2 * i + d], y1 = pts[2 * (i + 1) + d];
            double m0 = m[2 * i + d], m1 = m[2 * (i + 1) + d];
            double *c = s->coef + 8 * i + 4 * d;
            c[0] = y0;
            c[1] = (y1 - y0) - (2.0 * m0 + m1) / 6.0;
            c[2] = 0.5 * m0;
            c[3] = (m1 - m0) / 6.0;
        }
    }
    free(m);
    free(work);
    *out = s;
    return KO_OK;

fail:
    free(m);
    free(work);
    ko_spline_destroy(s);
    return status;
}

void ko_spline_destroy(ko_spline *s)
{
    if (!s)
        return;
    free(s->pts);
    free(s->coef);
    free(s);
}

size_t ko_spline_npoints(const ko_spline *s)
{
    return s->n;
}

double ko_spline_tmax(const ko_spline *s)
{
    return (double)(s->n - 1);
}

const double *ko_spline_points(const ko_spline *s)
{
    return s->pts;
}

int ko_spline_eval(const ko_spline *s, double t, double *p, double *d1,
                   double *d2)
{
    return ko_spline_eval_inline(s, t, p, d1, d2);
}
