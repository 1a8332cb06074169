/*
 * propose_nlopt.c - Pareto fronts from NLopt subproblems.
 *
 * The front is traced by single-objective subproblems (subproblem.h):
 * first each objective alone (the anchors, the ends of the front), then
 * epsilon-constraint or Chebyshev subproblems aimed into the largest gaps
 * of the front found so far, a round of `per_round` at a time.  The
 * subproblems of a round are independent tasks, run in parallel threads:
 * each has its own nlopt_opt (never shared: NLopt is re-entrant per
 * object), its own design workspace and, for the stochastic algorithms,
 * its own seed drawn from the run's seed and the task's number.  A task
 * records every design it evaluates; the round's records go to the log
 * in task order after the round, so the front is the same for any
 * number of threads.
 *
 * Gradients (gradient=exact, the default): ko_design_gradient, through the
 * equilibrium by the implicit function theorem, for every row at once.
 * With gradient=differences: forward differences in the unit cube (step
 * fd_step, stepping back from an upper bound; a side whose design fails
 * where the centre does not is replaced by the other side), each perturbed
 * design an ordinary evaluation, logged and archived.  Either way the
 * failed-frame row is piecewise constant: its gradient is taken as 0.
 */
#include "search/proposer.h"
#include "search/subproblem.h"
#include "kneeopt/status.h"

#include <math.h>
#include <nlopt.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#ifdef _OPENMP
#include <omp.h>
#endif

typedef struct alg_info {
    const char *name;
    nlopt_algorithm alg; /* the algorithm itself */
    int gradient;        /* 1: it asks for gradients */
    int wrap;            /* 1: no constraints of its own: inside AUGLAG */
    int stochastic;
} alg_info;

static const alg_info algs[] = {
    {"slsqp", NLOPT_LD_SLSQP, 1, 0, 0},
    {"mma", NLOPT_LD_MMA, 1, 0, 0},
    {"ccsaq", NLOPT_LD_CCSAQ, 1, 0, 0},
    {"cobyla", NLOPT_LN_COBYLA, 0, 0, 0},
    {"bobyqa", NLOPT_LN_BOBYQA, 0, 1, 0},
    {"direct-l", NLOPT_GN_ORIG_DIRECT_L, 0, 0, 0},
    {"isres", NLOPT_GN_ISRES, 0, 0, 1},
    {"mlsl", NLOPT_G_MLSL_LDS, 1, 1, 1},
};

/* Options (--opt NAME=VALUE) and their defaults. */
typedef struct nl_opts {
    int subproblems; /* in all, anchors included */
    int per_round;   /* subproblems a round */
    double xtol_rel; /* NLopt's relative x tolerance */
    double ftol_rel; /* ... and f tolerance */
    long maxeval;    /* most designs a subproblem evaluates (0: the
                        budget shared out) */
    double fd_step;  /* forward-difference step, unit cube */
    double min_gap;  /* smallest scaled front gap worth a subproblem */
    int chebyshev;   /* scalarisation */
    int population;  /* ISRES population (0: NLopt's) */
    int exact;       /* 1: gradients through the equilibrium */
    double window;   /* row screening (ko_sub_screen); 1 = all rows */
    int pad;         /* frames kept beside each screened-in frame */
} nl_opts;

static const char *const option_names[] = {
    "subproblems", "per_round", "xtol_rel", "ftol_rel",
    "maxeval",     "fd_step",   "min_gap",  "scalarization",
    "population",  "gradient",  "window",   "pad"};

/* One recorded evaluation of a task. */
typedef struct task {
    ko_sub sub;
    double aim;
    double u0[KO_MAX_DVARS];
    long cap;          /* designs it may evaluate */
    ko_prop_batch rec; /* what it evaluated */
    int code;          /* nlopt_result */
    long ngrad;        /* gradients computed */
    int status;        /* KO_OK or a fatal status */
    /* the callback's state */
    const struct nlopt_prop *np;
    ko_design_ws *ws;
    nlopt_opt opt;
    int m;
    double *val, *val2, *g, *g2, *dgdt; /* lay.n / m */
    double *dval, *J;                   /* nvars x lay.n, m x nvars */
    unsigned char *keep;                /* rows kept (lay.n) */
    double last_x[KO_MAX_DVARS + 1];
    double last_v[KO_MAX_DVARS]; /* the design at last_x ... */
    ko_design_eval last_e;       /* ... and its evaluation */
    int have_last;
} task;

