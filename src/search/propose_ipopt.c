/*
 * propose_ipopt.c - a Pareto front by Ipopt epsilon continuation.
 *
 * For two objectives: the two anchors (each objective alone), then a chain
 * of epsilon-constraint subproblems (subproblem.h) that walks the bound on
 * the second objective from the first anchor's value down to the
 * second's, each subproblem warm-started from its neighbour's primal and
 * dual solution (Ipopt's warm_start_init_point).  With another number of
 * objectives, or --opt scalarization=chebyshev, the subproblems are
 * planned from the front's gaps as for NLopt and warm-started from the
 * best member (primal only).  Every subproblem is a round of its own: its
 * marker in the log carries the chain's scaling and the solution, primal
 * and dual, that the next one starts from, so --resume continues the chain
 * where it stood.
 *
 * Threads: Debian's Ipopt 3.11 with MUMPS crashes when two threads call
 * IpoptSolve at once, so only this thread ever calls Ipopt.  The second
 * core works inside the callbacks: the forward-difference Jacobian's
 * nvars + 1 designs are one parallel batch of the evaluator.
 *
 * Hessian: limited-memory quasi-Newton (L-BFGS); bounds are bounds.
 */
#include "search/proposer.h"
#include "search/subproblem.h"
#include "kneeopt/status.h"

#include <coin/IpStdCInterface.h>
#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

typedef struct ip_opts {
    int subproblems;
    int max_iter;
    double tol;
    double fd_step;
    long maxeval; /* most designs a subproblem evaluates (0: shared) */
    int warm;     /* warm starts along the chain */
    int chebyshev;
    double min_gap;
    int exact;     /* gradients through the equilibrium */
    double window; /* row screening (ko_sub_screen); 1 = all rows */
    int pad;       /* frames kept beside each screened-in frame */
} ip_opts;

static const char *const option_names[] = {
    "subproblems",   "max_iter", "tol",      "fd_step", "maxeval", "warm_start",
    "scalarization", "min_gap",  "gradient", "window",  "pad"};

typedef struct ipopt_prop {
    const ko_prop_env *env;
    const ko_problem *p;
    const ko_design_def *d;
    ip_opts o;
    ko_smooth_layout lay;
    ko_sub_history h;
    double nominal_min[KO_MAX_OBJ];
    int round;
    long ngrad;
    int codes[256];    /* by ApplicationReturnStatus + 200 (clamped) */
                       /* the chain (two objectives, epsilon) */
    int chain_started; /* scaling fixed, eps_top/bot set */
    int chain_k;       /* the chain's subproblems (fixed at its start) */
    double z[KO_MAX_OBJ], r[KO_MAX_OBJ];
    double eps_top, eps_bot; /* scaled bounds on objective 1 */
    int have_warm;
    int m;                       /* rows of the chain's subproblems */
    double *wx, *wg, *wzl, *wzu; /* warm start: x (n), mult_g (m), bounds */
    /* the current subproblem's state */
    ko_sub sub;
    ko_prop_batch *rec;
    long cap;
    int capped;
    int status;
    ko_design_ws *ws;
    double *val; /* lay.n: at cx */
    double cx[KO_MAX_DVARS];
    int have_cx;
    double *fdv; /* (nvars + 1) x lay.n, the Jacobian's batch */
    double *fdd; /* (nvars + 1) x nvars designs */
    ko_design_eval *fde;
    double *g2, *dgdt;
    double *dval, *J;        /* exact: nvars x lay.n, m x nvars */
    unsigned char *ckeep;    /* the chain's rows (fixed along it) */
    unsigned char *tkeep;    /* another subproblem's rows */
    unsigned char *akeep;    /* scratch */
    double cv[KO_MAX_DVARS]; /* the design at cx ... */
    ko_design_eval ce;       /* ... and its evaluation (exact) */
} ipopt_prop;

#define CODE_SLOT(c) ((c) + 200 < 0 ? 0 : (c) + 200 > 255 ? 255 : (c) + 200)

