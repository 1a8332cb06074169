/* simulate.c - trial processing and the per-trial solve of the thesis's
 * knee-simulator model (sec. 3.3; appendix "Hinged TKR with PSKS Input
 * Driver", the lines after "% filtering"). */
#include "kneeopt/simulate.h"
#include "kneeopt/status.h"
#include "solve/frame_columns.h"

#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

static const char *const ch_names[KO_NCH] = {"theta", "alpha", "Fq", "Fr",
                                             "ma_pl"};
static const char *const ch_units[KO_NCH] = {"deg", "deg", "N", "N", "cm"};
static const char *const ch_dims[KO_NCH] = {"angle", "angle", "force",
                                            "force", "length"};

const char *ko_channel_name(int c)
{
    return c >= 0 && c < KO_NCH ? ch_names[c] : "?";
}

const char *ko_channel_unit(int c)
{
    return c >= 0 && c < KO_NCH ? ch_units[c] : "";
}

const char *ko_channel_dimension(int c)
{
    return c >= 0 && c < KO_NCH ? ch_dims[c] : "";
}

int ko_sim_quantity_channel(int q)
{
    static const int ch[KO_SIM_NQ] = {KO_CH_FR, KO_CH_ALPHA, KO_CH_MAPL};
    return q >= 0 && q < KO_SIM_NQ ? ch[q] : -1;
}

int ko_unit_parse(const char *unit, const char *dimension, double *factor)
{
    static const struct {
        const char *name, *dim;
        double f;
    } units[] = {
        {"deg", "angle", 1.0},
        {"degree", "angle", 1.0},
        {"degrees", "angle", 1.0},
        {"rad", "angle", 180.0 / 3.14159265358979323846},
        {"radian", "angle", 180.0 / 3.14159265358979323846},
        {"radians", "angle", 180.0 / 3.14159265358979323846},
        {"N", "force", 1.0},
        {"kN", "force", 1e3},
        {"mN", "force", 1e-3},
        {"lbf", "force", 4.4482216152605}, /* NIST SP 811, B.8 */
        {"mm", "length", 0.1},
        {"cm", "length", 1.0},
        {"m", "length", 100.0},
        {"in", "length", 2.54},
        {"s", "time", 1.0},
        {"ms", "time", 1e-3},
    };
    if (!unit || !dimension)
        return 0;
    for (size_t i = 0; i < sizeof units / sizeof units[0]; i++)
        if (!strcmp(unit, units[i].name) && !strcmp(dimension, units[i].dim)) {
            if (factor)
                *factor = units[i].f;
            return 1;
        }
    return 0;
}

void ko_sim_opts_default(ko_sim_opts *o)
{
    static const char *const vars[KO_NCH] = {"theta_vec", "alpha_vec",
                                             "Fq_vec", "PF_vec", "PTMA_vec"};
    /* the thesis's units: degrees, newtons, and the moment arm in mm (the
     * driver converts it with 0.1*PTMA_vec) */
    static const char *const units[KO_NCH] = {"deg", "deg", "N", "N", "mm"};
    memset(o, 0, sizeof *o);
    o->fs = 100.0;             /* driver: fs = 100 */
    o->cutoff = 5.0;           /* driver: fc = 5 */
    o->order = 4;              /* gait-laboratory convention */
    o->padlen = -1;            /* scipy's default, 3 (order + 1) */
    o->calibration = 0.865779; /* driver: "corrected calibration" */
    o->stop_angle = 90.0;      /* driver: first frame with theta > 90 */
    o->stride = 5;             /* driver: frms = 1:5:endframe */
    for (int c = 0; c < KO_NCH; c++) {
        snprintf(o->var[c], sizeof o->var[c], "%s", vars[c]);
        snprintf(o->unit[c], sizeof o->unit[c], "%s", units[c]);
    }
    o->var[KO_NCH][0] = '\0'; /* the thesis's .mat files carry no time */
    snprintf(o->unit[KO_NCH], sizeof o->unit[KO_NCH], "s");
}

