/*
 * sweep.c - the flexion sweep: frame after frame, each warm-started.
 *
 * Frame k starts from a polynomial predictor through the last solved
 * states (see predict()), so that Newton usually needs one or two
 * iterations.  If a
 * frame fails, the flexion step from the last solved state is halved
 * (continuation, as KINSOL users shorten the step on a recoverable
 * failure) up to max_halvings times.  The very first frame is assembled
 * from the problem's initial guess: Newton first, then Levenberg-Marquardt
 * if Newton fails, then Newton again to polish.
 */
#include "kneeopt/solver.h"
#include "kneeopt/status.h"
#include "solve/fold.h"

#include <math.h>
#include <string.h>

/* x = y for the nx unknowns: memcpy of a constant size for the usual
 * models (7 and 9 unknowns), which the compiler writes as a few moves,
 * where a variable size costs a call to libc's memcpy (a few a frame). */
static inline void copy_x(double *x, const double *y, int nx)
{
    if (nx == 7)
        memcpy(x, y, 7 * sizeof *x);
    else if (nx == 9)
        memcpy(x, y, 9 * sizeof *x);
    else
        memcpy(x, y, (size_t)nx * sizeof *x);
}

/* The last solved states, oldest first, for the predictor. */
#define KO_HIST 5 /* quartic extrapolation */
typedef struct state {
    double theta, fq;
    double x[KO_MAX_X];
} state;
typedef struct history {
    int n;   /* states held, 0..KO_HIST */
    int off; /* where the oldest is in buf: HS(h)[n-1] is the newest */
    /* twice the states held, so that a push moves the states down only
     * every KO_HIST + 1 pushes (one memmove a frame cost more than the
     * predictor's arithmetic) */
    state buf[2 * KO_HIST];
} history;
#define HS(h) ((h)->buf + (h)->off)

static void hist_push(history *h, double theta, double fq, const double *x,
                      int nx)
{
    if (h->n == KO_HIST) {
        h->off++; /* the oldest drops out */
        h->n--;
    }
    if (h->off + h->n == 2 * KO_HIST) {
        memmove(h->buf, HS(h), (size_t)h->n * sizeof h->buf[0]);
        h->off = 0;
    }
    state *t = &HS(h)[h->n++];
    t->theta = theta;
    t->fq = fq;
    copy_x(t->x, x, nx);
}

/* Predictor at theta: Lagrange extrapolation through the newest states.
 * x(theta) is smooth between the spline knots the contact points cross,
 * and with the sweep's uniform steps a quartic through five states puts
 * the first Newton step within tolerance for about 80 % of the thesis
 * sweep's frames (a quadratic: 5 %), saving one residual evaluation
 * there.  On uneven spacing (after step halvings) only the evenly spaced
 * newest states are used, at most three (a quadratic; linear when the
 * newest gap is the uneven one), and beyond two previous steps the guess
 * is the newest state: high-order extrapolation far out is worse than
 * none. */
static inline double clamp(double x, double lb, double ub)
{
    double v = x < lb ? lb : x;
    return v > ub ? ub : v;
}

