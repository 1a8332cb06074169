/*
 * kneeopt/spline1d.h - interpolating cubic splines y(x) on arbitrary,
 * strictly increasing knots x_0 < x_1 < ... < x_{n-1}.
 *
 * End conditions are not-a-knot (the third derivative is continuous at x_1
 * and x_{n-2}), which is what MATLAB's spline(x, y) builds for n >= 4: the
 * thesis interpolated its digitised tibiofemoral contact table with it
 * (appendix, "Natural Knee Sensitivity Analysis Driver").  Unlike MATLAB's
 * ppval, evaluation never extrapolates: outside [x_0, x_{n-1}] it fails.
 *
 * A spline is immutable after creation and may be shared by threads;
 * evaluation keeps no cursor (a binary search per call, or a caller's
 * cursor: ko_spline1d_eval_from), so it needs no per-thread state and
 * never allocates.
 */
#ifndef KNEEOPT_SPLINE1D_H
#define KNEEOPT_SPLINE1D_H

#include <stddef.h>

#ifdef __cplusplus
extern "C" {
#endif

/* Fewest knots accepted: not-a-knot needs four to be a genuine cubic
 * (MATLAB falls back to a parabola or a line below that). */
#define KO_SPLINE1D_MIN_POINTS 4

typedef struct ko_spline1d ko_spline1d;

/*
 * Fits the spline through n points (x_i, y_i).
 *   xy:  2*n doubles, interleaved (x0, y0, x1, y1, ...); x strictly
 *        increasing.  Copied: the caller keeps ownership.
 *   n:   number of points, >= KO_SPLINE1D_MIN_POINTS.
 *   out: receives the new spline; free it with ko_spline1d_destroy.
 * Returns KO_OK, KO_ERR_ARG (NULL pointer or n too small), KO_ERR_NONFINITE
 * (a value is NaN or infinite), KO_ERR_INPUT (x not strictly increasing)
 * or KO_ERR_NOMEM.  *out is NULL on failure.
 */
int ko_spline1d_create(const double *xy, size_t n, ko_spline1d **out);

/* Frees a spline; NULL is a no-op. */
void ko_spline1d_destroy(ko_spline1d *s);

/* Number of knots. */
size_t ko_spline1d_npoints(const ko_spline1d *s);

/* The range [xmin, xmax] = [x_0, x_{n-1}] on which the spline is defined. */
double ko_spline1d_xmin(const ko_spline1d *s);
double ko_spline1d_xmax(const ko_spline1d *s);

/*
 * Evaluates the spline at x.
 *   y:  the value; never NULL.
 *   dy: the first derivative dy/dx, or NULL.
 * Returns KO_OK, or KO_ERR_RANGE when x is outside [x_0, x_{n-1}] or not
 * finite; nothing is written then.
 */
int ko_spline1d_eval(const ko_spline1d *s, double x, double *y, double *dy);

/*
 * As ko_spline1d_eval, with a cursor: *seg is a guess of the segment that
 * holds x (any value; 0 to start), tried with its successor before the
 * binary search, and is set to the segment found.  The result is the same
 * bits as ko_spline1d_eval's for any guess.  Callers that evaluate at
 * increasing or nearby x (a flexion sweep) keep one cursor per sweep
 * (the natural model's is its ko_model_scratch's segment).
 */
int ko_spline1d_eval_from(const ko_spline1d *s, double x, size_t *seg,
                          double *y, double *dy);

#ifdef __cplusplus
}
#endif
#endif /* KNEEOPT_SPLINE1D_H */