typedef struct nlopt_prop {
    const ko_prop_env *env;
    const ko_problem *p;
    const ko_design_def *d;
    const alg_info *alg;
    nl_opts o;
    char name[64];
    ko_smooth_layout lay;
    ko_sub_history h;
    int round;
    uint64_t used; /* designs evaluated so far (logged) */
    long ngrad;    /* gradients in all */
    int codes[32]; /* subproblems ended with nlopt_result code - 8 + ... */
    double nominal_min[KO_MAX_OBJ];
    int restore_tasks; /* --resume: task lines read in this round */
} nlopt_prop;

#define CODE_SLOT(c) ((c) + 8 >= 0 && (c) + 8 < 32 ? (c) + 8 : 31)

static int parse_options(nlopt_prop *np, char *err, size_t errlen)
{
    const ko_search_opts *so = np->env->o;
    nl_opts *o = &np->o;
    o->subproblems = 32;
    o->per_round = 8;
    o->xtol_rel = 1e-6;
    o->ftol_rel =
        0.0; /* off: with the epigraph objective t a step that moves only the
                design leaves f unchanged, and would stop the run */
    o->maxeval = 0;
    o->fd_step = 1e-6;
    o->min_gap = 1e-3;
    o->chebyshev = np->d->nobj != 2;
    o->population = 0;
    o->exact = 1;
    o->window = 0.2;
    o->pad = 5;
    int st = ko_prop_check_names(so, option_names,
                                 sizeof option_names / sizeof *option_names,
                                 np->name, err, errlen);
    double x[10] = {o->subproblems, o->per_round,       o->xtol_rel,
                    o->ftol_rel,    (double)o->maxeval, o->fd_step,
                    o->min_gap,     o->population,      o->window,
                    o->pad};
    if (st == KO_OK)
        st = ko_prop_int(so, "subproblems", 1, KO_SUB_MAX_SOLVED, &x[0], err,
                         errlen);
    if (st == KO_OK)
        st = ko_prop_int(so, "per_round", 1, 256, &x[1], err, errlen);
    if (st == KO_OK)
        st = ko_prop_num(so, "xtol_rel", 0, 1, &x[2], err, errlen);
    if (st == KO_OK)
        st = ko_prop_num(so, "ftol_rel", 0, 1, &x[3], err, errlen);
    if (st == KO_OK)
        st = ko_prop_int(so, "maxeval", 0, 1e12, &x[4], err, errlen);
    if (st == KO_OK)
        st = ko_prop_num(so, "fd_step", 1e-12, 0.1, &x[5], err, errlen);
    if (st == KO_OK)
        st = ko_prop_num(so, "min_gap", 0, 10, &x[6], err, errlen);
    if (st == KO_OK)
        st = ko_prop_int(so, "population", 0, 1e6, &x[7], err, errlen);
    if (st == KO_OK)
        st = ko_prop_num(so, "window", 0, 1, &x[8], err, errlen);
    if (st == KO_OK)
        st = ko_prop_int(so, "pad", 0, 1e6, &x[9], err, errlen);
    if (st != KO_OK)
        return st;
    o->window = x[8];
    o->pad = (int)x[9];
    o->subproblems = (int)x[0];
    o->per_round = (int)x[1];
    o->xtol_rel = x[2];
    o->ftol_rel = x[3];
    o->maxeval = (long)x[4];
    o->fd_step = x[5];
    o->min_gap = x[6];
    o->population = (int)x[7];
    /* options that exist but do nothing for this algorithm: refused
     * rather than silently recorded */
    static const struct {
        const char *key;
        const char *why;
    } inapplicable[] = {{"population", "only nlopt:isres has a population"},
                        {"gradient", "this method uses no gradients"},
                        {"fd_step", "this method uses no gradients"}};
    for (size_t i = 0; i < sizeof inapplicable / sizeof *inapplicable; i++) {
        int applies = !strcmp(inapplicable[i].key, "population")
                          ? np->alg->alg == NLOPT_GN_ISRES
                          : np->alg->gradient;
        char w[512];
        if (!applies && ko_prop_option(so, inapplicable[i].key)) {
            snprintf(err, errlen, "%s: %s (%s)",
                     ko_prop_where(so, inapplicable[i].key, w, sizeof w),
                     inapplicable[i].why, np->name);
            return KO_ERR_INPUT;
        }
    }
    int st2 = ko_prop_choice(so, "gradient", "exact", "differences", &o->exact,
                             err, errlen);
    if (st2 == KO_OK && o->exact && np->alg->gradient &&
        ko_design_uses_trials(np->d)) {
        snprintf(err, errlen,
                 "%s: an RMSE objective against the simulator trials has no "
                 "exact gradient; use --opt gradient=differences or a "
                 "derivative-free algorithm (nlopt:bobyqa, nlopt:cobyla)",
                 np->name);
        st2 = KO_ERR_INPUT;
    }
    if (st2 == KO_OK)
        st2 =
            ko_prop_scalarization(so, np->d->nobj, &o->chebyshev, err, errlen);
    if (st2 != KO_OK)
        return st2;
    return KO_OK;
}