static int parse_options(ipopt_prop *ip, char *err, size_t errlen)
{
    const ko_search_opts *so = ip->env->o;
    ip_opts *o = &ip->o;
    o->subproblems = 32;
    o->max_iter = 100;
    o->tol = 1e-6;
    o->fd_step = 1e-6;
    o->maxeval = 0;
    o->warm = 1;
    o->chebyshev = ip->d->nobj != 2;
    o->min_gap = 1e-3;
    o->exact = 1;
    o->window = 0.2;
    o->pad = 5;

    int st = ko_prop_check_names(so, option_names,
                                 sizeof option_names / sizeof *option_names,
                                 "ipopt", err, errlen);
    double x[6] = {o->subproblems, o->max_iter,        o->tol,
                   o->fd_step,     (double)o->maxeval, o->min_gap};
    if (st == KO_OK)
        st = ko_prop_int(so, "subproblems", 1, KO_SUB_MAX_SOLVED, &x[0], err,
                         errlen);
    if (st == KO_OK)
        st = ko_prop_int(so, "max_iter", 1, 100000, &x[1], err, errlen);
    if (st == KO_OK)
        st = ko_prop_num(so, "tol", 1e-14, 1, &x[2], err, errlen);
    if (st == KO_OK)
        st = ko_prop_num(so, "fd_step", 1e-12, 0.1, &x[3], err, errlen);
    if (st == KO_OK)
        st = ko_prop_int(so, "maxeval", 0, 1e12, &x[4], err, errlen);
    if (st == KO_OK)
        st = ko_prop_num(so, "min_gap", 0, 10, &x[5], err, errlen);
    double wp[2] = {o->window, o->pad};
    if (st == KO_OK)
        st = ko_prop_num(so, "window", 0, 1, &wp[0], err, errlen);
    if (st == KO_OK)
        st = ko_prop_int(so, "pad", 0, 1e6, &wp[1], err, errlen);
    if (st != KO_OK)
        return st;
    o->window = wp[0];
    o->pad = (int)wp[1];
    o->subproblems = (int)x[0];
    o->max_iter = (int)x[1];
    o->tol = x[2];
    o->fd_step = x[3];
    o->maxeval = (long)x[4];
    o->min_gap = x[5];
    int st2 = ko_prop_choice(so, "gradient", "exact", "differences", &o->exact,
                             err, errlen);
    if (st2 == KO_OK && o->exact && ko_design_uses_trials(ip->d)) {
        snprintf(err, errlen,
                 "ipopt: an RMSE objective against the simulator trials has "
                 "no exact gradient; use --opt gradient=differences or a "
                 "derivative-free algorithm (nlopt:bobyqa, nlopt:cobyla)");
        st2 = KO_ERR_INPUT;
    }
    if (st2 == KO_OK)
        st2 =
            ko_prop_scalarization(so, ip->d->nobj, &o->chebyshev, err, errlen);
    if (st2 == KO_OK)
        st2 = ko_prop_choice(so, "warm_start", "yes", "no", &o->warm, err,
                             errlen);
    if (st2 != KO_OK)
        return st2;
    return KO_OK;
}

/* ------------------------------------------------------------ callbacks */

static int over(ipopt_prop *ip, size_t more)
{
    const ko_search_opts *so = ip->env->o;
    if ((long)(ip->rec->n + more) > ip->cap || (so->stop && *so->stop))
        ip->capped = 1;
    return ip->capped || ip->status != KO_OK;
}

/* Designs of the batch evaluated in parallel, recorded in order. */
static int eval_batch(ipopt_prop *ip, const double *designs, size_t n,
                      double *vals)
{
    int st = ko_evaluator_run_smooth(ip->env->ev, designs, n, ip->fde, vals,
                                     (size_t)ip->lay.n);
    for (size_t i = 0; i < n && st == KO_OK; i++)
        st = ko_prop_batch_push(ip->rec, designs + i * (size_t)ip->d->nvars,
                                &ip->fde[i]);
    if (st != KO_OK)
        ip->status = st;
    return st;
}

/* The smooth values at x (cached). */
static int values_at(ipopt_prop *ip, const double *x)
{
    const int nv = ip->d->nvars;
    if (ip->have_cx && !memcmp(ip->cx, x, (size_t)nv * sizeof *x))
        return 1;
    if (over(ip, 1))
        return ip->have_cx; /* stale values while Ipopt is stopped */
    double *v = ip->cv;
    ko_sub_design(ip->d, x, v);
    if (ip->o.exact) {
        /* on this thread's workspace, which the gradient then reads */
        int st = ko_design_evaluate(ip->p, v, ip->ws, &ip->ce);
        if (st == KO_OK)
            st = ko_prop_batch_push(ip->rec, v, &ip->ce);
        if (st != KO_OK) {
            ip->status = st;
            return 0;
        }
        ko_design_smooth_values(ip->p, ip->ws, &ip->ce, ip->val);
    } else if (eval_batch(ip, v, 1, ip->val) != KO_OK) {
        return 0;
    }
    memcpy(ip->cx, x, (size_t)nv * sizeof *x);
    ip->have_cx = 1;
    return 1;
}

static Bool cb_f(Index n, Number *x, Bool new_x, Number *obj, UserDataPtr ud)
{
    (void)new_x;
    (void)ud;
    *obj = x[n - 1];
    return TRUE;
}

static Bool cb_grad_f(Index n, Number *x, Bool new_x, Number *grad,
                      UserDataPtr ud)
{
    (void)x;
    (void)new_x;
    (void)ud;
    memset(grad, 0, (size_t)n * sizeof *grad);
    grad[n - 1] = 1.0;
    return TRUE;
}

