/*
 * design.c - from a design vector to objectives and constraint margins:
 * the design's parameters, one warm-started flexion sweep, the
 * aggregates.  Nothing here is shared between threads but the const
 * problem; a workspace per thread holds everything that changes.
 */
#include "kneeopt/design.h"
#include "kneeopt/simulate.h"
#include "kneeopt/spline.h"
#include "kneeopt/status.h"
#include "geom/spline_impl.h"
#include "solve/fold.h"
#include "solve/frame_columns.h"
#include "solve/lu.h"

#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

static const char *const dreason_tokens[] = {
#define KO_DREASON_TOK_(name, tok, msg) tok,
    KO_DREASON_LIST(KO_DREASON_TOK_)
#undef KO_DREASON_TOK_
};
static const char *const dreason_messages[] = {
#define KO_DREASON_MSG_(name, tok, msg) msg,
    KO_DREASON_LIST(KO_DREASON_MSG_)
#undef KO_DREASON_MSG_
};

const char *ko_dreason_token(int r)
{
    return (r >= 0 && r < KO_DREASON_COUNT) ? dreason_tokens[r] : "unknown";
}

const char *ko_dreason_message(int r)
{
    return (r >= 0 && r < KO_DREASON_COUNT) ? dreason_messages[r]
                                            : "unknown reason";
}

static const char *const assembly_tokens[] = {
#define KO_ASSEMBLY_TOK_(name, tok) tok,
    KO_ASSEMBLY_LIST(KO_ASSEMBLY_TOK_)
#undef KO_ASSEMBLY_TOK_
};

const char *ko_assembly_token(int a)
{
    return (a >= 0 && a < KO_ASSEMBLY_COUNT) ? assembly_tokens[a] : "unknown";
}

struct ko_design_ws {
    ko_frame *sframes; /* the longest simulator trial's frames (rmse
                          objectives), or NULL */
    void *params;     /* the candidate's parameters */
    ko_frame *frames; /* nframes */
    ko_frame *rframes; /* under a load mode other than constant: the
                          frames as solved, at the constant load p->fq,
                          before ko_load_apply (the warm start and the
                          gradient's linearisation need them: a rig's
                          frame at Fq = 0 has no forces to scale) */
    size_t nframes;
    /* of the last evaluation, for ko_design_smooth_values */
    size_t nconverged;                 /* leading frames converged */
    int have_bounds;                   /* lb, ub set (the model was made) */
    double lb[KO_MAX_X], ub[KO_MAX_X]; /* its unknowns' bounds */
    int curv_gain;                     /* curvature sign changes gained */
    int overlap;                       /* 1: the surfaces overlap */
    /* gradient scratch, allocated at the first ko_design_gradient */
    void *hparams;     /* a design on the homotopy path (first assembly) */
    void *gparams;     /* a perturbed design's parameters */
    ko_frame *gframes; /* its linearised frames (nframes) */
    double *glu;       /* per frame: LU of J_x (nx*nx), 1/diag (nx),
                          residual at the solution (nx) */
    int *gpiv;         /* per frame: pivots (nx) */
};

int ko_design_ws_create(const ko_problem *p, ko_design_ws **out)
{
    ko_design_ws *w = calloc(1, sizeof *w);
    if (!w)
        return KO_ERR_NOMEM;
    w->params = malloc(p->cls->params_size);
    w->frames = malloc(p->nframes * sizeof *w->frames);
    w->nframes = p->nframes;
    if (p->load.mode != KO_LOAD_CONSTANT)
        w->rframes = malloc(p->nframes * sizeof *w->rframes);
    if (p->design && ko_design_uses_trials(p->design) && p->sim) {
        size_t most = 1;
        for (size_t i = 0; i < p->sim->ntrials; i++)
            if (p->sim->trials[i].n > most)
                most = p->sim->trials[i].n;
        if (!(w->sframes = malloc(most * sizeof *w->sframes))) {
            ko_design_ws_destroy(w);
            return KO_ERR_NOMEM;
        }
    }
    if (!w->params || !w->frames ||
        (p->load.mode != KO_LOAD_CONSTANT && !w->rframes)) {
        ko_design_ws_destroy(w);
        return KO_ERR_NOMEM;
    }
    *out = w;
    return KO_OK;
}

void ko_design_ws_destroy(ko_design_ws *ws)
{
    if (!ws)
        return;
    free(ws->params);
    free(ws->frames);
    free(ws->rframes);
    free(ws->sframes);
    free(ws->hparams);
    free(ws->gparams);
    free(ws->gframes);
    free(ws->glu);
    free(ws->gpiv);
    free(ws);
}

int ko_design_uses_trials(const ko_design_def *d)
{
    for (int i = 0; d && i < d->nobj; i++)
        if (d->obj[i].sim)
            return 1;
    return 0;
}

/* The design's model driven by every simulator trial (ko_sim_trial_run,
 * as `kneeopt simulate`): the mean RMSE of each compared quantity over
 * the trials in rmse.  A frame that fails in any trial makes the design
 * infeasible (its RMSE would leave out a frame others keep); *failed
 * then names it in msg.  Returns KO_OK or a fatal status. */
