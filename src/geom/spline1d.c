/*
 * spline1d.c - not-a-knot interpolating cubic splines on arbitrary knots
 * (MATLAB spline(x, y) for n >= 4).
 *
 * With h_i = x_{i+1} - x_i and divided differences d_i = (y_{i+1}-y_i)/h_i,
 * the second derivatives M_i at the knots satisfy, for the interior knots
 * i = 1..n-2 (continuity of the first derivative; de Boor, "A Practical
 * Guide to Splines", ch. IV),
 *   h_{i-1} M_{i-1} + 2 (h_{i-1} + h_i) M_i + h_i M_{i+1} = 6 (d_i - d_{i-1}),
 * and not-a-knot (continuous third derivative at x_1 and x_{n-2}) reads
 *   h_1 M_0 - (h_0 + h_1) M_1 + h_0 M_2 = 0,
 *   h_{n-2} M_{n-3} - (h_{n-3} + h_{n-2}) M_{n-2} + h_{n-3} M_{n-1} = 0.
 * Eliminating M_0 from row 1 leaves
 *   (h_0 + h_1)(h_0 + 2 h_1)/h_1 M_1 + (h_1^2 - h_0^2)/h_1 M_2 = r_1,
 * whose diagonal dominates (|h_1 - h_0| < h_0 + 2 h_1), and likewise for
 * M_{n-1} in row n-2; so M_1..M_{n-2} form a strictly diagonally dominant
 * tridiagonal system, solved by the Thomas algorithm without pivoting.
 * Each segment is stored as y_i + b t + c t^2 + d t^3, t = x - x_i.
 */
#include "kneeopt/spline1d.h"
#include "kneeopt/status.h"

#include <math.h>
#include <stdlib.h>

struct ko_spline1d {
    size_t n;     /* knots */
    double *x;    /* n knots (copy) */
    double *coef; /* (n-1) segments x 4: y_i, b, c, d */
};

int ko_spline1d_create(const double *xy, size_t n, ko_spline1d **out)
{
    ko_spline1d *s = NULL;
    double *work = NULL;
    int status = KO_ERR_NOMEM;

    if (!out)
        return KO_ERR_ARG;
    *out = NULL;
    if (!xy || n < KO_SPLINE1D_MIN_POINTS)
        return KO_ERR_ARG;
    for (size_t i = 0; i < 2 * n; i++)
        if (!isfinite(xy[i]))
            return KO_ERR_NONFINITE;
    for (size_t i = 1; i < n; i++)
        if (!(xy[2 * i] > xy[2 * i - 2]))
            return KO_ERR_INPUT;

    s = calloc(1, sizeof *s);
    if (!s)
        goto fail;
    s->n = n;
    s->x = malloc(n * sizeof *s->x);
    s->coef = malloc(4 * (n - 1) * sizeof *s->coef);
    /* h, d, the system's three diagonals and right-hand side, M */
    work = malloc(7 * n * sizeof *work);
    if (!s->x || !s->coef || !work)
        goto fail;
    double *h = work, *d = work + n, *lo = work + 2 * n, *di = work + 3 * n,
           *up = work + 4 * n, *r = work + 5 * n, *M = work + 6 * n;
    for (size_t i = 0; i < n; i++)
        s->x[i] = xy[2 * i];
    for (size_t i = 0; i + 1 < n; i++) {
        h[i] = xy[2 * i + 2] - xy[2 * i];
        d[i] = (xy[2 * i + 3] - xy[2 * i + 1]) / h[i];
    }

    /* Rows 1..n-2 for the unknowns M_1..M_{n-2}. */
    for (size_t i = 1; i + 1 < n; i++) {
        lo[i] = h[i - 1];
        di[i] = 2.0 * (h[i - 1] + h[i]);
        up[i] = h[i];
        r[i] = 6.0 * (d[i] - d[i - 1]);
    }
    /* Not-a-knot at x_1: M_0 = ((h0 + h1) M_1 - h0 M_2) / h1. */
    {
        const double h0 = h[0], h1 = h[1];
        di[1] = (h0 + h1) * (h0 + 2.0 * h1) / h1;
        up[1] = (h1 * h1 - h0 * h0) / h1;
    }
    /* Not-a-knot at x_{n-2}: M_{n-1} = ((a + b) M_{n-2} - b M_{n-3}) / a,
     * a = h_{n-3}, b = h_{n-2}. */
    {
        const size_t k = n - 2;
        const double a = h[k - 1], b = h[k];
        /* For n = 4 rows 1 and 2 are both end rows; row 1 was set above
         * and only row 2 changes here. */
        di[k] = (a + b) * (b + 2.0 * a) / a;
        lo[k] = (a * a - b * b) / a;
    }
    /* Thomas algorithm on rows 1..n-2. */
    for (size_t i = 2; i + 1 < n; i++) {
        const double w = lo[i] / di[i - 1];
        di[i] -= w * up[i - 1];
        r[i] -= w * r[i - 1];
    }
    M[n - 2] = r[n - 2] / di[n - 2];
    for (size_t i = n - 2; i-- > 1;)
        M[i] = (r[i] - up[i] * M[i + 1]) / di[i];
    M[0] = ((h[0] + h[1]) * M[1] - h[0] * M[2]) / h[1];
    M[n - 1] =
        ((h[n - 3] + h[n - 2]) * M[n - 2] - h[n - 2] * M[n - 3]) / h[n - 3];

    for (size_t i = 0; i + 1 < n; i++) {
        double *c = s->coef + 4 * i;
        c[0] = xy[2 * i + 1];
        c[1] = d[i] - h[i] * (2.0 * M[i] + M[i + 1]) / 6.0;
        c[2] = 0.5 * M[i];
        c[3] = (M[i + 1] - M[i]) / (6.0 * h[i]);
    }
    free(work);
    *out = s;
    return KO_OK;
fail:
    free(work);
    ko_spline1d_destroy(s);
    return status;
}