static Bool cb_g(Index n, Number *x, Bool new_x, Index m, Number *g,
                 UserDataPtr ud)
{
    ipopt_prop *ip = ud;
    (void)new_x;
    (void)m;
    if (!values_at(ip, x))
        return FALSE;
    ko_sub_constraints(&ip->sub, &ip->lay, ip->d->nobj, ip->val, x[n - 1], g,
                       NULL);
    return TRUE;
}

static Bool cb_jac_g(Index n, Number *x, Bool new_x, Index m, Index nele,
                     Index *iRow, Index *jCol, Number *values, UserDataPtr ud)
{
    ipopt_prop *ip = ud;
    const int nv = ip->d->nvars;
    (void)new_x;
    (void)nele;
    if (!values) { /* dense structure, row-major */
        for (Index i = 0, k = 0; i < m; i++)
            for (Index j = 0; j < n; j++, k++) {
                iRow[k] = i;
                jCol[k] = j;
            }
        return TRUE;
    }
    if (!values_at(ip, x))
        return FALSE;
    double *g = ip->g2 + m, t = x[n - 1];
    ko_sub_constraints(&ip->sub, &ip->lay, ip->d->nobj, ip->val, t, g,
                       ip->dgdt);
    if (ip->o.exact) {
        /* the workspace holds the design at x (values_at) */
        int st = ko_design_gradient(ip->p, ip->ws, ip->cv, &ip->ce, ip->val,
                                    ip->dval);
        if (st < 0) {
            ip->status = st;
            return FALSE;
        }
        ip->ngrad++;
        ko_sub_jacobian(&ip->sub, &ip->lay, ip->d, ip->dval, ip->J);
        for (Index i = 0; i < m; i++) {
            for (int j = 0; j < nv; j++)
                values[i * n + j] = ip->J[i * nv + j];
            values[i * n + nv] = ip->dgdt[i];
        }
        return TRUE;
    }
    /* the perturbed designs: one parallel batch */
    double h[KO_MAX_DVARS];
    for (int j = 0; j < nv; j++) {
        double u[KO_MAX_DVARS];
        memcpy(u, x, (size_t)nv * sizeof *u);
        h[j] = u[j] + ip->o.fd_step > 1.0 ? -ip->o.fd_step : ip->o.fd_step;
        u[j] += h[j];
        ko_sub_design(ip->d, u, ip->fdd + (size_t)j * (size_t)nv);
    }
    int base_failed = ip->val[ip->lay.cons_off] > 0.0;
    if (!over(ip, (size_t)nv)) {
        if (eval_batch(ip, ip->fdd, (size_t)nv, ip->fdv) != KO_OK)
            return FALSE;
        ip->ngrad++;
    } else {
        /* stopped: a zero Jacobian in x, Ipopt ends at this iteration */
        for (int j = 0; j < nv; j++)
            memcpy(ip->fdv + (size_t)j * (size_t)ip->lay.n, ip->val,
                   (size_t)ip->lay.n * sizeof *ip->val);
    }
    for (int j = 0; j < nv; j++) {
        const double *vj = ip->fdv + (size_t)j * (size_t)ip->lay.n;
        int ok = base_failed || vj[ip->lay.cons_off] <= 0.0;
        ko_sub_constraints(&ip->sub, &ip->lay, ip->d->nobj, vj, t, ip->g2,
                           NULL);
        for (Index i = 0; i < m; i++)
            values[i * n + j] = ok ? (ip->g2[i] - g[i]) / h[j] : 0.0;
    }
    int fr = ko_sub_fail_row(&ip->sub, &ip->lay,
                             ip->d->nobj); /* the failed-frame row: constant */
    for (Index i = 0; i < m; i++)
        values[i * n + nv] = ip->dgdt[i];
    for (Index j = 0; j < n; j++)
        values[fr * n + j] = 0.0;
    return TRUE;
}

static Bool cb_h(Index n, Number *x, Bool new_x, Number obj_factor, Index m,
                 Number *lambda, Bool new_lambda, Index nele, Index *iRow,
                 Index *jCol, Number *values, UserDataPtr ud)
{
    (void)n, (void)x, (void)new_x, (void)obj_factor, (void)m, (void)lambda;
    (void)new_lambda, (void)nele, (void)iRow, (void)jCol, (void)values;
    (void)ud;
    return FALSE; /* limited-memory Hessian: never asked */
}

static Bool cb_iter(Index alg_mod, Index iter, Number obj, Number inf_pr,
                    Number inf_du, Number mu, Number d_norm, Number reg,
                    Number alpha_du, Number alpha_pr, Index ls, UserDataPtr ud)
{
    ipopt_prop *ip = ud;
    (void)alg_mod, (void)iter, (void)obj, (void)inf_pr, (void)inf_du;
    (void)mu, (void)d_norm, (void)reg, (void)alpha_du, (void)alpha_pr;
    (void)ls;
    return ip->capped || ip->status != KO_OK ? FALSE : TRUE;
}