static int simulate_trials(const ko_problem *p, const ko_model *m,
                           ko_design_ws *ws, double *rmse, int *failed,
                           char *msg, size_t len)
{
    const ko_sim_def *s = p->sim;
    double sum[KO_SIM_NQ] = {0};
    *failed = 0;
    for (size_t i = 0; i < s->ntrials; i++) {
        ko_sim_trial_result r;
        int st = ko_sim_trial_run(m, &s->trials[i], p->x0, p->fq, p->weights,
                                  &p->solver, ws->sframes, &r);
        if (st != KO_OK)
            return st;
        if (r.nfailed && !*failed) {
            size_t k = 0;
            while (k < r.nframes && ws->sframes[k].converged)
                k++;
            snprintf(msg, len,
                     "trial %s: %zu of %zu frames failed, the first at theta "
                     "= %g deg: %s",
                     s->trials[i].name, r.nfailed, r.nframes,
                     ws->sframes[k < r.nframes ? k : 0].theta,
                     ko_reason_token(ws->sframes[k < r.nframes ? k : 0].reason));
            *failed = 1;
        }
        for (int q = 0; q < KO_SIM_NQ; q++)
            sum[q] += r.rmse[q];
    }
    for (int q = 0; q < KO_SIM_NQ; q++)
        rmse[q] = sum[q] / (double)s->ntrials;
    return KO_OK;
}

const ko_frame *ko_design_ws_frames(const ko_design_ws *ws)
{
    return ws->frames;
}

void ko_design_nominal(const ko_problem *p, double *v)
{
    for (int i = 0; i < p->design->nvars; i++)
        v[i] = p->design->vars[i].nominal;
}

double ko_design_min_value(const ko_design_def *d, int i, double v)
{
    return d->obj[i].maximize ? -v : v;
}

/* Sign changes of the signed curvature along a points-parameter's
 * spline, sampled 16 times per segment; |kappa| below 1e-9 of its
 * largest value counts as no sign (a straight stretch). */
static int curvature_changes(const double *pts, size_t n)
{
    ko_spline *s = NULL;
    if (n > KO_MAX_SPLINE_POINTS || ko_spline_create(pts, n, &s) != KO_OK)
        return -1; /* (a parameter's surface never has more points) */
    enum { PER = 16 };
    const size_t ns = (n - 1) * PER + 1;
    /* the curvatures once, then the largest and the sign changes above
     * 1e-9 of it (the two passes read the same values) */
    double kap[(KO_MAX_SPLINE_POINTS - 1) * PER + 1];
    double kmax = 0.0, prev = 0.0;
    int changes = 0;
    for (size_t k = 0; k < ns; k++) {
        double t = (double)k / PER, q[2];
        double d1[2] = {0.0, 0.0}, d2[2] = {0.0, 0.0}; /* t is in range */
        ko_spline_eval_inline(s, t, q, d1, d2);
        double sp = hypot(d1[0], d1[1]);
        kap[k] = (d1[0] * d2[1] - d1[1] * d2[0]) / (sp * sp * sp);
        /* fmax(kmax, |kap|) without the call: a NaN is skipped as fmax
         * skips it, and equal values are the same double (both >= 0) */
        const double a = fabs(kap[k]);
        kmax = a > kmax ? a : kmax;
    }
    for (size_t k = 0; k < ns; k++) {
        if (fabs(kap[k]) <= 1e-9 * kmax)
            continue;
        if (prev != 0.0 && (kap[k] > 0.0) != (prev > 0.0))
            changes++;
        prev = kap[k];
    }
    ko_spline_destroy(s);
    return changes;
}

/* The candidate's parameters: the base problem's, the scalar variables
 * set, the shape modes applied to their surfaces. */
static int apply_design(const ko_problem *p, const double *v, void *params,
                        double *fq, char *msg, size_t len)
{
    const ko_design_def *d = p->design;
    memcpy(params, p->params, p->cls->params_size);
    *fq = p->fq;
    for (int i = 0; i < d->nvars; i++) {
        const ko_design_var *dv = &d->vars[i];
        if (dv->kind == KO_DVAR_SCALAR) {
            int st = ko_problem_set_scalar(p, params, fq, dv->key, v[i]);
            if (st != KO_OK) {
                ko_problem_check_scalar(p, dv->key, v[i], msg, len);
                return st;
            }
        } else {
            const ko_shape_mode *m = &d->modes[dv->mode];
            double *pts = ko_param_real(m->surface, params);
            for (size_t k = 0; k < m->npts; k++) {
                pts[2 * m->idx[k]] += v[i] * m->weight[k] * m->normal[2 * k];
                pts[2 * m->idx[k] + 1] +=
                    v[i] * m->weight[k] * m->normal[2 * k + 1];
            }
        }
    }
    return KO_OK;
}

int ko_design_model(const ko_problem *p, const double *v, ko_model **out,
                    double *fq, char *err, size_t errlen)
{
    if (!p || !p->design || !v || !out || !fq)
        return KO_ERR_ARG;
    *out = NULL;
    void *params = malloc(p->cls->params_size);
    if (!params)
        return KO_ERR_NOMEM;
    int st = apply_design(p, v, params, fq, err, errlen);
    if (st == KO_OK)
        st = ko_model_create(p->cls, params, out, err, errlen);
    free(params);
    return st;
}

static double aggregate(const ko_objective *o, const ko_frame *fr, size_t n,
                        double fq)
{
    double acc = o->agg == KO_AGG_MAX   ? -HUGE_VAL
                 : o->agg == KO_AGG_MIN ? HUGE_VAL
                                        : 0.0;
    if (o->agg == KO_AGG_AT) {
        acc = ko_frames_value(&fr[o->frame], o->column);
    } else {
        for (size_t k = 0; k < n; k++) {
            double x = ko_frames_value(&fr[k], o->column);
            if (o->agg == KO_AGG_MEAN)
                acc += x;
            else if (o->agg == KO_AGG_MAX)
                acc = x > acc ? x : acc;
            else
                acc = x < acc ? x : acc;
        }
        if (o->agg == KO_AGG_MEAN)
            acc /= (double)n;
    }
    return o->per_fq ? acc / fq : acc;
}