static void predict(int nx, const history *h, double theta, const double *lb,
                    const double *ub, double *x)
{
    const state *c = &HS(h)[h->n - 1];
    if (h->n >= 2) {
        double last = c->theta - HS(h)[h->n - 2].theta;
        int m = h->n;
        if (last != 0.0 && fabs(theta - c->theta) <= 2.0 * fabs(last)) {
            /* uniform spacing (to 1e-9) for the high orders */
            for (int k = h->n - 2; k > 0; k--) {
                double d = HS(h)[k].theta - HS(h)[k - 1].theta;
                if (fabs(d - last) > 1e-9 * fabs(last)) {
                    m = h->n - k < 3 ? h->n - k : 3;
                    break;
                }
            }
            if (m > h->n)
                m = h->n;
            const state *q = &HS(h)[h->n - m];
            double L[KO_HIST];
            const double ahead = theta - c->theta;
            if (m == KO_HIST && fabs(ahead - last) <= 1e-9 * fabs(last)) {
                /* The sweep's usual frame, one even step beyond five
                 * evenly spaced states: the quartic's weights are the
                 * binomial (-1)^(4-i) C(5, i), oldest first, exact; the
                 * formula below would spend 20 divisions on rounding
                 * them (the spacing is even to 1e-9, so the guess moves
                 * by 1e-9 of the last step's change at most, far inside
                 * what Newton corrects). */
                for (int d = 0; d < nx; d++)
                    x[d] =
                        clamp(q[0].x[d] - 5.0 * q[1].x[d] + 10.0 * q[2].x[d] -
                                  10.0 * q[3].x[d] + 5.0 * q[4].x[d],
                              lb[d], ub[d]);
                return;
            }
            for (int i = 0; i < m; i++) {
                L[i] = 1.0;
                for (int j = 0; j < m; j++)
                    if (j != i)
                        L[i] *=
                            (theta - q[j].theta) / (q[i].theta - q[j].theta);
            }
            /* m >= 2 here: every unknown is written */
            for (int d = 0; d < nx; d++) {
                double v = 0.0;
                for (int i = 0; i < m; i++)
                    v += L[i] * q[i].x[d];
                x[d] = clamp(v, lb[d], ub[d]);
            }
            return;
        }
    }
    /* the guess is the newest state */
    for (int i = 0; i < nx; i++)
        x[i] = clamp(c->x[i], lb[i], ub[i]);
}

/* Did Newton land off the branch?  On a smooth branch the predictor's
 * error is a small fraction of the change over the last step, and the
 * change varies slowly; a solution that breaks both in any unknown
 * (beyond a noise floor) is suspect: perhaps on another branch, reached
 * across a fold.  The sweep then follows the branch to make sure.  On
 * 20,000 designs of problems/hinge_design.yaml checked against sweeps
 * in 0.05 deg steps this missed no fold. */
static int off_branch(int nx, const history *h, double theta,
                      const double *xpred, const double *x)
{
    const state *a = &HS(h)[h->n - 2], *b = &HS(h)[h->n - 1];
    const double last = b->theta - a->theta;
    if (last == 0.0)
        return 0;
    const double r = fabs((theta - b->theta) / last);
    for (int i = 0; i < nx; i++) {
        double change = fabs(b->x[i] - a->x[i]) * r;
        double floor_ = 1e-7 * (1.0 + fabs(x[i]));
        /* a correction of a quarter of the last step's change, with a
         * change that grows by half from one step to the next (the
         * branch steepening towards a fold, or a jump off it) */
        if (fabs(x[i] - xpred[i]) > 0.25 * change + floor_ &&
            fabs(x[i] - b->x[i]) > 1.5 * change + floor_)
            return 1;
    }
    return 0;
}

/* The first, cheap answer to an alarm of off_branch at frame (th, f),
 * solved at x: is the root on the branch of the history's newest state b
 * after all?  Newton solves the midpoint of the step from the branch's
 * own prediction there (the history's, which knows nothing of x), and
 * the three states must lie on one smooth curve.  In every unknown:
 *  - the midpoint lies within 1/16 of the step's change d = x - b of the
 *    chord's middle (b + x) / 2, beyond twice what the history's own
 *    curvature puts there (a smooth curve's midpoint is x'' h^2 / 8 off
 *    its chord), and
 *  - the branch's slope at the midpoint, times the step, is d within a
 *    quarter of d (exact for a parabola: a force at its turning point,
 *    where the change from step to step grows fastest, passes),
 * each beyond a floor of 1e-7 (1 + |x|).  When both hold, the root stands
 * (returns 1) and the arclength follow is not run; else (0) the follow
 * decides, as it did for every alarm before.  A fold between b and the
 * frame breaks one of them: Newton reached the frame across it, on
 * another branch, so one half of the step carries the jump and the
 * midpoint lies far off the chord; or the midpoint lies just before the
 * fold, where the branch is steep and its slope far above the chord's.
 * Either test alone misses folds that the follow finds (the chord test
 * at 1/8 without the slope: 2-3 in 20,000 designs of
 * problems/hinge_design.yaml, the slope test alone 3 in 4,096; both, the
 * chord at 1/4: 8 in 20,000; at 1/8 and 1/16 none, docs/verdicts.md).
 * Counts the residual evaluations in *nfev.  < 0: a fatal error. */