/* Solves ip->sub from x (n = nvars + 1; t is reset to the start's value);
 * with warm, from the duals too.  x, mult_g (m), zl, zu (n) receive the
 * solution.  Returns the Ipopt status. */
static int solve(ipopt_prop *ip, double *x, int m, int warm, double *mult_g,
                 double *zl, double *zu)
{
    const int nv = ip->d->nvars, n = nv + 1;
    double xl[KO_MAX_DVARS + 1], xu[KO_MAX_DVARS + 1];
    double *gl = malloc((size_t)m * sizeof *gl),
           *gu = malloc((size_t)m * sizeof *gu);
    int code = Insufficient_Memory;
    if (!gl || !gu) {
        ip->status = KO_ERR_NOMEM;
        goto out;
    }
    if (!values_at(ip, x)) {
        code = User_Requested_Stop;
        goto out;
    }
    double t0 = ko_sub_t(&ip->sub, &ip->lay, ip->d->nobj, ip->val);
    if (!warm)
        x[nv] = t0;
    for (int j = 0; j < nv; j++) {
        xl[j] = 0.0;
        xu[j] = 1.0;
    }
    /* t's box as for NLopt: room for ten scaled units of improvement
     * (an anchor may double its objective); free, it let the first
     * iterations stride into failing designs */
    xl[nv] = fmin(-1.0, fmin(t0, x[nv])) - 10.0;
    xu[nv] = fmax(2.0, fmax(t0, x[nv])) + 10.0;
    for (int i = 0; i < m; i++) {
        gl[i] = -2e19; /* -infinity to Ipopt */
        gu[i] = 0.0;
    }
    IpoptProblem nlp =
        CreateIpoptProblem(n, xl, xu, m, gl, gu, m * n, 0, 0, cb_f, cb_g,
                           cb_grad_f, cb_jac_g, cb_h);
    if (!nlp) {
        ip->status = KO_ERR_NOMEM;
        goto out;
    }
    AddIpoptStrOption(nlp, "option_file_name", "");
    AddIpoptIntOption(nlp, "print_level", 0);
    AddIpoptStrOption(nlp, "sb", "yes");
    AddIpoptStrOption(nlp, "hessian_approximation", "limited-memory");
    AddIpoptNumOption(nlp, "tol", ip->o.tol);
    AddIpoptNumOption(nlp, "acceptable_tol", 10 * ip->o.tol);
    AddIpoptIntOption(nlp, "max_iter", ip->o.max_iter);
    if (warm) {
        AddIpoptStrOption(nlp, "warm_start_init_point", "yes");
        AddIpoptNumOption(nlp, "warm_start_bound_push", 1e-6);
        AddIpoptNumOption(nlp, "warm_start_mult_bound_push", 1e-6);
        AddIpoptNumOption(nlp, "mu_init", 1e-4);
    }
    SetIntermediateCallback(nlp, cb_iter);
    double obj, *g = malloc((size_t)m * sizeof *g);
    if (!g) {
        FreeIpoptProblem(nlp);
        ip->status = KO_ERR_NOMEM;
        goto out;
    }
    code = IpoptSolve(nlp, x, g, &obj, mult_g, zl, zu, ip);
    free(g);
    FreeIpoptProblem(nlp);
out:
    free(gl);
    free(gu);
    return code;
}

/* ------------------------------------------------------------ proposer */

static void ip_destroy(void *self)
{
    ipopt_prop *ip = self;
    if (!ip)
        return;
    free(ip->wx);
    free(ip->wg);
    free(ip->wzl);
    free(ip->wzu);
    free(ip->val);
    free(ip->fdv);
    free(ip->fdd);
    free(ip->fde);
    free(ip->g2);
    free(ip->dgdt);
    free(ip->dval);
    free(ip->J);
    free(ip->ckeep);
    free(ip->tkeep);
    free(ip->akeep);
    ko_design_ws_destroy(ip->ws);
    free(ip);
}