/* Marks a design infeasible; the first reason found is the one kept. */
static void set_infeasible(ko_design_eval *e, int reason, const char *detail)
{
    e->feasible = 0;
    if (e->reason == KO_DREASON_OK) {
        e->reason = reason;
        snprintf(e->detail, sizeof e->detail, "%s", detail);
    }
}

/* The first assemblies below solve, as the sweep does, at the model's
 * reference load (ko_model_class.fq_ref) with forces in proportion, so
 * that their verdicts do not depend on the load either: the load solved
 * at, and the forces of x scaled by `by`. */
static double solve_load(const ko_problem *p, double fq)
{
    return p->cls->fq_ref > 0.0 ? p->cls->fq_ref : fq;
}

static void scale_forces(const ko_model_class *cls, double *x, double by)
{
    for (int i = 0; by != 1.0 && i < cls->nx; i++)
        if (ko_unit_is_force(cls->x_units[i]))
            x[i] *= by;
}

/*
 * First assembly by homotopy from the nominal design, whose first frame
 * (x0_warm) is known: the design moves along the straight line
 * v(s) = v0 + s (v - v0), s from 0 to 1, and Newton follows the root of
 * the first frame from each design on the line to the next, from a secant
 * predictor.  It finds the root that is connected to the nominal one,
 * where a start from the nominal root itself (a far guess for a design
 * far from nominal) lets the Levenberg-Marquardt iteration stall in a
 * local minimum of the residual: a strongly bulged trochlea does that.
 * Steps start at 1/8, halve on failure (down to 1/256) and double after
 * a success (up to 1/4), with at most HOMOTOPY_SOLVES Newton solves.  The
 * path depends only on v and the problem: never on the thread or on the
 * designs evaluated before.  Returns 1 with x the root for v, 0 when the
 * path could not be followed, or < 0 (no memory, a fatal model error).
 *
 * A step that would end beyond s = 1 ends at 1: when such a step fails
 * and its half still reaches 1, the next solve would be that same solve
 * again (the same design v, the same predictor from the same two roots)
 * and fail the same way, so it counts as a solve and a failure without
 * being run (about 1 in 40 of the solves of kneeopt_bench_designs).
 */
enum { HOMOTOPY_SOLVES = 48, OVERLAP_STRIDE = 30 };

static int assemble_homotopy(const ko_problem *p, const double *v,
                             ko_design_ws *ws, const ko_solver_opts *so,
                             double *x)
{
    const ko_design_def *d = p->design;
    const int nx = p->cls->nx;
    double v0[KO_MAX_DVARS], vs[KO_MAX_DVARS];
    double xa[KO_MAX_X], xb[KO_MAX_X], xt[KO_MAX_X];
    double sa = -1.0, sb = 0.0, ds = 0.125;
    char err[256];

    if (!ws->hparams && !(ws->hparams = malloc(p->cls->params_size)))
        return KO_ERR_NOMEM;
    ko_design_nominal(p, v0);
    memcpy(xb, d->x0_warm, (size_t)nx * sizeof *xb);
    scale_forces(p->cls, xb, solve_load(p, p->fq) / p->fq);
    double fq_end = p->fq;
    double failed_s = -1.0; /* the s of a failure since the last success */
    for (int solves = 0; solves < HOMOTOPY_SOLVES && sb < 1.0; solves++) {
        double s = sb + ds >= 1.0 ? 1.0 : sb + ds, fq;
        for (int i = 0; i < d->nvars; i++)
            vs[i] = s == 1.0 ? v[i] : v0[i] + s * (v[i] - v0[i]);
        int ok = 0;
        ko_model *m = NULL;
        if (s == failed_s) {
            /* the solve that just failed, again (see above) */
        } else if (apply_design(p, vs, ws->hparams, &fq, err, sizeof err) ==
                   KO_OK) {
            int st = ko_model_create(p->cls, ws->hparams, &m, err, sizeof err);
            if (st == KO_ERR_NOMEM)
                return st;
            if (st == KO_OK) {
                double lb[KO_MAX_X], ub[KO_MAX_X];
                ko_solve_info info;
                m->cls->bounds(m->self, lb, ub);
                for (int i = 0; i < nx; i++) {
                    double t = xb[i];
                    if (sa >= 0.0)
                        t += (s - sb) / (sb - sa) * (xb[i] - xa[i]);
                    xt[i] = t < lb[i] ? lb[i] : t > ub[i] ? ub[i] : t;
                }
                st = ko_newton_solve(m, p->theta[0], solve_load(p, fq),
                                     p->weights, lb, ub, xt, so, &info);
                fq_end = fq;
                ko_model_destroy(m);
                if (st < 0)
                    return st;
                ok = info.converged;
            }
        }
        if (ok) {
            sa = sb;
            memcpy(xa, xb, sizeof xa);
            sb = s;
            memcpy(xb, xt, sizeof xb);
            ds = fmin(2.0 * ds, 0.25);
            failed_s = -1.0;
        } else {
            failed_s = s;
            if ((ds *= 0.5) < 1.0 / 256.0)
                return 0;
        }
    }
    if (sb < 1.0)
        return 0;
    memcpy(x, xb, (size_t)nx * sizeof *x);
    scale_forces(p->cls, x, fq_end / solve_load(p, fq_end)); /* newtons */
    return 1;
}

/*
 * First assembly by a small deterministic multistart: Levenberg-Marquardt
 * from MULTISTARTS guesses that spread the contact unknowns (those bounded
 * by the ends of a surface) over the inner 80 % of their ranges on a
 * Kronecker lattice, the other unknowns from the nominal design's first
 * frame, then Newton to polish.  The first start that converges wins.
 * Same returns as assemble_homotopy.
 */
