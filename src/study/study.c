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

/* Case i's values and offsets (axis 0 varies slowest); 1 if it is the
 * nominal case (every offset 0). */
static int case_values(const ko_study_def *s, size_t i, ko_study_case *c)
{
    size_t n1 = s->naxes > 1 ? s->axes[1].n : 1;
    size_t ia = i / n1, ib = i % n1;
    c->values[0] = s->axes[0].values[ia];
    c->offsets[0] = s->axes[0].offsets[ia];
    if (s->naxes > 1) {
        c->values[1] = s->axes[1].values[ib];
        c->offsets[1] = s->axes[1].offsets[ib];
    }
    int nominal = 1;
    for (int a = 0; a < s->naxes; a++)
        nominal &= fabs(c->offsets[a]) <= 1e-12 * (1.0 + fabs(c->values[a]));
    return nominal;
}

static size_t study_ncases(const ko_study_def *s)
{
    return s->axes[0].n * (s->naxes > 1 ? s->axes[1].n : 1);
}

/* Runs cases[0..n) (cases first..first+n of the study) on nthreads
 * threads, one case per OpenMP task; KO_ERR_NOMEM if a thread's buffer
 * could not be had (those cases are marked). */
static int run_cases(const ko_problem *p, ko_study_case *cases, size_t n,
                     int nthreads, ko_progress_fn progress, void *ctx,
                     size_t total)
{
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
        for (long i = 0; i < (long)n; i++) {
            if (!params) {
                cases[i].status = KO_ERR_NOMEM;
                continue;
            }
            run_case(p, &cases[i], params);
            if (progress) {
#ifdef _OPENMP
#pragma omp critical(ko_study_progress)
#endif
                {
                    done++;
                    progress(ctx, done, total);
                }
            }
        }
        free(params);
    }
    return nomem ? KO_ERR_NOMEM : KO_OK;
}

/* The result with every case's values and frame slots, not yet run. */
static int study_alloc(const ko_problem *p, ko_study_result **out)
{
    const ko_study_def *s = &p->study;
    ko_study_result *r = calloc(1, sizeof *r);
    *out = NULL;
    if (!r)
        return KO_ERR_NOMEM;
    r->ncases = study_ncases(s);
    r->nframes = p->nframes;
    r->nominal = -1;
    r->cases = calloc(r->ncases, sizeof *r->cases);
    if (!r->cases)
        goto nomem;
    for (size_t i = 0; i < r->ncases; i++) {
        ko_study_case *c = &r->cases[i];
        c->frames = malloc(p->nframes * sizeof *c->frames);
        if (!c->frames)
            goto nomem;
        if (case_values(s, i, c) && r->nominal < 0)
            r->nominal = (long)i;
    }
    *out = r;
    return KO_OK;
nomem:
    ko_study_result_destroy(r);
    return KO_ERR_NOMEM;
}

/* The summaries, in case order, once every case has run. */
static void study_summarize(const ko_problem *p, ko_study_result *r)
{
    const ko_study_def *s = &p->study;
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
}

/* A spread study's messages: a task is the range of cases it runs; its
 * output, per case, the case's outcome then its frames. */
typedef struct task_msg {
    uint64_t first, n;
} task_msg;

typedef struct case_msg {
    int32_t status;
    int32_t pad;
    ko_sweep_stats stats;
    char err[256];
} case_msg;

int ko_study_task(void *self, const void *in, size_t in_len, void **out,
                  size_t *out_len)
{
    const ko_study_worker *w = self;
    const ko_problem *p = w ? w->p : NULL;
    task_msg t;
    *out = NULL;
    *out_len = 0;
    if (!p || p->study.naxes < 1 || in_len != sizeof t)
        return KO_ERR_ARG;
    memcpy(&t, in, sizeof t);
    size_t total = study_ncases(&p->study);
    if (t.n == 0 || t.first >= total || t.n > total - t.first)
        return KO_ERR_ARG;
    const size_t per = sizeof(case_msg) + p->nframes * sizeof(ko_frame);
    ko_study_case *cases = calloc((size_t)t.n, sizeof *cases);
    char *buf = malloc((size_t)t.n * per);
    int st = cases && buf ? KO_OK : KO_ERR_NOMEM;
    for (size_t k = 0; k < t.n && st == KO_OK; k++) {
        case_values(&p->study, (size_t)t.first + k, &cases[k]);
        /* each case's frames are written in place, in the message */
        cases[k].frames = (ko_frame *)(void *)(buf + k * per + sizeof(case_msg));
    }
    if (st == KO_OK)
        st = run_cases(p, cases, (size_t)t.n, w->nthreads, NULL, NULL, 0);
    if (st == KO_OK)
        for (size_t k = 0; k < t.n; k++) {
            case_msg m;
            memset(&m, 0, sizeof m);
            m.status = cases[k].status;
            m.stats = cases[k].stats;
            memcpy(m.err, cases[k].err, sizeof m.err);
            memcpy(buf + k * per, &m, sizeof m);
        }
    free(cases);
    if (st != KO_OK) {
        free(buf);
        return st;
    }
    *out = buf;
    *out_len = (size_t)t.n * per;
    return KO_OK;
}

