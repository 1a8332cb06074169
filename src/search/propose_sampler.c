/* propose_sampler.c - the samplers (grid, LHS, Sobol) as a proposer:
 * design i is point i of the sampler, mapped onto the bounds. */
#include "search/proposer.h"
#include "kneeopt/sampler.h"
#include "kneeopt/status.h"

#include <stdio.h>
#include <stdlib.h>

typedef struct sampler_prop {
    const ko_prop_env *env;
    ko_sampler_kind kind;
    ko_sampler *s;
    uint64_t total;
    size_t batch;
} sampler_prop;

int ko_prop_sampler_design(const ko_sampler *s, const ko_design_def *d,
                           uint64_t i, double *v)
{
    double u[KO_MAX_DVARS];
    if (ko_sampler_point(s, i, u) != KO_OK)
        return KO_ERR_ARG;
    for (int j = 0; j < d->nvars; j++) {
        const ko_design_var *dv = &d->vars[j];
        v[j] = dv->lower + u[j] * (dv->upper - dv->lower);
        if (u[j] >= 1.0)
            v[j] = dv->upper; /* exact at the bound */
    }
    return KO_OK;
}

static int sp_design_at(void *self, uint64_t i, double *v)
{
    sampler_prop *sp = self;
    if (i >= sp->total)
        return KO_ERR_ARG;
    return ko_prop_sampler_design(sp->s, sp->env->p->design, i, v);
}

static int sp_create(const ko_prop_env *env, const char *name, void **self,
                     char *err, size_t errlen)
{
    const ko_search_opts *o = env->o;
    const ko_design_def *d = env->p->design;
    if (o->noptions > 0) {
        char w[512];
        snprintf(err, errlen,
                 "%s: the samplers take no options (the NLopt and Ipopt "
                 "optimizers do)",
                 o->option_where && o->option_where[0]
                     ? o->option_where[0]
                     : (snprintf(w, sizeof w, "--opt %s", o->options[0]), w));
        return KO_ERR_INPUT;
    }
    sampler_prop *sp = calloc(1, sizeof *sp);
    if (!sp)
        return KO_ERR_NOMEM;
    sp->env = env;
    ko_sampler_parse(name, &sp->kind);
    if (ko_sampler_create(sp->kind, d->nvars, o->budget, o->seed, &sp->s) !=
        KO_OK) {
        snprintf(err, errlen,
                 "cannot make a %s sample of %llu designs in %d "
                 "dimensions%s",
                 name, (unsigned long long)o->budget, d->nvars,
                 sp->kind == KO_SAMPLER_GRID
                     ? " (a grid needs a budget of at least 2^dimensions)"
                     : "");
        free(sp);
        return KO_ERR_INPUT;
    }
    sp->total = ko_sampler_size(sp->s);
    if (sp->total > o->budget)
        sp->total = o->budget;
    /* batches big enough to keep every thread busy, small enough for a
     * progress line and a log flush every fraction of a second (every
     * thread of every MPI rank counts; the designs do not depend on it) */
    sp->batch = 256 * (size_t)ko_evaluator_width(env->ev);
    *self = sp;
    return KO_OK;
}

static uint64_t sp_planned(void *self)
{
    return ((sampler_prop *)self)->total;
}

static int sp_next_batch(void *self, uint64_t done, ko_prop_batch *b, char *err,
                         size_t errlen)
{
    sampler_prop *sp = self;
    (void)err;
    (void)errlen;
    for (uint64_t i = done; i < sp->total && b->n < sp->batch; i++) {
        double v[KO_MAX_DVARS];
        sp_design_at(sp, i, v);
        if (ko_prop_batch_push(b, v, NULL) != KO_OK)
            return KO_ERR_NOMEM;
    }
    return KO_OK;
}

/* Sobol point i is the sequence's, whatever the budget (sampler.h); a
 * grid's levels and a Latin hypercube's strata depend on it. */
static int sp_extendable(void *self)
{
    return ((sampler_prop *)self)->kind == KO_SAMPLER_SOBOL;
}

static const char *sp_name(void *self)
{
    return ko_sampler_name(((sampler_prop *)self)->kind);
}

static void sp_destroy(void *self)
{
    sampler_prop *sp = self;
    if (!sp)
        return;
    ko_sampler_destroy(sp->s);
    free(sp);
}

const ko_proposer_class ko_proposer_sampler = {
    .family = "sampler",
    .rounds = 0,
    .create = sp_create,
    .planned = sp_planned,
    .next_batch = sp_next_batch,
    .design_at = sp_design_at,
    .extendable = sp_extendable,
    .name = sp_name,
    .destroy = sp_destroy,
};