/* ------------------------------------------------------------ a task */

/* Evaluates design u into t->val (smooth values) and records it.
 * Returns 0, or 1 when the task may evaluate no more (its cap, a stop
 * request) or a fatal status was met. */
static int task_eval(task *t, const double *u, double *val)
{
    const nlopt_prop *np = t->np;
    const ko_search_opts *so = np->env->o;
    if ((long)t->rec.n >= t->cap || (so->stop && *so->stop) ||
        t->status != KO_OK)
        return 1;
    double *v = t->last_v;
    ko_design_eval *e = &t->last_e;
    ko_sub_design(np->d, u, v);
    int st = ko_design_evaluate(np->p, v, t->ws, e);
    if (st == KO_OK)
        st = ko_prop_batch_push(&t->rec, v, e);
    if (st != KO_OK) {
        t->status = st;
        return 1;
    }
    ko_design_smooth_values(np->p, t->ws, e, val);
    return 0;
}

static int failed(const nlopt_prop *np, const double *val)
{
    return val[np->lay.cons_off] > 0.0; /* the failed-frame share */
}

static double obj_fn(unsigned n, const double *x, double *grad, void *data)
{
    (void)data;
    if (grad) {
        memset(grad, 0, n * sizeof *grad);
        grad[n - 1] = 1.0;
    }
    return x[n - 1]; /* the epigraph variable */
}

/* Values of g at u (and t); with grad, forward differences. */
static void cons_fn(unsigned m, double *result, unsigned n, const double *x,
                    double *grad, void *data)
{
    task *t = data;
    const nlopt_prop *np = t->np;
    const int nv = (int)n - 1, nobj = np->d->nobj;
    const double tt = x[nv];
    int same = t->have_last && !memcmp(x, t->last_x, nv * sizeof *x);
    if (!same) {
        if (task_eval(t, x, t->val)) {
            nlopt_force_stop(t->opt);
            /* the last values stand in: NLopt stops on return */
            if (!t->have_last)
                memset(t->val, 0, (size_t)np->lay.n * sizeof *t->val);
        } else {
            memcpy(t->last_x, x, nv * sizeof *x);
            t->have_last = 1;
        }
    }
    ko_sub_constraints(&t->sub, &np->lay, nobj, t->val, tt, result, t->dgdt);
    if (!grad)
        return;
    t->ngrad++;
    if (np->o.exact) {
        /* the workspace still holds the design at x (last_x) */
        int st = ko_design_gradient(np->p, t->ws, t->last_v, &t->last_e, t->val,
                                    t->dval);
        if (st < 0 || st == KO_ERR_NOMEM) {
            t->status = KO_ERR_NOMEM;
            nlopt_force_stop(t->opt);
        }
        ko_sub_jacobian(&t->sub, &np->lay, np->d, t->dval, t->J);
        for (unsigned i = 0; i < m; i++) {
            for (int j = 0; j < nv; j++)
                grad[i * n + (unsigned)j] =
                    t->J[i * (unsigned)nv + (unsigned)j];
            grad[i * n + (unsigned)nv] = t->dgdt[i];
        }
        return;
    }
    int base_failed = failed(np, t->val);
    for (int j = 0; j < nv; j++) {
        double u[KO_MAX_DVARS];
        memcpy(u, x, nv * sizeof *u);
        double h = np->o.fd_step;
        if (u[j] + h > 1.0)
            h = -h; /* stay inside the box */
        u[j] += h;
        int ok = 0;
        for (int side = 0; side < 2 && !ok; side++) {
            if (side == 1) { /* the other side, if this one failed */
                h = -h;
                u[j] = x[j] + h;
                if (u[j] < 0.0 || u[j] > 1.0)
                    break;
            }
            if (task_eval(t, u, t->val2)) {
                nlopt_force_stop(t->opt);
                break;
            }
            ok = base_failed || !failed(np, t->val2);
        }
        if (ok)
            ko_sub_constraints(&t->sub, &np->lay, nobj, t->val2, tt, t->g2,
                               NULL);
        for (unsigned i = 0; i < m; i++)
            grad[i * n + (unsigned)j] = ok ? (t->g2[i] - result[i]) / h : 0.0;
    }
    /* the failed-frame row: piecewise constant */
    int fr = ko_sub_fail_row(&t->sub, &np->lay, nobj);
    for (unsigned j = 0; j < n; j++)
        grad[(unsigned)fr * n + j] = 0.0;
    for (unsigned i = 0; i < m; i++)
        grad[i * n + (unsigned)nv] = t->dgdt[i];
}