void ko_trial_raw_free(ko_trial_raw *r)
{
    if (!r)
        return;
    for (int c = 0; c < KO_NCH; c++) {
        free(r->ch[c]);
        r->ch[c] = NULL;
    }
    free(r->time);
    r->time = NULL;
    r->n = 0;
}

void ko_trial_free(ko_trial *t)
{
    if (!t)
        return;
    for (int c = 0; c < KO_NCH; c++) {
        free(t->ch[c]);
        t->ch[c] = NULL;
    }
    free(t->sample);
    t->sample = NULL;
    t->n = 0;
}

void ko_sim_def_destroy(ko_sim_def *s)
{
    if (!s)
        return;
    for (size_t i = 0; i < s->ntrials; i++)
        ko_trial_free(&s->trials[i]);
    free(s);
}

int ko_trial_process(const ko_sim_opts *o, const ko_trial_raw *raw,
                     ko_trial *t, char *err, size_t errlen)
{
    const size_t n = raw->n;
    double *f[KO_NCH] = {0};
    double b[KO_SIM_MAX_ORDER + 1], a[KO_SIM_MAX_ORDER + 1];
    int st = KO_OK;

    t->nraw = n;
    t->n = 0;
    if (n == 0) {
        snprintf(err, errlen, "the trial has no samples");
        return KO_ERR_INPUT;
    }
    if (o->cutoff > 0.0) {
        size_t pad = o->padlen < 0 ? (size_t)(3 * (o->order + 1))
                                   : (size_t)o->padlen;
        if (n <= pad || n < 2) {
            snprintf(err, errlen,
                     "%zu samples: the low-pass filter's padding needs more "
                     "than %zu (simulate.filter.padding)",
                     n, pad);
            return KO_ERR_INPUT;
        }
        if (!(o->cutoff < 0.5 * o->fs)) {
            snprintf(err, errlen,
                     "simulate.filter.cutoff %g Hz: expected below the "
                     "Nyquist frequency %g Hz",
                     o->cutoff, 0.5 * o->fs);
            return KO_ERR_INPUT;
        }
        /* a design the filter refuses (order, wn) is refused here too */
        if ((st = ko_butter_lowpass(o->order, o->cutoff / (0.5 * o->fs), b,
                                    a)) != KO_OK)
            return st;
    }
    for (int c = 0; c < KO_NCH; c++) {
        f[c] = malloc(n * sizeof *f[c]);
        if (!f[c]) {
            st = KO_ERR_NOMEM;
            goto done;
        }
        if (o->cutoff > 0.0)
            st = ko_butter_filtfilt(o->order, o->cutoff / (0.5 * o->fs),
                                    raw->ch[c], n, o->padlen, f[c]);
        else
            memcpy(f[c], raw->ch[c], n * sizeof *f[c]);
        if (st != KO_OK)
            goto done;
        for (size_t i = 0; i < n; i++)
            if (!isfinite(f[c][i])) {
                /* values near the largest double overflow in the filter's
                 * sums: no measurement is that large */
                snprintf(err, errlen,
                         "%s at sample %zu is not finite after the low-pass "
                         "filter (values of up to %g in the file)",
                         ko_channel_name(c), i + 1, raw->ch[c][i]);
                st = KO_ERR_INPUT;
                goto done;
            }
    }
    /* the driver's endframe: the first sample (after filtering) past the
     * stop angle.  Its loop leaves endframe = 0, and so no frames, when
     * none is; here the trial is then kept to its end. */
    size_t end = n - 1;
    for (size_t i = 0; i < n; i++)
        if (f[KO_CH_THETA][i] > o->stop_angle) {
            end = i;
            break;
        }
    t->end = end;
    /* frms = 1:5:endframe, i.e. samples 0, stride, ... up to end */
    size_t kept = end / (size_t)o->stride + 1;
    t->sample = malloc(kept * sizeof *t->sample);
    for (int c = 0; c < KO_NCH && t->sample; c++)
        if (!(t->ch[c] = malloc(kept * sizeof *t->ch[c])))
            break;
    if (!t->sample || !t->ch[KO_NCH - 1]) {
        ko_trial_free(t);
        st = KO_ERR_NOMEM;
        goto done;
    }
    for (size_t k = 0; k < kept; k++) {
        size_t i = k * (size_t)o->stride;
        t->sample[k] = i;
        for (int c = 0; c < KO_NCH; c++)
            t->ch[c][k] = f[c][i];
        t->ch[KO_CH_FQ][k] *= o->calibration;
    }
    t->n = kept;
    if (kept < 1) {
        snprintf(err, errlen, "no frame kept");
        st = KO_ERR_INPUT;
    }
done:
    for (int c = 0; c < KO_NCH; c++)
        free(f[c]);
    return st;
}