void ko_spline1d_destroy(ko_spline1d *s)
{
    if (!s)
        return;
    free(s->x);
    free(s->coef);
    free(s);
}

size_t ko_spline1d_npoints(const ko_spline1d *s)
{
    return s->n;
}

double ko_spline1d_xmin(const ko_spline1d *s)
{
    return s->x[0];
}

double ko_spline1d_xmax(const ko_spline1d *s)
{
    return s->x[s->n - 1];
}

/* The cubic of segment i at x (its y and, if dy, dy/dx). */
static void eval_segment(const ko_spline1d *s, size_t i, double x, double *y,
                         double *dy)
{
    const double *c = s->coef + 4 * i;
    const double t = x - s->x[i];
    *y = c[0] + t * (c[1] + t * (c[2] + t * c[3]));
    if (dy)
        *dy = c[1] + t * (2.0 * c[2] + 3.0 * t * c[3]);
}

/* Binary search for the segment [x_i, x_{i+1}] holding x (in range); the
 * last knot belongs to the last segment. */
static inline size_t find_segment(const ko_spline1d *s, double x)
{
    size_t a = 0, b = s->n - 1;
    while (b - a > 1) {
        size_t mid = a + (b - a) / 2;
        if (x < s->x[mid])
            b = mid;
        else
            a = mid;
    }
    return a;
}

int ko_spline1d_eval(const ko_spline1d *s, double x, double *y, double *dy)
{
    /* The comparisons are false for NaN, so NaN is refused too. */
    if (!(x >= s->x[0] && x <= s->x[s->n - 1]))
        return KO_ERR_RANGE;
    eval_segment(s, find_segment(s, x), x, y, dy);
    return KO_OK;
}

/* Segment i holds x as the binary search decides: x_i <= x < x_{i+1},
 * or x <= x_{n-1} for the last segment (x is in range). */
static int holds(const ko_spline1d *s, size_t i, double x)
{
    return i < s->n - 1 && s->x[i] <= x && (x < s->x[i + 1] || i == s->n - 2);
}

int ko_spline1d_eval_from(const ko_spline1d *s, double x, size_t *seg,
                          double *y, double *dy)
{
    if (!(x >= s->x[0] && x <= s->x[s->n - 1]))
        return KO_ERR_RANGE;
    size_t a = *seg;
    if (holds(s, a, x)) {
        eval_segment(s, a, x, y, dy);
        return KO_OK;
    }
    if (holds(s, a + 1, x)) { /* a + 1 wraps to 0 for SIZE_MAX: fine */
        *seg = a + 1;
        eval_segment(s, a + 1, x, y, dy);
        return KO_OK;
    }
    a = find_segment(s, x);
    *seg = a;
    eval_segment(s, a, x, y, dy);
    return KO_OK;
}
