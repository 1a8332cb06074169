/* scratch.h - private: the models' use of a caller's ko_model_scratch. */
#ifndef KO_MODEL_SCRATCH_H
#define KO_MODEL_SCRATCH_H
#include "kneeopt/model.h"

#include <math.h>
#include <stdint.h>
#include <string.h>

/* cos(a * pi/180) and sin(a * pi/180) of patellar angle i, a in degrees
 * (the product the models always form: their DEG is the same constant),
 * kept in the context's scratch when it has one.  The degree is not a
 * parameter, so the key (a's bits) is the whole of the argument. */
static inline void ko_ctx_cossin(const ko_frame_ctx *ctx, int i, double a,
                                 double *c, double *s)
{
    const double k = 3.14159265358979323846 / 180.0;
    *c = cos(a * k);
    *s = sin(a * k);
    /* ctx->scratch read (volatile) after the libm call: held in a register
     * across it, it costs the residuals more spills than the memo saves
     * (callgrind, kneeopt_bench) */
    ko_model_scratch *sc = *(ko_model_scratch *const volatile *)&ctx->scratch;
    if (sc) {
        ko_cossin_memo *m = &sc->angle[i];
        memcpy(&m->bits, &a, sizeof m->bits);
        m->valid = 1;
        m->c = *c;
        m->s = *s;
    }
}

/* As ko_ctx_cossin, the values taken from the scratch when it holds angle
 * i's for a (the very ones the libm calls give: the key is a's bit
 * pattern, -0.0 and +0.0 apart). */
static inline void ko_ctx_cossin_recall(const ko_frame_ctx *ctx, int i,
                                        double a, double *c, double *s)
{
    const ko_model_scratch *sc = ctx->scratch;
    if (sc) {
        const ko_cossin_memo *m = &sc->angle[i];
        uint64_t b;
        memcpy(&b, &a, sizeof b);
        if (m->valid && m->bits == b) {
            *c = m->c;
            *s = m->s;
            return;
        }
    }
    ko_ctx_cossin(ctx, i, a, c, s);
}

#endif