enum { MULTISTARTS = 4, MULTISTART_LM = 50 };

static int assemble_multistart(const ko_problem *p, const ko_model *m,
                               double fq, const ko_solver_opts *so, double *x)
{
    const int nx = p->cls->nx;
    double lb[KO_MAX_X], ub[KO_MAX_X], xt[KO_MAX_X];
    ko_solver_opts lo = *so;

    lo.assembly_iter = MULTISTART_LM;
    m->cls->bounds(m->self, lb, ub);
    for (int j = 0; j < MULTISTARTS; j++) {
        ko_solve_info info;
        double base[KO_MAX_X];
        memcpy(base, p->design->x0_warm, sizeof base);
        scale_forces(p->cls, base, solve_load(p, p->fq) / p->fq);
        if (ko_lattice_guess(m, j, base, lb, ub, xt))
            return 0; /* nothing to spread */
        const double fs = solve_load(p, fq);
        int st = ko_lm_solve(m, p->theta[0], fs, p->weights, lb, ub, xt, &lo,
                             &info);
        if (st < 0)
            return st;
        st = ko_newton_solve(m, p->theta[0], fs, p->weights, lb, ub, xt, so,
                             &info);
        if (st < 0)
            return st;
        if (info.converged) {
            memcpy(x, xt, (size_t)nx * sizeof *x);
            scale_forces(p->cls, x, fq / fs); /* newtons */
            return 1;
        }
    }
    return 0;
}