static void task_run(task *t, uint64_t seed)
{
    const nlopt_prop *np = t->np;
    const ko_design_def *d = np->d;
    const int nv = d->nvars, n = nv + 1;
    double x[KO_MAX_DVARS + 1], lb[KO_MAX_DVARS + 1], ub[KO_MAX_DVARS + 1];
    nlopt_opt opt = NULL, sub = NULL, local = NULL;
    double *tol = NULL;

    /* the start first: evaluated, and its values choose the rows */
    t->val = malloc((size_t)np->lay.n * sizeof *t->val);
    t->val2 = malloc((size_t)np->lay.n * sizeof *t->val2);
    t->dval = malloc((size_t)nv * (size_t)np->lay.n * sizeof *t->dval);
    t->keep = malloc((size_t)np->lay.n);
    if (!t->val || !t->val2 || !t->dval || !t->keep ||
        ko_design_ws_create(np->p, &t->ws) != KO_OK) {
        t->status = KO_ERR_NOMEM;
        goto out;
    }
    if (task_eval(t, t->u0, t->val)) {
        t->code = NLOPT_FORCED_STOP;
        goto out;
    }
    if (np->o.window < 1.0) {
        ko_sub_screen(&t->sub, &np->lay, d, np->p->nframes, t->val,
                      np->o.window, np->o.pad, t->keep);
        t->sub.keep = t->keep;
    }
    t->m = ko_sub_rows(&t->sub, &np->lay, d->nobj);
    t->g = malloc((size_t)t->m * sizeof *t->g);
    t->g2 = malloc((size_t)t->m * sizeof *t->g2);
    t->dgdt = malloc((size_t)t->m * sizeof *t->dgdt);
    t->J = malloc((size_t)t->m * (size_t)nv * sizeof *t->J);
    tol = malloc((size_t)t->m * sizeof *tol);
    if (!t->g || !t->g2 || !t->dgdt || !tol || !t->J) {
        t->status = KO_ERR_NOMEM;
        goto out;
    }
    /* NLopt returns the best point that meets every row within its
     * tolerance; with 0, an SQP iterate 1e-14 over an active bound loses
     * to the start, so the rows get 1e-8 (scaled objective units,
     * spline parameter, degrees: far below anything that matters) */
    for (int i = 0; i < t->m; i++)
        tol[i] = 1e-8;
    memcpy(t->last_x, t->u0, (size_t)nv * sizeof *x);
    t->have_last = 1;
    memcpy(x, t->u0, (size_t)nv * sizeof *x);
    x[nv] = ko_sub_t(&t->sub, &np->lay, d->nobj, t->val);
    for (int j = 0; j < nv; j++) {
        lb[j] = 0.0;
        ub[j] = 1.0;
    }
    /* t's box: two scaled units either side (the global methods sample
     * it, and MMA's asymptotes scale with it: 18x slower in a box five
     * times as wide); lowered below when the solution reaches its floor */
    lb[nv] = fmin(-1.0, x[nv]) - 2.0;
    ub[nv] = fmax(2.0, x[nv]) + 2.0;

    const alg_info *a = np->alg;
    if (a->wrap) {
        opt = nlopt_create(NLOPT_AUGLAG, (unsigned)n);
        sub = nlopt_create(a->alg, (unsigned)n);
        if (sub && a->alg == NLOPT_G_MLSL_LDS) {
            local = nlopt_create(NLOPT_LD_LBFGS, (unsigned)n);
            if (local) {
                nlopt_set_xtol_rel(local, np->o.xtol_rel);
                nlopt_set_ftol_rel(local, np->o.ftol_rel);
                nlopt_set_local_optimizer(sub, local);
            }
        }
        if (sub) {
            nlopt_set_xtol_rel(sub, np->o.xtol_rel);
            nlopt_set_ftol_rel(sub, np->o.ftol_rel);
            nlopt_set_maxeval(sub, (int)(t->cap > 1 << 30 ? 1 << 30 : t->cap));
            if (opt)
                nlopt_set_local_optimizer(opt, sub);
        }
    } else {
        opt = nlopt_create(a->alg, (unsigned)n);
    }
    if (!opt || (a->wrap && !sub) || (a->alg == NLOPT_G_MLSL_LDS && !local)) {
        t->status = KO_ERR_NOMEM;
        goto out;
    }
    t->opt = opt;
    nlopt_set_lower_bounds(opt, lb);
    nlopt_set_upper_bounds(opt, ub);
    /* derivative-free methods: NLopt's first steps are a quarter of each
     * box side; t's box is wide, so its step is one scaled unit */
    double dx[KO_MAX_DVARS + 1];
    if (nlopt_get_initial_step(opt, x, dx) == NLOPT_SUCCESS) {
        dx[nv] = 0.5;
        nlopt_set_initial_step(opt, dx);
    }
    nlopt_set_min_objective(opt, obj_fn, t);
    if (nlopt_add_inequality_mconstraint(opt, (unsigned)t->m, cons_fn, t,
                                         tol) != NLOPT_SUCCESS) {
        /* never an unconstrained solve in its place */
        t->status = KO_ERR_NOMEM;
        goto out;
    }
    nlopt_set_xtol_rel(opt, np->o.xtol_rel);
    nlopt_set_ftol_rel(opt, np->o.ftol_rel);
    nlopt_set_maxeval(opt, (int)(t->cap > 1 << 30 ? 1 << 30 : t->cap));
    if (a->alg == NLOPT_LD_MMA || a->alg == NLOPT_LD_CCSAQ) {
        /* NLopt solves MMA's dual to 1e-14 relative with up to 100,000
         * evaluations, in as many variables as rows: most of a run's time
         * on thousands of per-frame rows.  1e-9 is far below the outer
         * tolerances and makes them 10-50x faster on the hinge problem. */
        nlopt_set_param(opt, "dual_ftol_rel", 1e-9);
        nlopt_set_param(opt, "dual_maxeval", 2000);
    }
    if (a->alg == NLOPT_GN_ISRES && np->o.population > 0)
        nlopt_set_population(opt, (unsigned)np->o.population);
    /* NLopt's generator is per thread: seeded here, in the thread that
     * runs the task, from the task alone */
    nlopt_srand((unsigned long)seed);
    double fmin;
    t->code = nlopt_optimize(opt, x, &fmin);
    /* t ended on the floor of its box (before any front the scale is a
     * tenth of the nominal value, so an anchor may improve by more than
     * the box allows): lower the floor and go on from there, a few times */
    for (int again = 0;
         again < 8 && t->code > 0 && t->status == KO_OK &&
         x[nv] <= lb[nv] + 1e-6 * (ub[nv] - lb[nv]) && (long)t->rec.n < t->cap;
         again++) {
        lb[nv] -= 4.0;
        nlopt_set_lower_bounds(opt, lb);
        t->code = nlopt_optimize(opt, x, &fmin);
    }
out:
    nlopt_destroy(local);
    nlopt_destroy(sub);
    nlopt_destroy(opt);
    t->opt = NULL;
    free(tol);
    free(t->val);
    free(t->val2);
    free(t->g);
    free(t->g2);
    free(t->dgdt);
    free(t->dval);
    free(t->J);
    free(t->keep);
    t->keep = NULL;
    t->sub.keep = NULL;
    t->val = t->val2 = t->g = t->g2 = t->dgdt = t->dval = t->J = NULL;
    ko_design_ws_destroy(t->ws);
    t->ws = NULL;
}


