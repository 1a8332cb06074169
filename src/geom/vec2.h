/* vec2.h - private: the plane geometry both models are written in. */
#ifndef KO_GEOM_VEC2_H
#define KO_GEOM_VEC2_H

#include <math.h>

/* v = R(a) p with the thesis appendix's rotation R(a) = [c s; -s c],
 * c = cos a, s = sin a. */
static inline void ko_rot(double c, double s, const double *p, double *v)
{
    v[0] = c * p[0] + s * p[1];
    v[1] = -s * p[0] + c * p[1];
}

/* z of the 3-D cross product of (a, 0) and (b, 0). */
static inline double ko_cross(const double *a, const double *b)
{
    return a[0] * b[1] - a[1] * b[0];
}

/* Euclidean length; the models' lengths are centimetres, so the overflow
 * protection of hypot() is not needed and would cost a sixth of a frame. */
static inline double ko_norm2(const double *v)
{
    return sqrt(v[0] * v[0] + v[1] * v[1]);
}

#endif