static int confirm_at_midpoint(const ko_model *m, const history *h, double th,
                               double f, const double *w, const double *lb,
                               const double *ub, const ko_solver_opts *opts,
                               const double *x, long *nfev)
{
    const int nx = m->cls->nx;
    const state *b = &HS(h)[h->n - 1];
    const double tm = b->theta + 0.5 * (th - b->theta);
    const double fm = b->fq + 0.5 * (f - b->fq);
    double xm[KO_MAX_X], sl[KO_MAX_X];
    ko_solve_info mi;
    predict(nx, h, tm, lb, ub, xm);
    int rc = ko_newton_solve(m, tm, fm, w, lb, ub, xm, opts, &mi);
    if (rc < 0)
        return rc;
    *nfev += mi.nfev;
    if (!mi.converged)
        return 0;
    /* the slope in lambda, theta = b + lambda (th - b): times the step */
    int ne = ko_branch_slope(m, tm, fm, th - b->theta, f - b->fq, xm, w, sl);
    if (ne < 0)
        return 0;
    *nfev += ne;
    /* the history's second difference over its last two steps h0
     * estimates x'' h0^2: scaled to this step's (h / h0)^2 / 8.  Over
     * uneven steps h1 (newest) and h2 (a measured flexion list, or after
     * a failed frame's sub-steps) the plain b - 2a + aa also holds
     * x' (h1 - h2), a first-derivative term that could grant the chord
     * test an allowance of several times the step's change (a fold
     * confirmed across on such a list); there the divided difference,
     * x'' h1^2 = [(b - a) - r (a - aa)] 2 r / (1 + r) with r = h1 / h2
     * (the second divided difference, for any three distinct angles),
     * which is the plain one at r = 1. */
    const state *a = h->n >= 3 ? &HS(h)[h->n - 2] : NULL;
    const state *aa = h->n >= 3 ? &HS(h)[h->n - 3] : NULL;
    double cs = 0.0, r = 1.0;
    if (a && b->theta != a->theta && a->theta != aa->theta) {
        const double q = (th - b->theta) / (b->theta - a->theta);
        const double h1 = b->theta - a->theta, h2 = a->theta - aa->theta;
        cs = q * q / 8.0;
        if (fabs(h1 - h2) > 1e-9 * fabs(h1))
            r = h1 / h2;
        if (b->theta == aa->theta) /* a flexion list that turned back */
            cs = 0.0;
    }
    for (int i = 0; i < nx; i++) {
        const double d = x[i] - b->x[i], fl = 1e-7 * (1.0 + fabs(x[i]));
        const double dev = fabs(xm[i] - 0.5 * (b->x[i] + x[i]));
        const double curv =
            !a ? 0.0
            : r == 1.0
                ? cs * fabs(b->x[i] - 2.0 * a->x[i] + aa->x[i])
                : cs * fabs(((b->x[i] - a->x[i]) - r * (a->x[i] - aa->x[i])) *
                            2.0 * r / (1.0 + r));
        if (!(dev <= 0.0625 * fabs(d) + 2.0 * curv + fl))
            return 0;
        if (!(fabs(sl[i] - d) <= 0.25 * fabs(d) + fl))
            return 0;
    }
    return 1;
}