/* ------------------------------------------------------------ tasks over MPI */

static uint64_t task_seed(const nlopt_prop *np, int k)
{
    return np->env->o->seed * 1000003u + (uint64_t)np->round * 1024u +
           (uint64_t)k;
}

/* What a rank needs to run a task (task_run's inputs), and what it sends
 * back: the designs and evaluations it recorded, its code and counts.
 * Plain bytes: every rank runs the same kneeopt build (the MPI meeting
 * checks the problem and ko_design_eval's size). */
typedef struct task_in {
    ko_sub sub; /* keep is NULL: task_run screens the rows itself */
    double aim;
    double u0[KO_MAX_DVARS];
    long cap;
    uint64_t seed;
} task_in;

typedef struct task_out {
    int code, status;
    long ngrad;
    uint64_t n; /* then n designs (nvars doubles) and n evaluations */
} task_out;

static int np_run_task(void *self, const void *in, size_t in_len, void **out,
                       size_t *out_len)
{
    nlopt_prop *np = self;
    const int nv = np->d->nvars;
    task_in ti;
    if (in_len != sizeof ti)
        return KO_ERR_ARG;
    memcpy(&ti, in, sizeof ti);
    task t;
    memset(&t, 0, sizeof t);
    t.sub = ti.sub;
    t.sub.keep = NULL;
    t.aim = ti.aim;
    t.cap = ti.cap;
    t.np = np;
    t.rec.nvars = nv;
    memcpy(t.u0, ti.u0, sizeof t.u0);
    task_run(&t, ti.seed);
    task_out to = {t.code, t.status, t.ngrad, (uint64_t)t.rec.n};
    size_t len = sizeof to + t.rec.n * ((size_t)nv * sizeof(double) +
                                       sizeof(ko_design_eval));
    char *b = malloc(len);
    if (!b) {
        ko_prop_batch_free(&t.rec);
        return KO_ERR_NOMEM;
    }
    memcpy(b, &to, sizeof to);
    if (t.rec.n) {
        memcpy(b + sizeof to, t.rec.designs,
               t.rec.n * (size_t)nv * sizeof(double));
        memcpy(b + sizeof to + t.rec.n * (size_t)nv * sizeof(double),
               t.rec.evals, t.rec.n * sizeof(ko_design_eval));
    }
    ko_prop_batch_free(&t.rec);
    *out = b;
    *out_len = len;
    return KO_OK;
}

