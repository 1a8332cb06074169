/* study.c - sensitivity studies, one case per OpenMP task. */
#include "kneeopt/study.h"
#include "kneeopt/status.h"
#include "solve/frame_columns.h"

#include <math.h>
#include <stdint.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#ifdef _OPENMP
#include <omp.h>
#endif

void ko_summarize(const ko_model_class *cls, const ko_frame *frames, size_t n,
                  ko_case_summary *s)
{
    const int cfr = ko_frames_column(cls, "Fr");
    const int cma = ko_frames_column(cls, "ma_eff");
    const int cth = ko_frames_column(cls, "ma_eff_thesis");
    double frsum = 0.0, masum = 0.0;

    memset(s, 0, sizeof *s);
    s->first_failed_theta = NAN;
    s->fr_start = s->fr_start_change_pct = NAN;
    s->fr_max = s->fr_mean = NAN;
    s->ma_eff_mean = s->ma_eff_max = s->ma_eff_peak_theta = NAN;
    s->ma_thesis_max = s->ma_thesis_peak_theta = NAN;
    if (n > 0 && frames[0].converged && cfr >= 0)
        s->fr_start = ko_frames_value(&frames[0], cfr);
    for (size_t k = 0; k < n; k++) {
        const ko_frame *f = &frames[k];
        if (!f->converged) {
            if (isnan(s->first_failed_theta))
                s->first_failed_theta = f->theta;
            continue;
        }
        s->nconverged++;
        if (cfr >= 0) {
            double v = ko_frames_value(f, cfr);
            frsum += v;
            if (!(v <= s->fr_max))
                s->fr_max = v; /* also replaces the initial NaN */
        }
        if (cma >= 0) {
            double v = ko_frames_value(f, cma);
            masum += v;
            if (!(v <= s->ma_eff_max)) {
                s->ma_eff_max = v;
                s->ma_eff_peak_theta = f->theta;
            }
        }
        if (cth >= 0) {
            double v = ko_frames_value(f, cth);
            if (!(v <= s->ma_thesis_max)) {
                s->ma_thesis_max = v;
                s->ma_thesis_peak_theta = f->theta;
            }
        }
    }
    if (s->nconverged > 0) {
        if (cfr >= 0)
            s->fr_mean = frsum / (double)s->nconverged;
        if (cma >= 0)
            s->ma_eff_mean = masum / (double)s->nconverged;
    }
}

static void run_case(const ko_problem *p, ko_study_case *c, void *params)
{
    ko_model *m = NULL;
    double fq = p->fq;

    memcpy(params, p->params, p->cls->params_size);
    c->status = KO_OK;
    for (int a = 0; a < p->study.naxes && c->status == KO_OK; a++)
        if ((c->status = ko_problem_set_scalar(
                 p, params, &fq, p->study.axes[a].key, c->values[a])) != KO_OK)
            ko_problem_check_scalar(p, p->study.axes[a].key, c->values[a],
                                    c->err, sizeof c->err);
    if (c->status == KO_OK)
        c->status = ko_model_create(p->cls, params, &m, c->err, sizeof c->err);
    if (c->status != KO_OK) {
        /* The case's geometry is invalid: every frame is marked. */
        for (size_t k = 0; k < p->nframes; k++)
            ko_frame_unsolved(&c->frames[k], p->theta[k], fq,
                              KO_REASON_GEOMETRY, NAN, 0);
        c->stats.nframes = p->nframes;
        return;
    }
    c->status = ko_sweep_run(m, p->theta, NULL, fq, p->nframes, p->x0,
                             p->weights, &p->solver, c->frames, &c->stats);
    if (c->status == KO_OK) /* load.mode measured or rig */
        c->status = ko_load_apply(&p->load, p->cls, c->frames, p->nframes,
                                  p->solver.stop_on_failure, &c->stats);
    if (c->status != KO_OK)
        snprintf(c->err, sizeof c->err, "sweep failed: %s",
                 ko_status_str(c->status));
    ko_model_destroy(m);
}

size_t ko_study_bytes(const ko_problem *p)
{
    if (!p || p->study.naxes < 1)
        return 0;
    size_t n = 1;
    for (int a = 0; a < p->study.naxes; a++) {
        size_t k = p->study.axes[a].n;
        if (k && n > SIZE_MAX / k)
            return SIZE_MAX;
        n *= k;
    }
    if (p->nframes > (SIZE_MAX - sizeof(ko_study_case)) / sizeof(ko_frame))
        return SIZE_MAX;
    size_t per = sizeof(ko_study_case) + p->nframes * sizeof(ko_frame);
    return n > SIZE_MAX / per ? SIZE_MAX : n * per;
}