static int ip_create(const ko_prop_env *env, const char *name, void **self,
                     char *err, size_t errlen)
{
    (void)name;
    ipopt_prop *ip = calloc(1, sizeof *ip);
    if (!ip)
        return KO_ERR_NOMEM;
    ip->env = env;
    ip->p = env->p;
    ip->d = env->p->design;
    int st = parse_options(ip, err, errlen);
    if (st != KO_OK) {
        free(ip);
        return st;
    }
    ip->h.chebyshev = ip->o.chebyshev;
    ip->h.total = ip->o.subproblems;
    ko_design_smooth_layout(ip->p, &ip->lay);
    for (int i = 0; i < ip->d->nobj; i++)
        ip->nominal_min[i] =
            ko_design_min_value(ip->d, i, env->nominal->obj[i]);
    const size_t nv = (size_t)ip->d->nvars, nl = (size_t)ip->lay.n;
    /* rows: at most every objective's values and the constraints */
    const size_t mmax = nl;
    ip->val = malloc(nl * sizeof *ip->val);
    ip->fdv = malloc((nv + 1) * nl * sizeof *ip->fdv);
    ip->fdd = malloc((nv + 1) * nv * sizeof *ip->fdd);
    ip->fde = malloc((nv + 1) * sizeof *ip->fde);
    ip->g2 = malloc(2 * mmax * sizeof *ip->g2);
    ip->dgdt = malloc(mmax * sizeof *ip->dgdt);
    ip->wx = calloc(nv + 1, sizeof *ip->wx);
    ip->wg = calloc(mmax, sizeof *ip->wg);
    ip->wzl = calloc(nv + 1, sizeof *ip->wzl);
    ip->wzu = calloc(nv + 1, sizeof *ip->wzu);
    ip->dval = malloc(nv * nl * sizeof *ip->dval);
    ip->J = malloc(mmax * nv * sizeof *ip->J);
    ip->ckeep = calloc(nl, 1);
    ip->tkeep = calloc(nl, 1);
    ip->akeep = calloc(nl, 1);
    if (!ip->ckeep || !ip->tkeep || !ip->akeep || !ip->dval || !ip->J ||
        !ip->val || !ip->fdv || !ip->fdd || !ip->fde || !ip->g2 || !ip->dgdt ||
        !ip->wx || !ip->wg || !ip->wzl || !ip->wzu ||
        ko_design_ws_create(ip->p, &ip->ws) != KO_OK) {
        ip_destroy(ip);
        return KO_ERR_NOMEM;
    }
    *self = ip;
    return KO_OK;
}

static uint64_t ip_planned(void *self)
{
    return ((ipopt_prop *)self)->env->o->budget;
}

static const char *ip_name(void *self)
{
    (void)self;
    return "ipopt";
}

static void history_add(ipopt_prop *ip, double aim, int code, long ngrad)
{
    ko_sub_history_add(&ip->h, aim);
    ip->codes[CODE_SLOT(code)]++;
    ip->ngrad += ngrad;
}

/* Appends " %a" for each of n values to a growing string. */
static int put_vec(char **s, size_t *len, size_t *cap, const char *tag,
                   const double *v, int n)
{
    size_t need = *len + strlen(tag) + 8 + 28 * (size_t)n;
    if (need > *cap) {
        char *ns = realloc(*s, need * 2);
        if (!ns)
            return KO_ERR_NOMEM;
        *s = ns;
        *cap = need * 2;
    }
    *len += (size_t)sprintf(*s + *len, " %s %d", tag, n);
    for (int i = 0; i < n; i++)
        *len += (size_t)sprintf(*s + *len, " %a", v[i]);
    return KO_OK;
}

/* Appends " keep HEX" (4 rows a hex digit). */
static int put_keep(char **s, size_t *len, size_t *cap,
                    const unsigned char *keep, int n)
{
    size_t need = *len + 8 + (size_t)n / 4 + 2;
    if (need > *cap) {
        char *ns = realloc(*s, need * 2);
        if (!ns)
            return KO_ERR_NOMEM;
        *s = ns;
        *cap = need * 2;
    }
    *len += (size_t)sprintf(*s + *len, " keep ");
    for (int i = 0; i < n; i += 4) {
        int v = 0;
        for (int b = 0; b < 4 && i + b < n; b++)
            v |= (keep[i + b] ? 1 : 0) << b;
        (*s)[(*len)++] = "0123456789abcdef"[v];
    }
    (*s)[*len] = '\0';
    return KO_OK;
}

static int in_chain(const ipopt_prop *ip)
{
    return ip->d->nobj == 2 && !ip->o.chebyshev;
}