/* Runs the round's tasks through the evaluator's backend (MPI ranks):
 * KO_ERR_ARG when there is none. */
static int tasks_spread(nlopt_prop *np, task *ts, int nt)
{
    const int nv = np->d->nvars;
    task_in *ti = calloc((size_t)nt, sizeof *ti);
    const void **in = calloc((size_t)nt, sizeof *in);
    size_t *in_len = calloc((size_t)nt, sizeof *in_len);
    void **out = calloc((size_t)nt, sizeof *out);
    size_t *out_len = calloc((size_t)nt, sizeof *out_len);
    int st = KO_ERR_NOMEM;
    if (!ti || !in || !in_len || !out || !out_len)
        goto done;
    for (int k = 0; k < nt; k++) {
        ti[k].sub = ts[k].sub;
        ti[k].sub.keep = NULL;
        ti[k].aim = ts[k].aim;
        memcpy(ti[k].u0, ts[k].u0, sizeof ti[k].u0);
        ti[k].cap = ts[k].cap;
        ti[k].seed = task_seed(np, k);
        in[k] = &ti[k];
        in_len[k] = sizeof ti[k];
    }
    st = ko_evaluator_tasks(np->env->ev, (size_t)nt, in, in_len, out, out_len,
                            np_run_task, np);
    for (int k = 0; k < nt && st == KO_OK; k++) {
        task_out to;
        if (out_len[k] < sizeof to) {
            st = KO_ERR_INTERNAL;
            break;
        }
        memcpy(&to, out[k], sizeof to);
        size_t per = (size_t)nv * sizeof(double) + sizeof(ko_design_eval);
        if (out_len[k] != sizeof to + to.n * per) {
            st = KO_ERR_INTERNAL;
            break;
        }
        ts[k].code = to.code;
        ts[k].status = to.status;
        ts[k].ngrad = to.ngrad;
        const char *b = (const char *)out[k] + sizeof to;
        for (uint64_t i = 0; i < to.n && st == KO_OK; i++) {
            double v[KO_MAX_DVARS];
            ko_design_eval e;
            memcpy(v, b + i * (size_t)nv * sizeof(double),
                   (size_t)nv * sizeof(double));
            memcpy(&e,
                   b + to.n * (size_t)nv * sizeof(double) + i * sizeof e,
                   sizeof e);
            st = ko_prop_batch_push(&ts[k].rec, v, &e);
        }
    }
done:
    for (int k = 0; out && k < nt; k++)
        free(out[k]);
    free(ti);
    free(in);
    free(in_len);
    free(out);
    free(out_len);
    return st;
}

/* ------------------------------------------------------------ proposer */