static int evaluate(const ko_problem *p, const double *v, ko_design_ws *ws,
                    const double *x0, ko_design_eval *e)
{
    const ko_design_def *d = p->design;
    ko_model *m = NULL;
    char err[256], msg[sizeof e->detail];
    double fq, lb[KO_MAX_X], ub[KO_MAX_X];

    memset(e, 0, sizeof *e);
    for (int i = 0; i < KO_MAX_OBJ; i++)
        e->obj[i] = NAN;
    for (int i = 0; i < KO_MAX_CONS; i++)
        e->cons[i] = NAN;
    e->feasible = 1;
    e->reason = KO_DREASON_OK;
    ws->nconverged = 0;
    ws->have_bounds = 0;
    ws->curv_gain = 0;
    ws->overlap = 0;

    if (apply_design(p, v, ws->params, &fq, err, sizeof err) != KO_OK) {
        set_infeasible(e, KO_DREASON_GEOMETRY, err);
        return KO_OK;
    }
    int st = ko_model_create(p->cls, ws->params, &m, err, sizeof err);
    if (st == KO_ERR_NOMEM)
        return st;
    if (st != KO_OK) {
        set_infeasible(e, KO_DREASON_GEOMETRY, err);
        return KO_OK;
    }
    m->cls->bounds(m->self, lb, ub);
    memcpy(ws->lb, lb, sizeof lb);
    memcpy(ws->ub, ub, sizeof ub);
    ws->have_bounds = 1;
    ko_sweep_stats stats;
    ko_solver_opts so = p->solver;
    so.stop_on_failure = 1; /* one failed frame decides: infeasible */
    so.allow_jumps = d->allow_jumps;
    /* A candidate's first frame starts from the nominal design's solution,
     * close by: when 200 LM iterations do not assemble it from there, the
     * full budget has not either on this implant (4096 Sobol designs, the
     * same feasible set), and it cost an eighth of a search. */
    if (so.assembly_iter > 200)
        so.assembly_iter = 200;
    st = ko_sweep_run(m, p->theta, NULL, fq, p->nframes, x0, p->weights, &so,
                      ws->frames, &stats);
    e->assembly = x0 == p->x0 ? KO_ASSEMBLY_GUESS : KO_ASSEMBLY_WARM;
    if (st == KO_OK && stats.first_failed == 0 && x0 != p->x0 &&
        !ko_model_is_bound_reason(p->cls, ws->frames[0].reason)) {
        /* the warm start did not assemble this design: the problem's own
         * initial guess, with its robust first assembly, may (unless the
         * contact ran off a surface, which no initial guess changes) */
        st = ko_sweep_run(m, p->theta, NULL, fq, p->nframes, p->x0, p->weights,
                          &so, ws->frames, &stats);
        e->assembly = KO_ASSEMBLY_GUESS;
    }
    if (st == KO_OK && stats.first_failed == 0 && d->prepared) {
        /* neither start assembled it: follow the root from the nominal
         * design (a bound reason included: the contact may run off a
         * surface only at the far guess) */
        double xh[KO_MAX_X];
        st = assemble_homotopy(p, v, ws, &so, xh);
        if (st == 1) {
            st = ko_sweep_run(m, p->theta, NULL, fq, p->nframes, xh,
                              p->weights, &so, ws->frames, &stats);
            e->assembly = KO_ASSEMBLY_HOMOTOPY;
        } else if (st == 0) {
            st = KO_OK;
        }
    }
    if (st == KO_OK && stats.first_failed == 0 && d->prepared) {
        double xm[KO_MAX_X];
        st = assemble_multistart(p, m, fq, &so, xm);
        if (st == 1) {
            st = ko_sweep_run(m, p->theta, NULL, fq, p->nframes, xm,
                              p->weights, &so, ws->frames, &stats);
            e->assembly = KO_ASSEMBLY_MULTISTART;
        } else if (st == 0) {
            st = KO_OK;
        }
    }
    if (st == KO_OK && stats.first_failed == 0)
        e->assembly = KO_ASSEMBLY_NONE;
    /* the surfaces' overlap, over a sweep that converged throughout: at
     * every OVERLAP_STRIDE-th frame and the last (it varies slowly with
     * the angle; the check costs about as much as 10 frames' solves) */
    double pen = 0.0, pen_theta = NAN;
    if (st == KO_OK && d->overlap_check && m->cls->penetration &&
        stats.nconverged == stats.nframes) {
        for (size_t k = 0; k < p->nframes; k++) {
            const ko_frame *f = &ws->frames[k];
            if (k % OVERLAP_STRIDE && k + 1 < p->nframes)
                continue;
            ko_frame_ctx ctx;
            if (ko_model_frame(m, f->theta, f->fq, &ctx) != 0)
                continue;
            double pk = m->cls->penetration(m->self, &ctx, f->x);
            if (pk > pen) {
                pen = pk;
                pen_theta = f->theta;
            }
        }
    }
    /* the simulator trials, for rmse objectives */
    double rmse[KO_SIM_NQ] = {NAN, NAN, NAN};
    int sim_failed = 0;
    char sim_msg[sizeof e->detail] = "";
    if (st == KO_OK && ko_design_uses_trials(d) &&
        stats.nconverged == stats.nframes)
        st = simulate_trials(p, m, ws, rmse, &sim_failed, sim_msg,
                             sizeof sim_msg);
    ko_model_destroy(m);
    if (st != KO_OK)
        return st;
    if (ws->rframes) {
        /* the load mode's force at each frame: the solved frames scaled
         * (kneeopt/load.h); a frame the rig cannot balance fails here */
        memcpy(ws->rframes, ws->frames, p->nframes * sizeof *ws->frames);
        st = ko_load_apply(&p->load, p->cls, ws->frames, p->nframes,
                           so.stop_on_failure, &stats);
        if (st != KO_OK)
            return st;
    }
    if (sim_failed)
        set_infeasible(e, KO_DREASON_FRAMES, sim_msg);
    e->nconverged = stats.nconverged;
    ws->nconverged = stats.first_failed; /* the leading converged run */

    int c = 0;
    /* frames that were tried and failed (a sweep stops at its first
     * failure: the frames after it were not reached, not failed) */
    size_t nfailed = 0;
    for (size_t k = 0; k < stats.nframes; k++)
        nfailed += !ws->frames[k].converged &&
                   ws->frames[k].reason != KO_REASON_NOT_REACHED;
    e->nfailed = nfailed;
    e->cons[c++] = nfailed ? -(double)nfailed : 0.0; /* not -0 */
    /* The margins hold over the whole range or are not known: over the
     * frames before a failure they would promise what the rest may break,
     * so a stopped sweep leaves them empty (NaN). */
    const int whole = stats.nconverged == stats.nframes;
    if (stats.nconverged < stats.nframes &&
        ws->frames[stats.first_failed].reason == KO_REASON_FOLD &&
        d->allow_jumps) {
        const ko_frame *f = &ws->frames[stats.first_failed];
        snprintf(msg, sizeof msg,
                 "the equilibrium branch folds at theta = %.6g deg and no "
                 "other branch was found at %g deg to jump to (the sweep "
                 "stops there; %zu of %zu frames converged)",
                 f->fold_theta, f->theta, stats.nconverged, stats.nframes);
        set_infeasible(e, KO_DREASON_FRAMES, msg);
    } else if (stats.nconverged < stats.nframes &&
               ws->frames[stats.first_failed].reason == KO_REASON_FOLD) {
        const ko_frame *f = &ws->frames[stats.first_failed];
        snprintf(msg, sizeof msg,
                 "the equilibrium branch folds at theta = %.6g deg, before "
                 "the frame at %g deg: the patella would jump to another "
                 "branch (the sweep stops there; %zu of %zu frames "
                 "converged)",
                 f->fold_theta, f->theta, stats.nconverged, stats.nframes);
        set_infeasible(e, KO_DREASON_BRANCH_JUMP, msg);
    } else if (stats.nconverged < stats.nframes) {
        const ko_frame *f = &ws->frames[stats.first_failed];
        snprintf(msg, sizeof msg,
                 "frame at theta = %g deg failed: %s (the "
                 "sweep stops there; %zu of %zu frames converged)",
                 f->theta, ko_reason_token(f->reason), stats.nconverged,
                 stats.nframes);
        set_infeasible(e, KO_DREASON_FRAMES, msg);
    }
    /* contact margins: how close each contact parameter comes to the ends
     * of its surface over the converged frames, less the required margin */
    const int *br = p->cls->bound_reason;
    for (int i = 0; br && i < p->cls->nx; i++) {
        if (br[i] == KO_REASON_OK)
            continue;
        double mmin = HUGE_VAL;
        for (size_t k = 0; whole && k < p->nframes; k++) {
            if (!ws->frames[k].converged)
                continue;
            double x = ws->frames[k].x[i];
            mmin = fmin(mmin, fmin(x - lb[i], ub[i] - x));
        }
        double margin =
            mmin == HUGE_VAL ? (double)NAN : mmin - d->contact_margin;
        e->cons[c++] = margin;
        if (margin < 0.0) {
            snprintf(msg, sizeof msg,
                     "%s comes within %.3g of the end of "
                     "its surface (required margin %g): %s",
                     p->cls->x_names[i], mmin, d->contact_margin,
                     ko_reason_token(br[i]));
            set_infeasible(e, KO_DREASON_CONTACT, msg);
        }
    }
    if (d->alpha_limits) {
        double mmin = HUGE_VAL;
        for (size_t k = 0; whole && k < p->nframes; k++) {
            if (!ws->frames[k].converged)
                continue;
            double a = ko_frames_value(&ws->frames[k], d->alpha_column);
            mmin = fmin(mmin, fmin(a - d->alpha_min, d->alpha_max - a));
        }
        e->cons[c++] = mmin == HUGE_VAL ? (double)NAN : mmin;
        if (mmin < 0.0) {
            snprintf(msg, sizeof msg,
                     "the patellar angle leaves [%g, %g] "
                     "deg by %.3g",
                     d->alpha_min, d->alpha_max, -mmin);
            set_infeasible(e, KO_DREASON_ALPHA, msg);
        }
    }
    if (d->curvature_check && d->nmodes > 0) {
        double worst = HUGE_VAL;
        const char *which = "";
        for (int mi = 0; mi < d->nmodes; mi++) {
            const ko_param_desc *sd = d->modes[mi].surface;
            int seen = 0; /* several modes may shape one surface */
            for (int mj = 0; mj < mi; mj++)
                seen |= d->modes[mj].surface == sd;
            if (seen)
                continue;
            int ch = curvature_changes(ko_param_real(sd, ws->params),
                                       *ko_param_count(sd, ws->params));
            double mg = (double)(d->nominal_changes[mi] - ch);
            if (mg < worst) {
                worst = mg;
                which = sd->path;
            }
        }
        e->cons[c++] = worst;
        ws->curv_gain = worst < 0.0 ? (int)-worst : 0;
        if (worst < 0.0) {
            snprintf(msg, sizeof msg,
                     "%s gains %g curvature sign change(s) "
                     "that the nominal surface does not have",
                     which, -worst);
            set_infeasible(e, KO_DREASON_CURVATURE, msg);
        }
    }
    ws->overlap = 0;
    if (d->overlap_check && p->cls->penetration) {
        double mg = stats.nconverged == stats.nframes ? d->overlap_tol - pen
                                                      : (double)NAN;
        e->cons[c++] = mg;
        if (mg < 0.0) {
            ws->overlap = 1;
            snprintf(msg, sizeof msg,
                     "the patellar surface passes %.3g cm into the femoral "
                     "one at theta = %g deg (allowed: %g cm)",
                     pen, pen_theta, d->overlap_tol);
            set_infeasible(e, KO_DREASON_OVERLAP, msg);
        }
    }
    if (e->feasible && stats.folds > 0)
        snprintf(e->detail, sizeof e->detail,
                 "the equilibrium branch folds at theta = %.6g deg and the "
                 "patella jumps to another branch (%d fold%s; allowed by "
                 "design.constraints.branch_jump)",
                 stats.first_fold, stats.folds, stats.folds > 1 ? "s" : "");
    /* objectives: only when every frame converged (an aggregate over part
     * of the range would not be comparable) */
    if (e->nconverged == p->nframes)
        for (int i = 0; i < d->nobj; i++) {
            e->obj[i] =
                !d->obj[i].sim ? aggregate(&d->obj[i], ws->frames, p->nframes,
                                           fq)
                : d->obj[i].sim <= KO_SIM_NQ
                    ? rmse[d->obj[i].sim - 1]
                    : rmse[0] / KO_RMSE_SCALE_FR +
                          rmse[1] / KO_RMSE_SCALE_ALPHA +
                          rmse[2] / KO_RMSE_SCALE_MAPL;
            if (!isfinite(e->obj[i])) {
                snprintf(msg, sizeof msg, "%s is not finite", d->obj[i].name);
                set_infeasible(e, KO_DREASON_NONFINITE, msg);
            }
        }
    return KO_OK;
}