void ko_frame_unsolved(ko_frame *fr, double theta, double fq, int reason,
                       double residual, int iterations)
{
    fr->theta = theta;
    fr->fq = fq;
    for (int i = 0; i < KO_MAX_X; i++)
        fr->x[i] = NAN;
    for (int i = 0; i < KO_MAX_OUT; i++)
        fr->out[i] = NAN;
    fr->residual = residual;
    fr->iterations = iterations;
    fr->converged = 0;
    fr->reason = reason;
    fr->fold_theta = NAN;
}

/* A solved frame keeps its state and outputs; a failed one is blanked
 * (its last iterate, pinned at a bound or extrapolated, is no answer).
 * The state was solved at load fs (fq_ref, see ko_model_class); the
 * frame is stored at its own load fq, its forces scaled by fq / fs. */
static void store(const ko_model *m, ko_frame *fr, double theta, double fq,
                  double fs, const double *x, const ko_solve_info *info,
                  int its, const ko_frame_ctx *known)
{
    if (!info->converged) {
        ko_frame_unsolved(fr, theta, fq, info->reason, info->residual, its);
        return;
    }
    const ko_model_class *cls = m->cls;
    const int n = cls->nx;
    fr->theta = theta;
    fr->fq = fq;
    copy_x(fr->x, x, n);
    for (int i = n; i < KO_MAX_X; i++)
        fr->x[i] = NAN;
    for (int i = 0; i < KO_MAX_OUT; i++)
        fr->out[i] = NAN;
    ko_frame_ctx ctx;
    if (known && known->theta == theta && known->fq == fs)
        cls->outputs(m->self, known, x, fr->out);
    else if (ko_model_frame(m, theta, fs, &ctx) == 0)
        cls->outputs(m->self, &ctx, x, fr->out);
    if (fs != fq) {
        const double sc = fq / fs;
        for (int i = 0; i < n; i++)
            if (ko_unit_is_force(cls->x_units[i]))
                fr->x[i] *= sc;
        for (int j = 0; j < cls->nout; j++)
            if (ko_unit_is_force(cls->out_units[j]))
                fr->out[j] = fr->out[j] == fs ? fq : fr->out[j] * sc;
    }
    fr->residual = info->residual;
    fr->iterations = its;
    fr->converged = 1;
    fr->reason = info->reason;
    fr->fold_theta = NAN;
}

/* On a fatal error, frames k.. are marked not reached, so that no slot is
 * left unwritten. */
static int abort_sweep(int rc, ko_frame *frames, const double *theta,
                       const double *fq, double fq0, size_t k, size_t n)
{
    for (size_t j = k; j < n; j++)
        ko_frame_unsolved(&frames[j], theta[j], fq ? fq[j] : fq0,
                          KO_REASON_NOT_REACHED, NAN, 0);
    return rc;
}

/* After a fold before frame theta: the patella jumps.  Solves the frame
 * afresh, by Levenberg-Marquardt from the predictor (the old branch's
 * extrapolation, which lies near the other branch when the fold is a
 * small one), from the initial guess, then from the predictor with the
 * contact points spread over their surfaces (ko_lattice_guess), each
 * polished by Newton.
 * Beyond the fold the old branch has no point, so any root found is on
 * another branch.  Returns 1 (x, *info: the solution), 0, or < 0. */
enum { JUMP_STARTS = 8 };