int ko_study_run_spread(const ko_problem *p, int nthreads,
                        const ko_study_spread *sp, ko_progress_fn progress,
                        void *ctx, ko_study_result **out)
{
    ko_study_result *r = NULL;
    if (!p || !out || p->study.naxes < 1)
        return KO_ERR_ARG;
    *out = NULL;
    /* Every frame is kept for the outputs: refuse before reserving what
     * no machine has (100 cases x 900,001 frames asked for 26 GB). */
    if (ko_study_bytes(p) > KO_STUDY_MAX_BYTES)
        return KO_ERR_RANGE;
    int st = study_alloc(p, &r);
    if (st != KO_OK)
        return st;
    if (!sp || !sp->tasks || sp->procs < 2) {
        /* One case per task; a params buffer per thread, allocated once. */
        st = run_cases(p, r->cases, r->ncases, nthreads, progress, ctx,
                       r->ncases);
    } else {
        /* Tasks of consecutive cases, 4 a process: enough for the
         * processes that drew cheap cases (a geometry refused at once)
         * to take more. */
        size_t parts = 4 * (size_t)sp->procs;
        size_t chunk = (r->ncases + parts - 1) / parts;
        size_t ntasks = (r->ncases + chunk - 1) / chunk;
        task_msg *msg = calloc(ntasks, sizeof *msg);
        const void **in = calloc(ntasks, sizeof *in);
        size_t *in_len = calloc(ntasks, sizeof *in_len);
        void **res = calloc(ntasks, sizeof *res);
        size_t *res_len = calloc(ntasks, sizeof *res_len);
        ko_study_worker self = {p, nthreads};
        const size_t per = sizeof(case_msg) + p->nframes * sizeof(ko_frame);
        st = msg && in && in_len && res && res_len ? KO_OK : KO_ERR_NOMEM;
        for (size_t k = 0; k < ntasks && st == KO_OK; k++) {
            msg[k].first = k * chunk;
            msg[k].n = r->ncases - k * chunk < chunk ? r->ncases - k * chunk
                                                     : chunk;
            in[k] = &msg[k];
            in_len[k] = sizeof msg[k];
        }
        if (st == KO_OK)
            st = sp->tasks(sp->ctx, ntasks, (const void *const *)in, in_len,
                           res, res_len, ko_study_task, &self);
        for (size_t k = 0; k < ntasks && st == KO_OK; k++) {
            if (!res[k] || res_len[k] != msg[k].n * per) {
                st = KO_ERR_INTERNAL;
                break;
            }
            for (size_t j = 0; j < msg[k].n; j++) {
                const char *b = (const char *)res[k] + j * per;
                ko_study_case *c = &r->cases[msg[k].first + j];
                case_msg m;
                memcpy(&m, b, sizeof m);
                c->status = m.status;
                c->stats = m.stats;
                memcpy(c->err, m.err, sizeof c->err);
                c->err[sizeof c->err - 1] = '\0';
                memcpy(c->frames, b + sizeof m, p->nframes * sizeof(ko_frame));
            }
        }
        if (progress && st == KO_OK)
            progress(ctx, r->ncases, r->ncases);
        for (size_t k = 0; res && k < ntasks; k++)
            free(res[k]);
        free(msg);
        free(in);
        free(in_len);
        free(res);
        free(res_len);
    }
    if (st != KO_OK) {
        ko_study_result_destroy(r);
        return st;
    }
    study_summarize(p, r);
    *out = r;
    return KO_OK;
}

int ko_study_run(const ko_problem *p, int nthreads, ko_progress_fn progress,
                 void *ctx, ko_study_result **out)
{
    return ko_study_run_spread(p, nthreads, NULL, progress, ctx, out);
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
