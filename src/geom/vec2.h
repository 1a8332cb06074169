/* vec2.h - private: the plane geometry both models are written in. */
#ifndef KO_GEOM_VEC2_H
#define KO_GEOM_VEC2_H

#include <math.h>
#include <stdint.h>
#include <string.h>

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

/* The cosine and sine of an angle a in degrees, cos(a * k) and sin(a * k)
 * (k the caller's degree, so the product is the one it always formed),
 * remembered in a memo by ko_cossin_deg and looked up by
 * ko_cossin_deg_recall: the outputs at a solved state need the angles of
 * the residual's last evaluation, which was at that state.  The key is
 * a's bit pattern (-0.0 and +0.0 have different sines), so a recalled
 * value is the very one the libm call gives.  A memo must be per thread
 * (the models declare theirs _Thread_local): a model is shared by the
 * batch evaluator's threads. */
typedef struct ko_cossin_memo {
    uint64_t bits; /* a's bit pattern */
    int valid;
    double c, s;
} ko_cossin_memo;

static inline void ko_cossin_deg(ko_cossin_memo *m, double a, double k,
                                 double *c, double *s)
{
    *c = cos(a * k);
    *s = sin(a * k);
    memcpy(&m->bits, &a, sizeof m->bits);
    m->valid = 1;
    m->c = *c;
    m->s = *s;
}

static inline void ko_cossin_deg_recall(ko_cossin_memo *m, double a, double k,
                                        double *c, double *s)
{
    uint64_t b;
    memcpy(&b, &a, sizeof b);
    if (m->valid && m->bits == b) {
        *c = m->c;
        *s = m->s;
    } else {
        ko_cossin_deg(m, a, k, c, s);
    }
}

#endif