static int jump(const ko_model *m, double th, double f, const double *w,
                const double *lb, const double *ub, const double *x0,
                const history *h, const ko_solver_opts *opts, double *x,
                ko_solve_info *info, int *its, long *nfev)
{
    const int nx = m->cls->nx;
    double xp[KO_MAX_X];
    ko_solver_opts lo = *opts; /* ten starts: a bounded budget each */
    if (lo.assembly_iter > 100)
        lo.assembly_iter = 100;
    opts = &lo;
    predict(nx, h, th, lb, ub, xp);
    for (int start = 0; start < JUMP_STARTS + 2; start++) {
        ko_solve_info pol;
        if (start == 0)
            copy_x(x, xp, nx);
        else if (start == 1)
            copy_x(x, x0, nx);
        else if (ko_lattice_guess(m, start - 2, xp, lb, ub, x))
            break;
        int rc = ko_lm_solve(m, th, f, w, lb, ub, x, opts, info);
        if (rc < 0)
            return rc;
        *its += info->iterations;
        *nfev += info->nfev;
        rc = ko_newton_solve(m, th, f, w, lb, ub, x, opts, &pol);
        if (rc < 0)
            return rc;
        *its += pol.iterations;
        *nfev += pol.nfev;
        if (pol.converged) {
            *info = pol;
            return 1;
        }
    }
    return 0;
}

/* A fold met at theta_fold: counted in the sweep's totals; returns it. */
static double count_fold(ko_sweep_stats *st, double theta_fold)
{
    st->folds++;
    if (isnan(st->first_fold))
        st->first_fold = theta_fold;
    return theta_fold;
}