int ko_design_evaluate(const ko_problem *p, const double *v, ko_design_ws *ws,
                       ko_design_eval *out)
{
    if (!p || !p->design || !p->design->prepared || !v || !ws || !out)
        return KO_ERR_ARG;
    return evaluate(p, v, ws, p->design->x0_warm, out);
}

int ko_design_prepare(ko_problem *p, ko_design_eval *nominal, char *err,
                      size_t errlen)
{
    ko_design_def *d = p->design;
    ko_design_ws *ws = NULL;
    ko_design_eval e;
    double v[KO_MAX_DVARS];
    int st;

    if (!d)
        return KO_ERR_ARG;
    for (int mi = 0; mi < d->nmodes; mi++) {
        const ko_param_desc *sd = d->modes[mi].surface;
        d->nominal_changes[mi] = curvature_changes(
            ko_param_real(sd, p->params), *ko_param_count(sd, p->params));
    }
    if ((st = ko_design_ws_create(p, &ws)) != KO_OK)
        return st;
    ko_design_nominal(p, v);
    st = evaluate(p, v, ws, p->x0, &e);
    /* the first frame as solved (before a load mode scales it) */
    const ko_frame *f0 = ws->rframes ? ws->rframes : ws->frames;
    if (st == KO_OK && !f0[0].converged) {
        snprintf(err, errlen,
                 "%s: the nominal design does not assemble at "
                 "theta = %g deg (%s); check solver.initial_guess",
                 p->path, p->theta[0], ko_reason_token(f0[0].reason));
        st = KO_ERR_INPUT;
    }
    if (st == KO_OK) {
        memcpy(d->x0_warm, f0[0].x, sizeof d->x0_warm);
        d->prepared = 1;
        if (nominal)
            *nominal = e;
    }
    ko_design_ws_destroy(ws);
    return st;
}

void ko_design_ref_min(const ko_problem *p, const ko_design_eval *nominal,
                       double *ref)
{
    const ko_design_def *d = p->design;
    for (int i = 0; i < d->nobj; i++) {
        if (d->has_ref) {
            ref[i] = ko_design_min_value(d, i, d->ref[i]);
        } else {
            /* 10 % worse than the nominal design, in minimisation space */
            double f = ko_design_min_value(d, i, nominal->obj[i]);
            ref[i] = f + 0.1 * fabs(f);
        }
    }
}