static int np_create(const ko_prop_env *env, const char *name, void **self,
                     char *err, size_t errlen)
{
    nlopt_prop *np = calloc(1, sizeof *np);
    if (!np)
        return KO_ERR_NOMEM;
    np->env = env;
    np->p = env->p;
    np->d = env->p->design;
    for (size_t i = 0; i < sizeof algs / sizeof algs[0]; i++)
        if (!strcmp(algs[i].name, name))
            np->alg = &algs[i];
    if (!np->alg) {
        free(np);
        snprintf(err, errlen, "unknown NLopt algorithm '%s'", name);
        return KO_ERR_INPUT;
    }
    snprintf(np->name, sizeof np->name, "nlopt:%s", name);

    int st = parse_options(np, err, errlen);
    if (st != KO_OK) {
        free(np);
        return st;
    }
    np->h.chebyshev = np->o.chebyshev;
    np->h.total = np->o.subproblems;
    ko_design_smooth_layout(np->p, &np->lay);
    for (int i = 0; i < np->d->nobj; i++)
        np->nominal_min[i] =
            ko_design_min_value(np->d, i, env->nominal->obj[i]);
    *self = np;
    return KO_OK;
}

static uint64_t np_planned(void *self)
{
    return ((nlopt_prop *)self)->env->o->budget;
}

static const char *np_name(void *self)
{
    return ((nlopt_prop *)self)->name;
}

static void history_add(nlopt_prop *np, double aim, int code, long ngrad)
{
    ko_sub_history_add(&np->h, aim);
    np->codes[CODE_SLOT(code)]++;
    np->ngrad += ngrad;
}

static int np_next_batch(void *self, uint64_t done, ko_prop_batch *b, char *err,
                         size_t errlen)
{
    nlopt_prop *np = self;
    const ko_design_def *d = np->d;
    const ko_search_opts *so = np->env->o;
    uint64_t left = so->budget > done ? so->budget - done : 0;
    int want = np->o.subproblems - np->h.solved;
    if (want > np->o.per_round)
        want = np->o.per_round;
    if (want <= 0 || left == 0)
        return KO_OK; /* finished */
    /* a small budget: fewer subproblems, each with enough designs to get
     * somewhere (KO_SUB_MIN_EVALS a variable), rather than many starved */
    uint64_t fit = left / ko_sub_min_evals(d->nvars);
    if ((uint64_t)want > fit)
        want = fit > 0 ? (int)fit : 1;
    ko_sub subs[256];
    uint64_t start[256];
    double aim[256];
    if (want > 256)
        want = 256;
    int nt = ko_sub_plan(np->env->archive, d->nobj, np->nominal_min, &np->h,
                         want, np->o.min_gap, subs, start, aim);
    if (nt < 0) {
        snprintf(err, errlen, "planning the next subproblems: out of memory");
        return KO_ERR_NOMEM;
    }
    if (nt == 0 || nt > want)
        return KO_OK; /* no gap left worth a subproblem */
    /* the budget shared out: what is left over the subproblems to come */
    /* one objective: its anchor is the whole plan */
    long cap =
        ko_sub_cap(left, d->nobj == 1 ? 1 : np->o.subproblems - np->h.solved,
                   nt, d->nvars);
    if (np->h.solved < d->nobj) /* the anchors' round */
        cap = ko_sub_anchor_cap(cap, left, nt);
    if (np->o.maxeval > 0 && cap > np->o.maxeval)
        cap = np->o.maxeval;
    if (cap < 1)
        cap = 1;
    task *ts = calloc((size_t)nt, sizeof *ts);
    if (!ts)
        return KO_ERR_NOMEM;
    for (int k = 0; k < nt; k++) {
        double v[KO_MAX_DVARS];
        ts[k].sub = subs[k];
        ts[k].aim = aim[k];
        ts[k].cap = cap;
        ts[k].np = np;
        ts[k].rec.nvars = d->nvars;
        if (start[k] == KO_SUB_NOMINAL ||
            np->env->design_of(np->env->core, start[k], v) != KO_OK)
            ko_design_nominal(np->p, v);
        ko_sub_unit(d, v, ts[k].u0);
    }
    int nth = ko_evaluator_nthreads(np->env->ev);
    /* over MPI ranks when there are any (the same tasks, each on one
     * rank's thread: the same results), else on this process's threads */
    int spread = nt > 1 ? tasks_spread(np, ts, nt) : KO_ERR_ARG;
    if (spread == KO_ERR_ARG) {
#ifdef _OPENMP
#pragma omp parallel for num_threads(nth) schedule(dynamic, 1)
#endif
        for (int k = 0; k < nt; k++)
            task_run(&ts[k], task_seed(np, k));
    } else if (spread != KO_OK) {
        for (int k = 0; k < nt; k++)
            ko_prop_batch_free(&ts[k].rec);
        free(ts);
        snprintf(err, errlen, "nlopt subproblems over MPI: %s",
                 ko_status_str(spread));
        return spread;
    }
    (void)nth;
    int st = KO_OK, stopped = so->stop && *so->stop;
    for (int k = 0; k < nt && st == KO_OK; k++)
        if (ts[k].status != KO_OK) {
            st = ts[k].status;
            snprintf(err, errlen, "nlopt subproblem %d: %s", k,
                     ko_status_str(st));
        }
    /* an interrupted round is dropped whole: resumed, it starts again */
    size_t mlen = 0, mcap = 256 * (size_t)nt + 128;
    char *mk = stopped ? NULL : malloc(mcap);
    if (!stopped && !mk)
        st = KO_ERR_NOMEM;
    for (int k = 0; k < nt && st == KO_OK && !stopped; k++) {
        const task *t = &ts[k];
        for (size_t i = 0; i < t->rec.n && st == KO_OK; i++)
            st = ko_prop_batch_push(b, t->rec.designs + i * (size_t)d->nvars,
                                    &t->rec.evals[i]);
        mlen += (size_t)snprintf(mk + mlen, mcap - mlen,
                                 "# round %d task %d kind %d aim %a code %d "
                                 "evals %zu grads %ld\n",
                                 np->round, k, (int)t->sub.kind, t->aim,
                                 t->code, t->rec.n, t->ngrad);
        history_add(np, t->aim, t->code, t->ngrad);
    }
    if (st == KO_OK && !stopped) {
        snprintf(mk + mlen, mcap - mlen, "# round %d end\n", np->round);
        b->marker = mk;
        b->evaluated = 1;
        np->round++;
        mk = NULL;
    }
    free(mk);
    for (int k = 0; k < nt; k++)
        ko_prop_batch_free(&ts[k].rec);
    free(ts);
    if (stopped)
        b->n = 0;
    return st;
}