int ko_sweep_run(const ko_model *m, const double *theta, const double *fq,
                 double fq0, size_t n, const double *x0, const double *w,
                 const ko_solver_opts *opts_in, ko_frame *frames,
                 ko_sweep_stats *stats)
{
    ko_solver_opts opts;
    ko_sweep_stats st = {0};
    double lb[KO_MAX_X], ub[KO_MAX_X], x[KO_MAX_X];
    history hist = {0};
    ko_solve_info info;
    ko_frame_ctx fctx;
    ko_model_scratch scratch = {0}; /* the model's cache for this sweep */
    int rc, prev_reason = -1;
    double pending_fold = NAN; /* a fold not yet jumped across */

    if (!m || !theta || !x0 || !w || !frames)
        return KO_ERR_ARG;
    if (ko_solver_opts_resolve(opts_in, &opts) != KO_OK)
        return KO_ERR_ARG;
    const int nx = m->cls->nx;
    m->cls->bounds(m->self, lb, ub);
    /* Every frame is solved at the model's reference load when it has one
     * (ko_model_class.fq_ref), the initial guess's forces scaled to it. */
    const double fr = m->cls->fq_ref;
    double x0n[KO_MAX_X];
    copy_x(x0n, x0, nx);
    if (fr > 0.0 && n > 0) {
        const double f_first = fq ? fq[0] : fq0;
        if (!(f_first > 0.0) || !isfinite(f_first))
            return KO_ERR_ARG;
        for (int i = 0; i < nx; i++)
            if (ko_unit_is_force(m->cls->x_units[i]))
                x0n[i] *= fr / f_first;
    }
    x0 = x0n;
    st.nframes = n;
    st.first_failed = n;
    st.first_fold = NAN;

    for (size_t k = 0; k < n; k++) {
        const double th = theta[k], fp = fq ? fq[k] : fq0;
        const double f = fr > 0.0 ? fr : fp; /* the load solved at */
        if (fr > 0.0 && !(fp > 0.0 && isfinite(fp)))
            return abort_sweep(KO_ERR_ARG, frames, theta, fq, fq0, k, n);
        int its = 0;
        double fold = NAN; /* a fold met on the way to this frame */
        fctx.theta = NAN;  /* built below where the frame is solved directly */

        if (hist.n == 0) {
            /* First assembly (or re-assembly if nothing has converged
             * yet): from the initial guess. */
            copy_x(x, x0, nx);
            rc = ko_newton_solve(m, th, f, w, lb, ub, x, &opts, &info);
            if (rc < 0)
                return abort_sweep(rc, frames, theta, fq, fq0, k, n);
            its = info.iterations;
            st.nfev += info.nfev;
            /* LM unless the force changed sign (a root, but unphysical).
             * When the contact ran off the same surface end as in the
             * frame before, also unassembled, LM gets a tenth of its
             * budget: a sweep from outside the model's range (e.g. from
             * -90 deg) would otherwise run a thousand LM iterations a
             * frame until the patella meets its surface, yet a poor guess
             * may still need LM there. */
            int repeat = ko_model_is_bound_reason(m->cls, info.reason) &&
                         info.reason == prev_reason;
            if (!info.converged && info.reason != KO_REASON_NEG_CONTACT &&
                info.reason != KO_REASON_NEG_LIGAMENT) {
                ko_solver_opts lo = opts;
                if (repeat && lo.assembly_iter > 100)
                    lo.assembly_iter = 100;
                copy_x(x, x0, nx);
                rc = ko_lm_solve(m, th, f, w, lb, ub, x, &lo, &info);
                if (rc < 0)
                    return abort_sweep(rc, frames, theta, fq, fq0, k, n);
                its += info.iterations;
                st.nfev += info.nfev;
                st.assembly_lm = 1;
                ko_solve_info pol;
                rc = ko_newton_solve(m, th, f, w, lb, ub, x, &opts, &pol);
                if (rc < 0)
                    return abort_sweep(rc, frames, theta, fq, fq0, k, n);
                its += pol.iterations;
                st.nfev += pol.nfev;
                if (pol.converged || pol.residual < info.residual)
                    info = pol;
            }
            if (info.converged) {
                /* Polish the first frame far below the tolerance: every
                 * later frame starts from it, so the sweep then does not
                 * depend on where the assembly began (the same at any
                 * load, from any nearby guess).  Newton converges
                 * quadratically here; kept only if it holds. */
                ko_solver_opts po = opts;
                ko_solve_info pi;
                double xs[KO_MAX_X];
                copy_x(xs, x, nx);
                po.ftol = 1e-4 * opts.ftol;
                po.max_iter = 3;
                rc = ko_newton_solve(m, th, f, w, lb, ub, x, &po, &pi);
                if (rc < 0)
                    return abort_sweep(rc, frames, theta, fq, fq0, k, n);
                its += pi.iterations;
                st.nfev += pi.nfev;
                if (pi.converged)
                    info = pi;
                else
                    copy_x(x, xs, nx);
            }
        } else {
            predict(nx, &hist, th, lb, ub, x);
            double xpred[KO_MAX_X];
            copy_x(xpred, x, nx);
            if (ko_model_frame_scratch(m, th, f, &scratch, &fctx) == 0) {
                rc =
                    ko_newton_solve_frame(m, &fctx, w, lb, ub, x, &opts, &info);
            } else {
                fctx.theta = NAN; /* not a valid context: never reused */
                rc = KO_OK;
                memset(&info, 0, sizeof info);
                info.residual = HUGE_VAL;
                info.reason = KO_REASON_GEOMETRY;
            }
            if (rc < 0)
                return abort_sweep(rc, frames, theta, fq, fq0, k, n);
            its = info.iterations;
            st.nfev += info.nfev;
            if (info.converged && hist.n >= 2 &&
                off_branch(nx, &hist, th, xpred, x)) {
                /* Newton landed far from where the branch was heading:
                 * perhaps past a fold on another branch.  Follow the
                 * branch by arclength to tell.  A path that confirms
                 * Newton's root leaves the frame as it was (its work is
                 * in the sweep's nfev, not in the frame's iterations). */
                const state *e = &HS(&hist)[hist.n - 1];
                double xf[KO_MAX_X], thf = NAN;
                ko_solve_info fi;
                st.alarms++;
                rc = confirm_at_midpoint(m, &hist, th, f, w, lb, ub, &opts, x,
                                         &st.nfev);
                if (rc < 0)
                    return abort_sweep(rc, frames, theta, fq, fq0, k, n);
                if (rc == 1) {
                    /* the root stands, as after a follow that confirms it */
                    st.confirmed++;
                    rc = KO_FOLLOW_CONFIRMED;
                } else {
                    st.follows++;
                    rc = ko_branch_follow(m, e->theta, e->fq, th, f, e->x, w,
                                          lb, ub, &opts, xf, &fi, &thf);
                    if (rc < 0)
                        return abort_sweep(rc, frames, theta, fq, fq0, k, n);
                    st.nfev += fi.nfev;
                }
                int same = rc == KO_FOLLOW_REACHED;
                for (int i = 0; same && i < nx; i++)
                    same = fabs(xf[i] - x[i]) <= 1e-6 * (1.0 + fabs(x[i]));
                if (rc == KO_FOLLOW_REACHED && !same) {
                    /* the branch's own root, not the one Newton found */
                    copy_x(x, xf, nx);
                    info = fi;
                    its += fi.iterations;
                } else if (rc == KO_FOLLOW_FOLD) {
                    its += fi.iterations;
                    fold = count_fold(&st, thf);
                    if (opts.stop_on_failure && !opts.allow_jumps) {
                        info.converged = 0;
                        info.reason = KO_REASON_FOLD;
                    } else {
                        info.reason = KO_REASON_BRANCH_JUMP;
                    }
                    hist.n = 0; /* the old branch is over */
                }
            }
            if (!info.converged &&
                !ko_model_is_bound_reason(m->cls, info.reason) &&
                info.reason != KO_REASON_NEG_CONTACT &&
                info.reason != KO_REASON_NEG_LIGAMENT && isnan(fold)) {
                /* Continuation from the last solved state with a halved
                 * flexion step (and force step), doubling it again after
                 * each success.  Not when the contact ran off the end of a
                 * surface or a force changed sign: the frame's solution
                 * lies beyond the model, and shorter steps only approach
                 * the angle where it leaves. */
                history hh = hist;     /* the sub-steps' own history */
                double sub_fold = NAN; /* a fold a sub-step's check met */
                const state *b = &HS(&hh)[hh.n - 1];
                const double t0 = b->theta, f0 = b->fq;
                double h = 0.5 * (th - t0), tb = t0;
                int halvings = 1;
                ko_solve_info sub = info;
                while (halvings <= opts.max_halvings) {
                    double t1 = tb + h;
                    int at_end = (h > 0.0) ? (t1 >= th) : (t1 <= th);
                    if (at_end || h == 0.0)
                        t1 = th;
                    double sfrac = (th != t0) ? (t1 - t0) / (th - t0) : 1.0;
                    double f1 = f0 + sfrac * (f - f0);
                    double xps[KO_MAX_X];
                    predict(nx, &hh, t1, lb, ub, x);
                    copy_x(xps, x, nx);
                    rc = ko_newton_solve(m, t1, f1, w, lb, ub, x, &opts, &sub);
                    if (rc < 0)
                        return abort_sweep(rc, frames, theta, fq, fq0, k, n);
                    its += sub.iterations;
                    st.nfev += sub.nfev;
                    if (sub.converged && hh.n >= 2 &&
                        off_branch(nx, &hh, t1, xps, x)) {
                        /* perhaps across a fold: the arclength path from
                         * the last sub-step tells; a path that loses the
                         * branch leaves the sub-step's root standing */
                        const state *e = &HS(&hh)[hh.n - 1];
                        double xf[KO_MAX_X], thf = NAN;
                        ko_solve_info fi;
                        st.alarms++;
                        st.follows++;
                        rc = ko_branch_follow(m, e->theta, e->fq, t1, f1, e->x,
                                              w, lb, ub, &opts, xf, &fi, &thf);
                        if (rc < 0)
                            return abort_sweep(rc, frames, theta, fq, fq0, k,
                                               n);
                        st.nfev += fi.nfev;
                        if (rc == KO_FOLLOW_FOLD) {
                            its += fi.iterations;
                            sub.converged = 0;
                            sub.reason = KO_REASON_FOLD;
                            sub_fold = thf;
                            break;
                        }
                        if (rc == KO_FOLLOW_REACHED)
                            copy_x(x, xf, nx);
                    }
                    if (sub.converged) {
                        hist_push(&hh, t1, f1, x, nx);
                        tb = t1;
                        if (t1 == th)
                            break;
                        h *= 2.0;
                        double rest = th - t1;
                        if (fabs(h) > fabs(rest))
                            h = rest;
                    } else {
                        h *= 0.5;
                        halvings++;
                        st.halvings++;
                    }
                }
                info = sub;
                /* Keep the progress made towards this frame (on success
                 * the frame itself is pushed below, so drop it here). */
                if (!sub.converged && tb != t0)
                    hist = hh;
                if (!info.converged &&
                    !ko_model_is_bound_reason(m->cls, info.reason) &&
                    info.reason != KO_REASON_NEG_CONTACT &&
                    info.reason != KO_REASON_NEG_LIGAMENT) {
                    /* Shorter steps did not reach the frame: follow the
                     * branch by arclength from the last solved state
                     * (unless a sub-step's path already met a fold). */
                    const state *e = &HS(&hh)[hh.n - 1];
                    double xf[KO_MAX_X], thf = sub_fold;
                    ko_solve_info fi;
                    memset(&fi, 0, sizeof fi);
                    st.follows += isnan(sub_fold);
                    rc =
                        !isnan(sub_fold)
                            ? KO_FOLLOW_FOLD
                            : ko_branch_follow(m, e->theta, e->fq, th, f, e->x,
                                               w, lb, ub, &opts, xf, &fi, &thf);
                    if (rc < 0)
                        return abort_sweep(rc, frames, theta, fq, fq0, k, n);
                    if (rc == KO_FOLLOW_REACHED) {
                        copy_x(x, xf, nx);
                        info = fi;
                        its += fi.iterations;
                        st.nfev += fi.nfev;
                    } else if (rc == KO_FOLLOW_FOLD) {
                        its += fi.iterations;
                        st.nfev += fi.nfev;
                        fold = count_fold(&st, thf);
                        info.reason = KO_REASON_FOLD;
                        if (!opts.stop_on_failure || opts.allow_jumps) {
                            ko_solve_info ji;
                            rc = jump(m, th, f, w, lb, ub, x0, &hh, &opts, x,
                                      &ji, &its, &st.nfev);
                            if (rc < 0)
                                return abort_sweep(rc, frames, theta, fq, fq0,
                                                   k, n);
                            if (rc == 1) {
                                info = ji;
                                info.reason = KO_REASON_BRANCH_JUMP;
                            }
                        }
                        /* the old branch is over: predict from the new
                         * one only (or assemble the next frame afresh) */
                        hist.n = 0;
                    }
                }
            }
        }

        prev_reason = info.converged ? -1 : info.reason;
        if (info.converged && !isnan(pending_fold) && isnan(fold)) {
            /* the first frame solved after a fold the sweep could not
             * jump from: it is on another branch */
            info.reason = KO_REASON_BRANCH_JUMP;
            fold = pending_fold;
        }
        store(m, &frames[k], th, fp, f, x, &info, its, &fctx);
        frames[k].fold_theta = fold;
        /* a fold the sweep could not jump across names the next frame
         * only (a frame solved later is a fresh assembly) */
        pending_fold = info.reason == KO_REASON_FOLD ? fold : (double)NAN;
        st.iterations += its;
        if (info.converged) {
            st.nconverged++;
            hist_push(&hist, th, f, x, nx);
        } else {
            if (st.first_failed == n)
                st.first_failed = k;
            if (opts.stop_on_failure) {
                for (size_t j = k + 1; j < n; j++)
                    ko_frame_unsolved(&frames[j], theta[j], fq ? fq[j] : fq0,
                                      KO_REASON_NOT_REACHED, NAN, 0);
                break;
            }
        }
    }
    if (stats)
        *stats = st;
    return KO_OK;
}