/* ------------------------------------------------------------ smooth */

/* 1 when objective o is the largest of per-frame values in minimisation
 * space (a minimised max, a maximised min). */
static int worst_case(const ko_objective *o)
{
    return (o->agg == KO_AGG_MAX && !o->maximize) ||
           (o->agg == KO_AGG_MIN && o->maximize);
}

static int contact_unknowns(const ko_problem *p)
{
    int n = 0;
    for (int i = 0; p->cls->bound_reason && i < p->cls->nx; i++)
        n += p->cls->bound_reason[i] != KO_REASON_OK;
    return n;
}

int ko_design_smooth_layout(const ko_problem *p, ko_smooth_layout *lay)
{
    const ko_design_def *d = p->design;
    int k = 0, nf = (int)p->nframes;
    for (int i = 0; i < d->nobj; i++) {
        lay->obj_off[i] = k;
        lay->obj_n[i] = worst_case(&d->obj[i]) ? nf : 1;
        k += lay->obj_n[i];
    }
    lay->cons_off = k;
    lay->cons_n = 1 + 2 * contact_unknowns(p) * nf +
                  (d->alpha_limits ? 2 * nf : 0) +
                  (d->curvature_check && d->nmodes > 0);
    lay->n = k + lay->cons_n;
    return lay->n;
}

/* The smooth vector of frames fr (nc leading converged) with objective
 * aggregates obj (the ws holds the bounds and curvature verdict). */
static void smooth_from(const ko_problem *p, const ko_design_ws *ws,
                        const ko_frame *fr, size_t nc, const double *obj,
                        double *val);

void ko_design_smooth_values(const ko_problem *p, const ko_design_ws *ws,
                             const ko_design_eval *e, double *val)
{
    smooth_from(p, ws, ws->frames, ws->nconverged, e->obj, val);
}

static void smooth_from(const ko_problem *p, const ko_design_ws *ws,
                        const ko_frame *fr, size_t nc, const double *obj,
                        double *val)
{
    const ko_design_def *d = p->design;
    const size_t nf = p->nframes;
    const int *br = p->cls->bound_reason;
    ko_smooth_layout lay;
    ko_design_smooth_layout(p, &lay);
    /* frame k's values, or the last converged frame's past a failure */
#define FRAME(k) (&fr[(k) < nc ? (k) : nc - 1])
    for (int i = 0; i < d->nobj; i++) {
        const ko_objective *o = &d->obj[i];
        double *v = val + lay.obj_off[i];
        if (lay.obj_n[i] == 1) {
            double f = obj[i];
            v[0] = isfinite(f) ? ko_design_min_value(d, i, f) : 0.0;
            continue;
        }
        for (size_t k = 0; k < nf; k++) {
            double x = nc ? ko_frames_value(FRAME(k), o->column) : 0.0;
            if (o->per_fq && nc)
                x /= FRAME(k)->fq;
            v[k] = nc && isfinite(x) ? ko_design_min_value(d, i, x) : 0.0;
        }
    }
    double *g = val + lay.cons_off;
    int c = 0;
    /* a failed design violates by at least 1: no other row's margin
     * (copied from the last converged frame) can make it look good; a
     * sound one holds with room (-1), since a row at exactly 0 with no
     * gradient pins the conservative methods (MMA, CCSA) in place */
    g[c++] = nc < nf      ? 1.0 + (double)(nf - nc) / (double)nf
             : ws->overlap ? 1.0 /* overlapping surfaces: no design */
                           : -1.0;
    for (int i = 0; br && i < p->cls->nx; i++) {
        if (br[i] == KO_REASON_OK)
            continue;
        for (size_t k = 0; k < nf; k++) {
            double x = nc ? FRAME(k)->x[i] : 0.0;
            int ok = nc && ws->have_bounds;
            g[c++] = ok ? ws->lb[i] + d->contact_margin - x : 0.0;
            g[c++] = ok ? x - ws->ub[i] + d->contact_margin : 0.0;
        }
    }
    if (d->alpha_limits)
        for (size_t k = 0; k < nf; k++) {
            double a = nc ? ko_frames_value(FRAME(k), d->alpha_column) : 0.0;
            g[c++] = nc ? d->alpha_min - a : 0.0;
            g[c++] = nc ? a - d->alpha_max : 0.0;
        }
    if (d->curvature_check && d->nmodes > 0)
        g[c++] = (double)ws->curv_gain - 0.5;
#undef FRAME
    for (int j = 0; j < lay.n; j++)
        if (!isfinite(val[j]))
            val[j] = 0.0; /* never NaN; the failed share says why */
}

/* ------------------------------------------------------------ gradient */

/*
 * Implicit function theorem, frame by frame.  A converged frame k
 * satisfies R(x_k, p) = 0, so dx_k/dp_j = -J_x^-1 dR/dp_j, with J_x the
 * model's analytic Jacobian at x_k.  dR/dp_j is taken as the difference
 * of the model's closed-form residual at the same x_k for the design with
 * v_j moved by h (its own parameters and geometry: shape modes go
 * through the spline construction), so no solver tolerance enters.  The
 * frame values of that design then follow at the linearised state
 * x_k + h dx_k/dp_j from the model's own outputs, and the difference of
 * the smooth vectors over h is the derivative: first order in h with
 * h = 1e-7 (1 + |v_j|), so about 1e-7 relative.
 */
