/* synth.c - synthetic knee-simulator trials from the model itself (the
 * thesis's measured trials are not public): the example data under
 * problems/data/simulator/ and the tests' trials. */
#include "kneeopt/simulate.h"
#include "kneeopt/status.h"

#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

/* splitmix64 (Steele, Lea & Flood 2014): a small, well-mixed generator
 * whose stream depends on the seed alone. */
static unsigned long long splitmix(unsigned long long *s)
{
    unsigned long long z = (*s += 0x9e3779b97f4a7c15ull);
    z = (z ^ (z >> 30)) * 0xbf58476d1ce4e5b9ull;
    z = (z ^ (z >> 27)) * 0x94d049bb133111ebull;
    return z ^ (z >> 31);
}

/* A uniform in (0, 1): 53 random bits, never 0. */
static double uniform(unsigned long long *s)
{
    return ((double)(splitmix(s) >> 11) + 0.5) / 9007199254740992.0;
}

/* A standard normal by Box-Muller (one of the pair). */
static double normal(unsigned long long *s)
{
    double u1 = uniform(s), u2 = uniform(s);
    return sqrt(-2.0 * log(u1)) * cos(2.0 * 3.14159265358979323846 * u2);
}

int ko_trial_synthesize(const ko_model *truth, const double *x0, double fq_x0,
                        const double *w, const ko_solver_opts *so, double fs,
                        const ko_synth_opts *o, ko_trial_raw *raw, char *err,
                        size_t errlen)
{
    if (!truth || !x0 || !w || !o || !raw || !(fs > 0.0) ||
        !(o->duration > 0.0) || !(o->calibration > 0.0) || !(fq_x0 > 0.0))
        return KO_ERR_ARG;
    const double pi = 3.14159265358979323846;
    size_t n = (size_t)floor(o->duration * fs + 1e-9) + 1;
    memset(raw, 0, sizeof *raw);
    double *fq = malloc(n * sizeof *fq);
    ko_frame *fr = malloc(n * sizeof *fr);
    int st = KO_ERR_NOMEM;
    raw->n = n;
    raw->time = malloc(n * sizeof *raw->time);
    for (int c = 0; c < KO_NCH; c++)
        raw->ch[c] = malloc(n * sizeof *raw->ch[c]);
    if (!fq || !fr || !raw->time || !raw->ch[KO_NCH - 1] || !raw->ch[0] ||
        !raw->ch[1] || !raw->ch[2] || !raw->ch[3])
        goto fail;
    for (size_t i = 0; i < n; i++) {
        double t = (double)i / fs, s = 0.5 * (1.0 - cos(pi * t / o->duration));
        raw->time[i] = t;
        raw->ch[KO_CH_THETA][i] = o->theta0 + (o->theta1 - o->theta0) * s;
        fq[i] = o->fq0 + (o->fq1 - o->fq0) * s +
                o->fq_wobble * sin(2.0 * pi * 0.7 * t);
        if (!(fq[i] > 0.0)) {
            snprintf(err, errlen, "the quadriceps force is %g N at %g s",
                     fq[i], t);
            st = KO_ERR_ARG;
            goto fail;
        }
    }
    double g[KO_MAX_X];
    for (int i = 0; i < truth->cls->nx; i++)
        g[i] = ko_unit_is_force(truth->cls->x_units[i]) ? x0[i] * fq[0] / fq_x0
                                                        : x0[i];
    ko_solver_opts opts = *so;
    opts.stop_on_failure = 0;
    st = ko_sweep_run(truth, raw->ch[KO_CH_THETA], fq, fq[0], n, g, w, &opts,
                      fr, NULL);
    if (st != KO_OK)
        goto fail;
    for (size_t i = 0; i < n; i++) {
        if (!fr[i].converged) {
            snprintf(err, errlen,
                     "the true rig does not solve at sample %zu (theta %g "
                     "deg): %s",
                     i + 1, fr[i].theta, ko_reason_token(fr[i].reason));
            st = KO_ERR_NOCONV;
            goto fail;
        }
        raw->ch[KO_CH_FQ][i] = fq[i];
        for (int q = 0; q < KO_SIM_NQ; q++)
            raw->ch[ko_sim_quantity_channel(q)][i] =
                ko_sim_predicted(truth->cls, &fr[i], q);
    }
    /* sensor noise and drift, channel by channel, from one stream: the
     * same seed gives the same trial */
    unsigned long long s = o->seed;
    for (int c = 0; c < KO_NCH; c++)
        for (size_t i = 0; i < n; i++) {
            double e = o->noise[c] > 0.0 ? o->noise[c] * normal(&s) : 0.0;
            raw->ch[c][i] +=
                e + (n > 1 ? o->drift[c] * (double)i / (double)(n - 1) : 0.0);
        }
    for (size_t i = 0; i < n; i++)
        raw->ch[KO_CH_FQ][i] /= o->calibration;
    free(fq);
    free(fr);
    return KO_OK;
fail:
    free(fq);
    free(fr);
    ko_trial_raw_free(raw);
    return st;
}
