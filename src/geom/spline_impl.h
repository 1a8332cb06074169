/* spline_impl.h - private: the layout of ko_spline and its evaluation as
 * an inline function, for the models' residuals, which evaluate a spline
 * twice an evaluation (a call through spline.c cost more than the
 * polynomial).  spline.c's ko_spline_eval is this same function. */
#ifndef KO_GEOM_SPLINE_IMPL_H
#define KO_GEOM_SPLINE_IMPL_H

#include <stddef.h>

#include "kneeopt/status.h"

struct ko_spline {
    size_t n;     /* number of points */
    double *pts;  /* 2n interleaved points (copy) */
    double *coef; /* (n-1) segments x 2 coords x 4 coefficients */
};

/* As ko_spline_eval (include/kneeopt/spline.h). */
static inline int ko_spline_eval_inline(const struct ko_spline *s, double t,
                                        double *p, double *d1, double *d2)
{
    double tmax = (double)(s->n - 1);
    /* The negated comparison also rejects NaN. */
    if (!(t >= 0.0 && t <= tmax))
        return KO_ERR_RANGE;
    size_t i = (size_t)t;
    if (i > s->n - 2)
        i = s->n - 2; /* t == n-1 belongs to the last segment */
    double u = t - (double)i;
    const double *c = s->coef + 8 * i;
    for (int d = 0; d < 2; d++, c += 4) {
        p[d] = c[0] + u * (c[1] + u * (c[2] + u * c[3]));
        if (d1)
            d1[d] = c[1] + u * (2.0 * c[2] + u * 3.0 * c[3]);
        if (d2)
            d2[d] = 2.0 * c[2] + 6.0 * u * c[3];
    }
    return KO_OK;
}

#endif