int ko_design_gradient(const ko_problem *p, ko_design_ws *ws, const double *v,
                       const ko_design_eval *e, const double *val, double *dval)
{
    const ko_design_def *d = p->design;
    const ko_model_class *cls = p->cls;
    const int nx = cls->nx, nv = d->nvars;
    const size_t nf = p->nframes;
    ko_smooth_layout lay;
    if (ko_design_uses_trials(d))
        return KO_ERR_ARG; /* RMSEs over trials: no exact derivative here */
    const int n = ko_design_smooth_layout(p, &lay);
    memset(dval, 0, (size_t)nv * (size_t)n * sizeof *dval);
    if (e->nconverged != nf || ws->nconverged != nf || !ws->have_bounds)
        return 1; /* no gradient of a failed design */
    if (!ws->gframes) {
        ws->gparams = malloc(cls->params_size);
        ws->gframes = malloc(nf * sizeof *ws->gframes);
        ws->glu = malloc(nf * (size_t)(nx * nx + 2 * nx) * sizeof *ws->glu);
        ws->gpiv = malloc(nf * (size_t)nx * sizeof *ws->gpiv);
        if (!ws->gparams || !ws->gframes || !ws->glu || !ws->gpiv) {
            /* all or none: a later call tests gframes alone */
            free(ws->gparams), free(ws->gframes), free(ws->glu);
            free(ws->gpiv);
            ws->gparams = NULL, ws->gframes = NULL, ws->glu = NULL;
            ws->gpiv = NULL;
            return KO_ERR_NOMEM;
        }
    }
    char err[256];
    ko_model *m0 = NULL;
    int st = ko_model_create(cls, ws->params, &m0, err, sizeof err);
    if (st != KO_OK)
        return st == KO_ERR_NOMEM ? st : 1;
    /* linearised at the frames as solved; a load mode scales the
     * linearised frames after, so that dFq/dv = -M dma_eff/dv / ma_eff^2
     * under the rig follows from ma_eff's derivative */
    const ko_frame *rf = ws->rframes ? ws->rframes : ws->frames;
    const size_t per = (size_t)(nx * nx + 2 * nx);
    for (size_t k = 0; k < nf && st == KO_OK; k++) {
        ko_frame_ctx ctx;
        double *LU = ws->glu + k * per, *dinv = LU + nx * nx, *r0 = dinv + nx;
        double amax = 0.0;
        if (ko_model_frame(m0, p->theta[k], rf[k].fq, &ctx) != 0 ||
            cls->residual(m0->self, &ctx, rf[k].x, r0, LU) != 0) {
            st = 1;
            break;
        }
        for (int i = 0; i < nx * nx; i++)
            amax = fmax(amax, fabs(LU[i]));
        if (lu_factor(nx, LU, ws->gpiv + k * (size_t)nx, dinv, amax) != 0)
            st = 1; /* singular at a solution: a fold, no derivative */
    }
    ko_model_destroy(m0);
    double *valj = malloc((size_t)n * sizeof *valj);
    if (!valj)
        st = KO_ERR_NOMEM;
    for (int j = 0; j < nv && st == KO_OK; j++) {
        double vj[KO_MAX_DVARS], fqj, h = 1e-7 * (1.0 + fabs(v[j]));
        ko_model *mj = NULL;
        memcpy(vj, v, (size_t)nv * sizeof *v);
        for (int side = 0; side < 2 && !mj; side++) {
            if (side)
                h = -h; /* the geometry is undefined beyond: the other side */
            vj[j] = v[j] + h;
            if (apply_design(p, vj, ws->gparams, &fqj, err, sizeof err) ==
                KO_OK) {
                int cs =
                    ko_model_create(cls, ws->gparams, &mj, err, sizeof err);
                if (cs == KO_ERR_NOMEM)
                    st = cs;
            }
        }
        if (!mj) {
            if (st == KO_OK)
                st = 1;
            break;
        }
        for (size_t k = 0; k < nf && st == KO_OK; k++) {
            ko_frame_ctx ctx;
            const double *LU = ws->glu + k * per, *dinv = LU + nx * nx,
                         *r0 = dinv + nx;
            ko_frame *g = &ws->gframes[k];
            double rj[KO_MAX_X];
            *g = rf[k];
            g->fq = fqj;
            if (ko_model_frame(mj, p->theta[k], fqj, &ctx) != 0 ||
                cls->residual(mj->self, &ctx, rf[k].x, rj, NULL) != 0) {
                st = 1;
                break;
            }
            double dx[KO_MAX_X];
            for (int i = 0; i < nx; i++)
                dx[i] = -(rj[i] - r0[i]);
            lu_apply(nx, LU, ws->gpiv + k * (size_t)nx, dinv, dx);
            for (int i = 0; i < nx; i++)
                g->x[i] += dx[i];
            if (cls->outputs(mj->self, &ctx, g->x, g->out) != 0)
                st = 1;
        }
        ko_model_destroy(mj);
        if (st == KO_OK && ws->rframes) {
            ko_sweep_stats gs = {.nframes = nf, .nconverged = nf,
                                 .first_failed = nf};
            st = ko_load_apply(&p->load, cls, ws->gframes, nf, 1, &gs);
            if (st == KO_OK && gs.nconverged != nf)
                st = 1; /* the perturbed design cannot carry the load */
        }
        if (st != KO_OK)
            break;
        double obj[KO_MAX_OBJ];
        for (int i = 0; i < d->nobj; i++)
            obj[i] = aggregate(&d->obj[i], ws->gframes, nf, fqj);
        smooth_from(p, ws, ws->gframes, nf, obj, valj);
        for (int i = 0; i < n; i++)
            dval[(size_t)j * (size_t)n + (size_t)i] = (valj[i] - val[i]) / h;
    }
    free(valj);
    if (st != KO_OK) /* no partial gradient */
        memset(dval, 0, (size_t)nv * (size_t)n * sizeof *dval);
    return st;
}
