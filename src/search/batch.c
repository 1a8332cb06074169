/* batch.c - a batch of designs, one OpenMP task each. */
#include "kneeopt/search.h"
#include "kneeopt/status.h"

#include <stdlib.h>

#ifdef _OPENMP
#include <omp.h>
#endif

struct ko_evaluator {
    const ko_problem *p;
    int nthreads;
    ko_design_ws **ws; /* one per thread, allocated once */
    ko_eval_backend backend; /* run == NULL: this process only */
};

int ko_evaluator_create(const ko_problem *p, int nthreads, ko_evaluator **out)
{
    if (!p || !p->design || !p->design->prepared || !out)
        return KO_ERR_ARG;
#ifdef _OPENMP
    if (nthreads <= 0)
        nthreads = omp_get_max_threads();
#else
    nthreads = 1;
#endif
    ko_evaluator *e = calloc(1, sizeof *e);
    if (!e)
        return KO_ERR_NOMEM;
    e->p = p;
    e->nthreads = nthreads;
    e->ws = calloc((size_t)nthreads, sizeof *e->ws);
    if (!e->ws)
        goto nomem;
    for (int t = 0; t < nthreads; t++)
        if (ko_design_ws_create(p, &e->ws[t]) != KO_OK)
            goto nomem;
    *out = e;
    return KO_OK;
nomem:
    ko_evaluator_destroy(e);
    return KO_ERR_NOMEM;
}

void ko_evaluator_destroy(ko_evaluator *e)
{
    if (!e)
        return;
    if (e->ws)
        for (int t = 0; t < e->nthreads; t++)
            ko_design_ws_destroy(e->ws[t]);
    free(e->ws);
    free(e);
}

int ko_evaluator_nthreads(const ko_evaluator *e)
{
    return e->nthreads;
}

int ko_evaluator_run(ko_evaluator *e, const double *designs, size_t n,
                     ko_design_eval *results)
{
    return ko_evaluator_run_smooth(e, designs, n, results, NULL, 0);
}

void ko_evaluator_set_backend(ko_evaluator *e, const ko_eval_backend *b)
{
    if (b)
        e->backend = *b;
    else
        e->backend.run = NULL;
}

int ko_evaluator_width(const ko_evaluator *e)
{
    return e->backend.run && e->backend.width ? e->backend.width(e->backend.ctx)
                                              : e->nthreads;
}

int ko_evaluator_tasks(ko_evaluator *e, size_t n, const void *const *in,
                       const size_t *in_len, void **out, size_t *out_len,
                       int (*local)(void *self, const void *in, size_t in_len,
                                    void **out, size_t *out_len),
                       void *self)
{
    if (!e->backend.run || !e->backend.tasks)
        return KO_ERR_ARG;
    return e->backend.tasks(e->backend.ctx, n, in, in_len, out, out_len, local,
                            self);
}

int ko_evaluator_run_smooth(ko_evaluator *e, const double *designs, size_t n,
                            ko_design_eval *results, double *vals, size_t nval)
{
    if (e->backend.run)
        return e->backend.run(e->backend.ctx, e, designs, n, results, vals,
                              nval);
    return ko_evaluator_run_local(e, designs, n, results, vals, nval);
}

int ko_evaluator_run_local(ko_evaluator *e, const double *designs, size_t n,
                           ko_design_eval *results, double *vals, size_t nval)
{
    const int nv = e->p->design->nvars;
    int status = KO_OK;
#ifdef _OPENMP
    /* one design a chunk: designs differ tenfold in cost (an infeasible
     * one stops early), and 1 us of scheduling is nothing next to 200 */
#pragma omp parallel for num_threads(e->nthreads) schedule(dynamic, 1)
#endif
    for (long i = 0; i < (long)n; i++) {
#ifdef _OPENMP
        ko_design_ws *ws = e->ws[omp_get_thread_num()];
#else
        ko_design_ws *ws = e->ws[0];
#endif
        int st = ko_design_evaluate(e->p, designs + (size_t)i * (size_t)nv, ws,
                                    &results[i]);
        if (st == KO_OK && vals)
            ko_design_smooth_values(e->p, ws, &results[i],
                                    vals + (size_t)i * nval);
        if (st != KO_OK) {
#ifdef _OPENMP
#pragma omp atomic write
#endif
            status = st;
        }
    }
    return status;
}