static int ip_next_batch(void *self, uint64_t done, ko_prop_batch *b, char *err,
                         size_t errlen)
{
    ipopt_prop *ip = self;
    const ko_design_def *d = ip->d;
    const ko_search_opts *so = ip->env->o;
    const int nv = d->nvars, n = nv + 1, nobj = d->nobj;
    uint64_t left = so->budget > done ? so->budget - done : 0;
    int remaining = ip->o.subproblems - ip->h.solved;
    if (nobj == 1 && remaining > 1)
        remaining = 1; /* one objective: its anchor is the whole plan */
    if (remaining <= 0 || left == 0)
        return KO_OK;
    ko_sub sub;
    uint64_t start;
    double aim;
    int chain = in_chain(ip) && ip->h.solved >= nobj;
    ip->rec = b;
    ip->cap = ko_sub_cap(left, remaining, 1, d->nvars);
    if (ip->h.solved < nobj) /* an anchor */
        ip->cap = ko_sub_anchor_cap(ip->cap, left, nobj - ip->h.solved);
    if (ip->o.maxeval > 0 && ip->cap > ip->o.maxeval)
        ip->cap = ip->o.maxeval;
    if (ip->cap < 1)
        ip->cap = 1;
    ip->capped = 0;
    ip->have_cx = 0;
    if (chain && !ip->chain_started) {
        /* fix the scaling and the bounds' range from the anchors */
        ko_sub tmp[1];
        ko_sub_plan(ip->env->archive, nobj, ip->nominal_min, &ip->h, 1,
                    ip->o.min_gap, tmp, &start, &aim);
        memcpy(ip->z, tmp[0].z, sizeof ip->z);
        memcpy(ip->r, tmp[0].r, sizeof ip->r);
        /* as many chain steps as the budget left pays for, spread over
         * the whole range (a small budget: fewer, wider steps) */
        uint64_t fit = left / ko_sub_min_evals(d->nvars);
        ip->chain_k = ip->o.subproblems - nobj;
        if ((uint64_t)ip->chain_k > fit)
            ip->chain_k = fit > 0 ? (int)fit : 1;
        ip->eps_top = 1.0; /* f1 of the f0-anchor end ... */
        ip->eps_bot = 0.0; /* ... and of the f1-anchor end, scaled */
        ip->chain_started = 1;
        ip->have_warm = 0;
        /* its rows: those either end of the front needs (its first and
         * last members, evaluated again for their values) */
        memset(ip->ckeep, 0, (size_t)ip->lay.n);
        size_t na = ko_archive_size(ip->env->archive);
        for (int end = 0; end < 2 && na > 0 && ip->o.window < 1.0; end++) {
            uint64_t id;
            double v[KO_MAX_DVARS], u[KO_MAX_DVARS];
            ko_archive_get(ip->env->archive, end ? na - 1 : 0, NULL, &id);
            if (ip->env->design_of(ip->env->core, id, v) != KO_OK)
                continue;
            ko_sub_unit(d, v, u);
            ip->have_cx = 0;
            if (!values_at(ip, u))
                break;
            ko_sub_screen(&tmp[0], &ip->lay, d, ip->p->nframes, ip->val,
                          ip->o.window, ip->o.pad, ip->akeep);
            for (int i = 0; i < ip->lay.n; i++)
                ip->ckeep[i] |= ip->akeep[i];
        }
        if (na == 0 || ip->o.window >= 1.0) /* no front to choose by */
            memset(ip->ckeep, 1, (size_t)ip->lay.n);
        ip->have_cx = 0;
    }
    double x[KO_MAX_DVARS + 1] = {0};
    int warm = 0;
    if (chain) {
        int k = ip->h.solved - nobj, K = ip->chain_k;
        if (k >= K)
            return KO_OK; /* the chain has reached the front's other end */
        ip->cap = ko_sub_cap(left, K - k, 1, d->nvars);
        if (ip->o.maxeval > 0 && ip->cap > ip->o.maxeval)
            ip->cap = ip->o.maxeval;
        memset(&sub, 0, sizeof sub);
        sub.kind = KO_SUB_EPSILON;
        sub.target = 0;
        memcpy(sub.z, ip->z, sizeof sub.z);
        memcpy(sub.r, ip->r, sizeof sub.r);
        sub.eps[1] =
            ip->eps_top - (ip->eps_top - ip->eps_bot) * (k + 1.0) / (K + 1.0);
        aim = ip->z[1] + sub.eps[1] * ip->r[1];
        if (ip->have_warm && ip->o.warm) {
            memcpy(x, ip->wx, (size_t)n * sizeof *x);
            warm = 1;
        } else {
            /* the best member within the bound (the f0-anchor end first) */
            start = KO_SUB_NOMINAL;
            size_t na = ko_archive_size(ip->env->archive);
            for (size_t q = 0; q < na && start == KO_SUB_NOMINAL; q++) {
                const double *f;
                uint64_t id;
                ko_archive_get(ip->env->archive, q, &f, &id);
                if (f[1] <= aim)
                    start = id;
            }
        }
    } else {
        int np = ko_sub_plan(ip->env->archive, nobj, ip->nominal_min, &ip->h, 1,
                             ip->o.min_gap, &sub, &start, &aim);
        if (np < 0) {
            snprintf(err, errlen,
                     "planning the next subproblem: out of memory");
            return KO_ERR_NOMEM;
        }
        if (np == 0)
            return KO_OK;
        /* no gap worth a subproblem */ /* no gap worth a subproblem */
    }
    if (!warm) {
        double v[KO_MAX_DVARS];
        if (start == KO_SUB_NOMINAL ||
            ip->env->design_of(ip->env->core, start, v) != KO_OK)
            ko_design_nominal(ip->p, v);
        ko_sub_unit(d, v, x);
    }
    ip->sub = sub;
    if (ip->o.window < 1.0) {
        if (chain) {
            ip->sub.keep = ip->ckeep;
        } else if (values_at(ip, x)) { /* the start chooses its rows */
            ko_sub_screen(&ip->sub, &ip->lay, d, ip->p->nframes, ip->val,
                          ip->o.window, ip->o.pad, ip->tkeep);
            ip->sub.keep = ip->tkeep;
        }
    }
    sub = ip->sub;
    const int m = ko_sub_rows(&sub, &ip->lay, nobj);
    long ngrad0 = ip->ngrad;
    double *mg = chain ? ip->wg : calloc((size_t)m, sizeof *mg);
    double *zl = chain ? ip->wzl : calloc((size_t)n, sizeof *zl);
    double *zu = chain ? ip->wzu : calloc((size_t)n, sizeof *zu);
    int code = Insufficient_Memory;
    if (mg && zl && zu)
        code = solve(ip, x, m, warm, mg, zl, zu);
    else
        ip->status = KO_ERR_NOMEM;
    long ng = ip->ngrad - ngrad0;
    ip->ngrad = ngrad0;
    if (ip->status != KO_OK) {
        snprintf(err, errlen, "ipopt subproblem %d: %s", ip->h.solved,
                 ko_status_str(ip->status));
        if (!chain) {
            free(mg);
            free(zl);
            free(zu);
        }
        return ip->status;
    }
    int stopped = so->stop && *so->stop;
    if (stopped) { /* dropped whole: resumed, it starts again */
        if (!chain) {
            free(mg);
            free(zl);
            free(zu);
        }
        b->n = 0;
        return KO_OK;
    }
    /* the marker: what this subproblem was, and the chain's state */
    size_t len = 0, cap = 512;
    char *mk = malloc(cap);
    int st = mk ? KO_OK : KO_ERR_NOMEM;
    if (st == KO_OK)
        len = (size_t)snprintf(mk, cap,
                               "# round %d kind %d aim %a code %d evals %zu "
                               "grads %ld",
                               ip->round, (int)sub.kind, aim, code, b->n, ng);
    if (st == KO_OK && chain) {
        ip->m = m;
        ip->have_warm = 1;
        memcpy(ip->wx, x, (size_t)n * sizeof *x);
        st = put_vec(&mk, &len, &cap, "z", ip->z, nobj);
        if (st == KO_OK)
            st = put_vec(&mk, &len, &cap, "r", ip->r, nobj);
        double kd = ip->chain_k;
        if (st == KO_OK)
            st = put_vec(&mk, &len, &cap, "K", &kd, 1);
        if (st == KO_OK)
            st = put_vec(&mk, &len, &cap, "x", ip->wx, n);
        if (st == KO_OK)
            st = put_vec(&mk, &len, &cap, "zl", ip->wzl, n);
        if (st == KO_OK)
            st = put_vec(&mk, &len, &cap, "zu", ip->wzu, n);
        if (st == KO_OK)
            st = put_vec(&mk, &len, &cap, "g", ip->wg, m);
        if (st == KO_OK && ip->o.window < 1.0)
            st = put_keep(&mk, &len, &cap, ip->ckeep, ip->lay.n);
    }
    char end[48];
    int elen = snprintf(end, sizeof end, "\n# round %d end\n", ip->round);
    if (st == KO_OK && len + (size_t)elen + 1 > cap) {
        char *nm = realloc(mk, len + (size_t)elen + 1);
        st = nm ? KO_OK : KO_ERR_NOMEM;
        if (nm) {
            mk = nm;
            cap = len + (size_t)elen + 1;
        }
    }
    if (!chain) {
        free(mg);
        free(zl);
        free(zu);
    }
    if (st != KO_OK) {
        free(mk);
        return st;
    }
    memcpy(mk + len, end, (size_t)elen + 1);
    b->marker = mk;
    b->evaluated = 1;
    history_add(ip, aim, code, ng);
    ip->round++;
    return KO_OK;
}