int ko_study_run(const ko_problem *p, int nthreads, ko_progress_fn progress,
                 void *ctx, ko_study_result **out)
{
    ko_study_result *r = NULL;
    if (!p || !out || p->study.naxes < 1)
        return KO_ERR_ARG;
    const ko_study_def *s = &p->study;
    *out = NULL;
    /* Every frame is kept for the outputs: refuse before reserving what
     * no machine has (100 cases x 900,001 frames asked for 26 GB). */
    if (ko_study_bytes(p) > KO_STUDY_MAX_BYTES)
        return KO_ERR_RANGE;

    size_t n0 = s->axes[0].n, n1 = s->naxes > 1 ? s->axes[1].n : 1;
    r = calloc(1, sizeof *r);
    if (!r)
        return KO_ERR_NOMEM;
    r->ncases = n0 * n1;
    r->nframes = p->nframes;
    r->nominal = -1;
    r->cases = calloc(r->ncases, sizeof *r->cases);
    if (!r->cases)
        goto nomem;
    for (size_t i = 0; i < r->ncases; i++) {
        ko_study_case *c = &r->cases[i];
        size_t ia = i / n1, ib = i % n1;
        c->values[0] = s->axes[0].values[ia];
        c->offsets[0] = s->axes[0].offsets[ia];
        if (s->naxes > 1) {
            c->values[1] = s->axes[1].values[ib];
            c->offsets[1] = s->axes[1].offsets[ib];
        }
        c->frames = malloc(p->nframes * sizeof *c->frames);
        if (!c->frames)
            goto nomem;
        int nominal = 1;
        for (int a = 0; a < s->naxes; a++)
            nominal &=
                fabs(c->offsets[a]) <= 1e-12 * (1.0 + fabs(c->values[a]));
        if (nominal && r->nominal < 0)
            r->nominal = (long)i;
    }

    /* One case per task; a params buffer per thread, allocated once. */
    size_t done = 0;
    int nomem = 0;
#ifdef _OPENMP
    int nt = nthreads > 0 ? nthreads : omp_get_max_threads();
#pragma omp parallel num_threads(nt)
#else
    (void)nthreads;
#endif
    {
        void *params = malloc(p->cls->params_size);
        if (!params) {
#ifdef _OPENMP
#pragma omp atomic write
#endif
            nomem = 1;
        }
#ifdef _OPENMP
#pragma omp for schedule(dynamic, 1)
#endif
        for (long i = 0; i < (long)r->ncases; i++) {
            if (!params) {
                r->cases[i].status = KO_ERR_NOMEM;
                continue;
            }
            run_case(p, &r->cases[i], params);
            if (progress) {
#ifdef _OPENMP
#pragma omp critical(ko_study_progress)
#endif
                {
                    done++;
                    progress(ctx, done, r->ncases);
                }
            }
        }
        free(params);
    }
    if (nomem)
        goto nomem;

    /* Summaries in case order, after the parallel part. */
    for (size_t i = 0; i < r->ncases; i++)
        ko_summarize(p->cls, r->cases[i].frames, p->nframes,
                     &r->cases[i].summary);
    for (size_t i = 0; i < r->ncases; i++)
        for (size_t a = 0; a < s->nangles; a++) {
            static const char *const q[3] = {"Fr", "ma_eff", "ma_eff_thesis"};
            const ko_frame *f = &r->cases[i].frames[s->angle_frame[a]];
            for (int j = 0; j < 3; j++) {
                int col = ko_frames_column(p->cls, q[j]);
                r->cases[i].summary.at[a][j] = (col >= 0 && f->converged)
                                                   ? ko_frames_value(f, col)
                                                   : (double)NAN;
            }
        }
    if (r->nominal >= 0) {
        double f0 = r->cases[r->nominal].summary.fr_start;
        for (size_t i = 0; i < r->ncases; i++)
            r->cases[i].summary.fr_start_change_pct =
                100.0 * (r->cases[i].summary.fr_start / f0 - 1.0);
    }
    *out = r;
    return KO_OK;

nomem:
    ko_study_result_destroy(r);
    return KO_ERR_NOMEM;
}

void ko_study_result_destroy(ko_study_result *r)
{
    if (!r)
        return;
    if (r->cases)
        for (size_t i = 0; i < r->ncases; i++)
            free(r->cases[i].frames);
    free(r->cases);
    free(r);
}