/* Column of each compared quantity in a frame (ko_frames_column). */
static int quantity_column(const ko_model_class *cls, int q)
{
    static const char *const names[KO_SIM_NQ] = {"Fr", "alpha", "ma_pl"};
    return q >= 0 && q < KO_SIM_NQ ? ko_frames_column(cls, names[q]) : -1;
}

double ko_sim_predicted(const ko_model_class *cls, const ko_frame *f, int q)
{
    int col = quantity_column(cls, q);
    if (col < 0 || !f->converged)
        return (double)NAN;
    return ko_frames_value(f, col);
}

int ko_sim_trial_run(const ko_model *m, const ko_trial *t, const double *x0,
                     double fq0, const double *w, const ko_solver_opts *opts,
                     ko_frame *frames, ko_sim_trial_result *res)
{
    if (!m || !t || !x0 || !w || !frames || !res || t->n == 0 ||
        !(fq0 > 0.0))
        return KO_ERR_ARG;
    for (int q = 0; q < KO_SIM_NQ; q++)
        if (quantity_column(m->cls, q) < 0)
            return KO_ERR_ARG;
    memset(res, 0, sizeof *res);
    const double *fq = t->ch[KO_CH_FQ];
    for (size_t k = 0; k < t->n; k++)
        if (!(fq[k] > 0.0 && isfinite(fq[k])))
            return KO_ERR_ARG; /* the loader refuses such trials */
    /* the guess's forces were read at fq0; the first frame's load is
     * the measured one (forces are linear in Fq) */
    double g[KO_MAX_X];
    for (int i = 0; i < m->cls->nx; i++)
        g[i] = ko_unit_is_force(m->cls->x_units[i]) ? x0[i] * fq[0] / fq0
                                                    : x0[i];
    ko_solver_opts so = *opts;
    so.stop_on_failure = 0; /* a failed frame is flagged, the rest go on */
    ko_sweep_stats stats;
    int st = ko_sweep_run(m, t->ch[KO_CH_THETA], fq, fq[0], t->n, g, w, &so,
                          frames, &stats);
    if (st != KO_OK)
        return st;
    res->nframes = t->n;
    res->nfailed = t->n - stats.nconverged;
    for (int q = 0; q < KO_SIM_NQ; q++) {
        const double *meas = t->ch[ko_sim_quantity_channel(q)];
        double s = 0.0;
        size_t used = 0;
        for (size_t k = 0; k < t->n; k++) {
            double pv = ko_sim_predicted(m->cls, &frames[k], q);
            if (!isfinite(pv))
                continue;
            s += (pv - meas[k]) * (pv - meas[k]);
            used++;
        }
        res->rmse[q] = used ? sqrt(s / (double)used) : (double)NAN;
    }
    return KO_OK;
}

void ko_sim_mean_sd(const double *v, size_t n, double *mean, double *sd,
                    size_t *count)
{
    double s = 0.0;
    size_t c = 0;
    for (size_t i = 0; i < n; i++)
        if (isfinite(v[i])) {
            s += v[i];
            c++;
        }
    if (count)
        *count = c;
    if (c == 0) {
        *mean = *sd = (double)NAN;
        return;
    }
    double mu = s / (double)c, ss = 0.0;
    for (size_t i = 0; i < n; i++)
        if (isfinite(v[i]))
            ss += (v[i] - mu) * (v[i] - mu);
    *mean = mu;
    /* MATLAB's std (the thesis's Table 5): normalised by n - 1 */
    *sd = c > 1 ? sqrt(ss / (double)(c - 1)) : 0.0;
}