/* Reads " TAG N v1 ... vN" at *s into v (at most max values). */
static int get_vec(const char **s, const char *tag, double *v, int max)
{
    char tg[8];
    int n, used;
    if (sscanf(*s, " %7s %d%n", tg, &n, &used) != 2 || strcmp(tg, tag) ||
        n < 0 || n > max)
        return -1;
    *s += used;
    for (int i = 0; i < n; i++) {
        char *end;
        v[i] = strtod(*s, &end);
        if (end == *s)
            return -1;
        *s = end;
    }
    return n;
}

/* Reads back a marker line; *rows grows by the designs it claims.  The
 * chain's state is checked as far as it can be: finite, and as many
 * multipliers as its rows. */
static int ip_restore(void *self, const char *line, uint64_t *rows)
{
    ipopt_prop *ip = self;
    int round, kind, code, used = -1;
    size_t nev;
    long ng;
    char aimbuf[64];
    if (sscanf(line, "# round %d end%n", &round, &used) == 1 && used > 0 &&
        line[used] == '\0')
        return round == ip->round - 1 ? KO_OK : KO_ERR_INPUT;
    used = -1;
    if (sscanf(line,
               "# round %d kind %d aim %63s code %d evals %zu grads "
               "%ld%n",
               &round, &kind, aimbuf, &code, &nev, &ng, &used) != 6 ||
        used < 0 || round != ip->round || kind < 0 || kind > KO_SUB_CHEBYSHEV ||
        nev > (size_t)1 << 40 || ng < 0 || ng > (long)1 << 40)
        return KO_ERR_INPUT;
    const char *s = line + used;
    const int nobj = ip->d->nobj, n = ip->d->nvars + 1;
    if (*s) { /* the chain's state */
        int mmax = ip->lay.n, m;
        double kd = 0;
        if (get_vec(&s, "z", ip->z, nobj) != nobj ||
            get_vec(&s, "r", ip->r, nobj) != nobj ||
            get_vec(&s, "K", &kd, 1) != 1 ||
            !(kd >= 1 && kd <= KO_SUB_MAX_SOLVED) || kd != floor(kd) ||
            get_vec(&s, "x", ip->wx, n) != n ||
            get_vec(&s, "zl", ip->wzl, n) != n ||
            get_vec(&s, "zu", ip->wzu, n) != n ||
            (m = get_vec(&s, "g", ip->wg, mmax)) < 0)
            return KO_ERR_INPUT;
        memset(ip->ckeep, 1, (size_t)ip->lay.n);
        if (!strncmp(s, " keep ", 6)) {
            const char *hx = "0123456789abcdef";
            s += 6;
            for (int i = 0; i < ip->lay.n; i += 4, s++) {
                const char *q = *s ? strchr(hx, *s) : NULL;
                if (!q)
                    return KO_ERR_INPUT;
                for (int b = 0; b < 4 && i + b < ip->lay.n; b++)
                    ip->ckeep[i + b] = (unsigned char)(((q - hx) >> b) & 1);
            }
        } else if (ip->o.window < 1.0) {
            return KO_ERR_INPUT; /* a screened chain logs its rows */
        }
        if (*s)
            return KO_ERR_INPUT;
        for (int i = 0; i < nobj; i++)
            if (!isfinite(ip->z[i]) || !(ip->r[i] > 0.0) || !isfinite(ip->r[i]))
                return KO_ERR_INPUT;
        for (int i = 0; i < n; i++)
            if (!isfinite(ip->wx[i]) || !isfinite(ip->wzl[i]) ||
                !isfinite(ip->wzu[i]))
                return KO_ERR_INPUT;
        for (int i = 0; i < m; i++)
            if (!isfinite(ip->wg[i]))
                return KO_ERR_INPUT;
        ko_sub chk = {.kind = KO_SUB_EPSILON, .target = 0, .keep = ip->ckeep};
        if (m != ko_sub_rows(&chk, &ip->lay, nobj))
            return KO_ERR_INPUT;
        ip->m = m;
        ip->chain_k = (int)kd;
        ip->chain_started = 1;
        ip->eps_top = 1.0;
        ip->eps_bot = 0.0;
        ip->have_warm = 1;
    }
    history_add(ip, strtod(aimbuf, NULL), code, ng);
    ip->round++;
    *rows += nev;
    return KO_OK;
}

static void ip_write_json(void *self, FILE *f)
{
    ipopt_prop *ip = self;
    fprintf(f,
            "  \"subproblems_solved\": %d,\n  \"gradients\": %ld,\n"
            "  \"gradient_method\": \"%s\",\n"
            "  \"subproblem_exit_codes\": {",
            ip->h.solved, ip->ngrad,
            ip->o.exact ? "implicit function theorem"
                        : "forward differences, one parallel batch");
    int first = 1;
    for (int c = 0; c < 256; c++)
        if (ip->codes[c]) {
            fprintf(f, "%s\"%d\": %d", first ? "" : ", ", c - 200,
                    ip->codes[c]);
            first = 0;
        }
    fprintf(f, "},\n");
}

const ko_proposer_class ko_proposer_ipopt = {
    .family = "ipopt",
    .rounds = 1,
    .create = ip_create,
    .planned = ip_planned,
    .next_batch = ip_next_batch,
    .restore = ip_restore,
    .write_json = ip_write_json,
    .name = ip_name,
    .destroy = ip_destroy,
};