/* Reads back a marker line; *rows grows by the designs it claims.  Task
 * lines must come in order, then the round's end line. */
static int np_restore(void *self, const char *line, uint64_t *rows)
{
    nlopt_prop *np = self;
    int round, k, kind, code, used = -1;
    size_t nev;
    long ng;
    char aimbuf[64];
    if (sscanf(line,
               "# round %d task %d kind %d aim %63s code %d evals %zu "
               "grads %ld%n",
               &round, &k, &kind, aimbuf, &code, &nev, &ng, &used) == 7 &&
        used > 0 && line[used] == '\0' && round == np->round &&
        k == np->restore_tasks && kind >= 0 && kind <= KO_SUB_CHEBYSHEV &&
        nev <= (size_t)1 << 40 && ng >= 0 && ng <= (long)1 << 40) {
        history_add(np, strtod(aimbuf, NULL), code, ng);
        np->restore_tasks++;
        *rows += nev;
        return KO_OK;
    }
    used = -1;
    if (sscanf(line, "# round %d end%n", &round, &used) == 1 && used > 0 &&
        line[used] == '\0' && round == np->round && np->restore_tasks > 0) {
        np->round++;
        np->restore_tasks = 0;
        return KO_OK;
    }
    return KO_ERR_INPUT;
}

/* run.json: subproblems and their NLopt exit codes */
static void np_write_json(void *self, FILE *f)
{
    nlopt_prop *np = self;
    fprintf(f,
            "  \"subproblems_solved\": %d,\n  \"rounds\": %d,\n"
            "  \"gradients\": %ld,\n  \"gradient_method\": \"%s\",\n"
            "  \"subproblem_exit_codes\": {",
            np->h.solved, np->round, np->ngrad,
            !np->alg->gradient ? "none (derivative-free)"
            : np->o.exact      ? "implicit function theorem"
                               : "forward differences");
    int first = 1;
    for (int c = 0; c < 32; c++)
        if (np->codes[c]) {
            /* kneeopt forces NLopt to stop only at a subproblem's share
             * of the budget (an interrupted round is never logged) */
            const char *name =
                c - 8 == NLOPT_FORCED_STOP
                    ? "EVALUATION_CAP"
                    : nlopt_result_to_string((nlopt_result)(c - 8));
            fprintf(f, "%s\"%s\": %d", first ? "" : ", ", name ? name : "other",
                    np->codes[c]);
            first = 0;
        }
    fprintf(f, "},\n");
}

static void np_destroy(void *self)
{
    free(self);
}

const ko_proposer_class ko_proposer_nlopt = {
    .family = "nlopt",
    .rounds = 1,
    .create = np_create,
    .planned = np_planned,
    .next_batch = np_next_batch,
    .restore = np_restore,
    .write_json = np_write_json,
    .run_task = np_run_task,
    .name = np_name,
    .destroy = np_destroy,
};
