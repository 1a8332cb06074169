/*
 * fold.c - pseudo-arclength continuation of an equilibrium branch (Keller;
 * Allgower & Georg, "Introduction to Numerical Continuation Methods",
 * ch. 2 and 9), used where the sweep's continuation in the flexion angle
 * fails.
 *
 * The branch is the curve G(x, lambda) = 0 of the weighted residual, with
 * theta and fq linear in lambda.  In theta it ends at a limit point (a
 * fold: J_x singular, the branch turns back), which natural continuation
 * only approaches in ever shorter steps; in arclength it goes on.  Each
 * step predicts along the unit tangent t, corrects by Newton on G = 0
 * with the arclength row t . (z - z_pred) = 0, and takes the new tangent
 * from [J_x, G_lambda; t^T] t' = e_{n+1}.  The tangent's lambda component
 * changes sign exactly at a fold; if the branch reaches lambda = 1 first,
 * the frame simply needed the detour.  x is measured in units of the
 * unknown's own initial slope |dx_i/dlambda|, so that every part of the
 * tangent starts at the same size.  G_lambda is a central difference in lambda
 * (the models give no theta derivative; 1e-6 of a frame step leaves
 * about 1e-10 relative error, far below what the tangent needs).
 */
#include "solve/fold.h"
#include "kneeopt/status.h"

#include <math.h>
#include <string.h>

enum { NMAX = KO_MAX_X + 1 };

#include "solve/lu.h"

/* lu_factor and lu_apply, with the size a constant for the hinged model's
 * 8x8 augmented matrix (7 unknowns and lambda): the same arithmetic in
 * the same order, its loops unrolled (the dense factorisation was most of
 * a corrector step's own instructions) */
static int aug_factor(int N, double *A, int *piv, double *dinv, double amax)
{
    if (N == 8)
        return lu_factor(8, A, piv, dinv, amax);
    return lu_factor(N, A, piv, dinv, amax);
}

static void aug_apply(int N, const double *A, const int *piv,
                      const double *dinv, double *b)
{
    if (N == 8)
        lu_apply(8, A, piv, dinv, b);
    else
        lu_apply(N, A, piv, dinv, b);
}

enum {
    FOLLOW_STEPS = 200, /* accepted or rejected arclength steps, and 40
                           more a degree of the span (0.05 deg a step) */
    CORRECT_ITER = 8   /* Newton iterations of a corrector */
};

typedef struct branch {
    const ko_model *m;
    double th0, fq0, dth, dfq;
    const double *w, *lb, *ub;
    int n;
    double s2[KO_MAX_X]; /* x's metric: sum dx_i^2 / s2_i */
    long *nfev;          /* residual evaluations, counted */
} branch;

/* Weighted residual g at (x, lambda), and the weighted J_x when J is not
 * NULL.  Returns 0, or nonzero where the model is undefined. */
static int gres(const branch *b, const double *x, double lam, double *g,
                double *J)
{
    ko_frame_ctx ctx;
    if (ko_model_frame(b->m, b->th0 + lam * b->dth, b->fq0 + lam * b->dfq,
                       &ctx) != 0)
        return 1;
    (*b->nfev)++;
    int rc = b->m->cls->residual(b->m->self, &ctx, x, g, J);
    if (rc != 0)
        return rc;
    const int n = b->n;
    for (int i = 0; i < n; i++) {
        g[i] *= b->w[i];
        if (!isfinite(g[i]))
            return 2;
        for (int j = 0; J && j < n; j++) {
            J[i * n + j] *= b->w[i];
            if (!isfinite(J[i * n + j]))
                return 2;
        }
    }
    return 0;
}

/* The augmented matrix [J_x, g_lambda; t_x^T / s2, t_lambda] at
 * (x, lambda) into A ((n+1) x (n+1)), factorised, and g into g.  g_lambda
 * is gl, computed afresh when `fresh` (two more residuals), else the
 * caller's: the corrector keeps the step's first one (a chord in that
 * column only), the tangent takes a fresh one.  Returns 0, or nonzero
 * (undefined, or singular). */
static int augmented(const branch *b, const double *x, double lam,
                     const double *t, double *A, int *piv, double *dinv,
                     double *g, double *gl, int fresh)
{
    const int n = b->n, N = n + 1;
    double J[KO_MAX_X * KO_MAX_X], gp[KO_MAX_X], gm[KO_MAX_X];
    const double h = 1e-6;
    int rc = gres(b, x, lam, g, J);
    if (rc == 0 && fresh) {
        rc = gres(b, x, lam + h, gp, NULL);
        if (rc == 0)
            rc = gres(b, x, lam - h, gm, NULL);
        for (int i = 0; rc == 0 && i < n; i++)
            gl[i] = (gp[i] - gm[i]) / (2.0 * h);
    }
    if (rc != 0)
        return rc;
    double amax = 0.0;
    for (int i = 0; i < n; i++) {
        for (int j = 0; j < n; j++)
            A[i * N + j] = J[i * n + j];
        A[i * N + n] = gl[i];
    }
    for (int j = 0; j < n; j++)
        A[n * N + j] = t[j] / b->s2[j];
    A[n * N + n] = t[n];
    for (int k = 0; k < N * N; k++) {
        /* fmax(amax, a) without the call: a NaN a leaves amax as fmax
         * does, and for the equal values of a >= 0 either is the same */
        const double a = fabs(A[k]);
        amax = a > amax ? a : amax;
    }
    return aug_factor(N, A, piv, dinv, amax) ? 3 : 0;
}

/* The unit tangent at a point whose augmented matrix (built with the
 * previous tangent in its last row) is factorised in A. */
static void tangent(const branch *b, const double *A, const int *piv,
                    const double *dinv, double *t)
{
    const int n = b->n;
    for (int i = 0; i < n; i++)
        t[i] = 0.0;
    t[n] = 1.0;
    aug_apply(n + 1, A, piv, dinv, t);
    double s = 0.0;
    for (int i = 0; i < n; i++)
        s += t[i] * t[i] / b->s2[i];
    s = sqrt(s + t[n] * t[n]);
    for (int i = 0; i <= n; i++)
        t[i] /= s;
}

static int in_box(const branch *b, const double *x)
{
    for (int i = 0; i < b->n; i++)
        if (!(x[i] >= b->lb[i] && x[i] <= b->ub[i]))
            return 0;
    return 1;
}

static int follow(const ko_model *m, double th0, double fq0, double th1,
                     double fq1, const double *x0, const double *w,
                     const double *lb, const double *ub,
                     const ko_solver_opts *opts, double *x,
                     ko_solve_info *info, double *theta_fold,
                  long *nfev)
{
    const int n = m->cls->nx, N = n + 1;
    branch b = {m, th0, fq0, th1 - th0, fq1 - fq0, w, lb, ub, n, {0}, nfev};
    /* no step may move theta by more than 0.05 deg (nor lambda by more
     * than a quarter): a longer one can land on a neighbouring branch
     * across a narrow fold without the tangent showing it */
    const double lcap =
        th1 != th0 ? fmin(0.25, 0.05 / fabs(th1 - th0)) : 0.25;
    double A[NMAX * NMAX], dinv[NMAX], g[KO_MAX_X], t[NMAX];
    double z[NMAX], zn[NMAX], zp[NMAX], dz[NMAX];
    int piv[NMAX];

    memcpy(z, x0, (size_t)n * sizeof *z);
    z[n] = 0.0;
    /* Initial tangent: dx/dlambda = -J_x^-1 g_lambda, with lambda growing.
     * The last row (0, ..., 0, 1) makes the augmented solve give it. */
    for (int i = 0; i < n; i++) {
        t[i] = 0.0;
        b.s2[i] = 1.0;
    }
    t[n] = 1.0;
    double gl[KO_MAX_X];
    if (augmented(&b, z, 0.0, t, A, piv, dinv, g, gl, 1) != 0)
        return KO_FOLLOW_LOST;
    tangent(&b, A, piv, dinv, t);
    /* Each unknown in units of its own initial slope (floored at 1e-3 of
     * its size): a jump in any one of them, a contact parameter as much
     * as a force, then shows in the metric. */
    for (int i = 0; i < n; i++) {
        double v = t[i] / t[n], fl = 1e-3 * (fabs(z[i]) + 1e-3);
        b.s2[i] = fmax(v * v, fl * fl);
        t[i] = v;
    }
    t[n] = 1.0;
    {
        double s = 1.0;
        for (int i = 0; i < n; i++)
            s += t[i] * t[i] / b.s2[i];
        s = sqrt(s);
        for (int i = 0; i <= n; i++)
            t[i] /= s;
    }

    double ds = 0.1;
    const int steps = FOLLOW_STEPS + (int)(40.0 * fmin(fabs(th1 - th0), 90.0));
    for (int step = 0; step < steps; step++) {
        if (ds * fabs(t[n]) > lcap)
            ds = lcap / fabs(t[n]);
        for (int i = 0; i <= n; i++)
            zp[i] = zn[i] = z[i] + ds * t[i];
        int ok = 0, its = 0;
        for (; its < CORRECT_ITER && in_box(&b, zn); its++) {
            if (augmented(&b, zn, zn[n], t, A, piv, dinv, g, gl, its == 0) !=
                0)
                break;
            double gmax = 0.0;
            for (int i = 0; i < n; i++) {
                const double a = fabs(g[i]); /* fmax(gmax, a), as above */
                gmax = a > gmax ? a : gmax;
            }
            if (gmax <= opts->ftol) {
                /* converged: the tangent needs this point's g_lambda */
                ok = its == 0 || augmented(&b, zn, zn[n], t, A, piv, dinv, g,
                                           gl, 1) == 0;
                break;
            }
            double r = zn[n] - zp[n];
            r *= t[n];
            for (int i = 0; i < n; i++)
                r += t[i] * (zn[i] - zp[i]) / b.s2[i];
            for (int i = 0; i < n; i++)
                dz[i] = -g[i];
            dz[n] = -r;
            aug_apply(N, A, piv, dinv, dz);
            for (int i = 0; i <= n; i++)
                zn[i] += dz[i];
        }
        if (!ok) {
            if ((ds *= 0.5) < 1e-7)
                return KO_FOLLOW_LOST;
            continue;
        }
        /* the tangent at the new point, oriented by the old one */
        double tn[NMAX];
        tangent(&b, A, piv, dinv, tn);
        /* Step control (Allgower & Georg, sec. 6.1): the corrector must
         * land near the prediction and the tangent turn little, or the
         * step may have crossed to another branch (which is how a long
         * step passes a fold unseen); else the step is shortened. */
        double dist = 0.0, cosang = t[n] * tn[n];
        for (int i = 0; i < n; i++) {
            dist += (zn[i] - zp[i]) * (zn[i] - zp[i]) / b.s2[i];
            cosang += t[i] * tn[i] / b.s2[i];
        }
        dist = sqrt(dist + (zn[n] - zp[n]) * (zn[n] - zp[n]));
        /* ... and lambda' may not fall to less than half in one step
         * unless the step is already short: a fold's turn is resolved */
        if (dist > 0.25 * ds || cosang < 0.97 ||
            (tn[n] > 0.0 && tn[n] < 0.5 * t[n] && ds > 1e-3)) {
            if ((ds *= 0.5) < 1e-7)
                return KO_FOLLOW_LOST;
            continue;
        }
        if (zn[n] >= 1.0) {
            /* past the target frame: interpolate to it and polish */
            double f = (1.0 - z[n]) / (zn[n] - z[n]);
            for (int i = 0; i < n; i++)
                x[i] = z[i] + f * (zn[i] - z[i]);
            int rc = ko_newton_solve(m, th1, fq1, w, lb, ub, x, opts, info);
            if (rc < 0)
                return rc;
            return info->converged ? KO_FOLLOW_REACHED : KO_FOLLOW_LOST;
        }
        if (tn[n] <= 0.0 && ds > 1e-3) {
            /* past a fold: come closer in shorter steps, to place it */
            ds *= 0.25;
            continue;
        }
        if (tn[n] <= 0.0) {
            /* lambda' changed sign between z and zn: the fold.  With
             * lambda' linear in arclength over the step, lambda peaks at
             * s* = ds t_a / (t_a - t_b), lambda* = lambda_a + s* t_a / 2. */
            double sstar = ds * t[n] / (t[n] - tn[n]);
            double lstar = z[n] + 0.5 * sstar * t[n];
            *theta_fold = th0 + lstar * (th1 - th0);
            return KO_FOLLOW_FOLD;
        }
        memcpy(z, zn, sizeof z);
        memcpy(t, tn, sizeof t);
        if (its <= 3 && ds < 0.5)
            ds = fmin(1.5 * ds, 0.5);
    }
    return KO_FOLLOW_LOST;
}

int ko_branch_slope(const ko_model *m, double th, double fq, double dth,
                    double dfq, const double *x, const double *w, double *dx)
{
    const int n = m->cls->nx;
    long nfev = 0;
    branch b = {m, th, fq, dth, dfq, w, NULL, NULL, n, {0}, &nfev};
    double J[KO_MAX_X * KO_MAX_X], g[KO_MAX_X], gp[KO_MAX_X], gm[KO_MAX_X];
    double dinv[KO_MAX_X], amax = 0.0;
    int piv[KO_MAX_X];
    const double h = 1e-6; /* as the follow's g_lambda */
    if (gres(&b, x, 0.0, g, J) != 0 || gres(&b, x, h, gp, NULL) != 0 ||
        gres(&b, x, -h, gm, NULL) != 0)
        return -1;
    for (int k = 0; k < n * n; k++)
        amax = fmax(amax, fabs(J[k]));
    if (lu_factor(n, J, piv, dinv, amax))
        return -1;
    for (int i = 0; i < n; i++)
        dx[i] = -(gp[i] - gm[i]) / (2.0 * h);
    lu_apply(n, J, piv, dinv, dx);
    for (int i = 0; i < n; i++)
        if (!isfinite(dx[i]))
            return -1;
    return (int)nfev;
}

int ko_lattice_guess(const ko_model *m, int j, const double *base,
                     const double *lb, const double *ub, double *x)
{
    /* fractional parts of 1/phi and the generalised golden ratios: the
     * points fill the box evenly for any number of them */
    static const double step[4] = {0.6180339887498949, 0.7548776662466927,
                                   0.5698402909980532, 0.4142135623730951};
    const int nx = m->cls->nx;
    const int *br = m->cls->bound_reason;
    int c = 0;
    memcpy(x, base, (size_t)nx * sizeof *x);
    for (int i = 0; br && i < nx; i++) {
        if (br[i] == KO_REASON_OK || !isfinite(lb[i]) || !isfinite(ub[i]))
            continue;
        double u = 0.5 + j * step[c++ % 4];
        x[i] = lb[i] + (0.1 + 0.8 * (u - floor(u))) * (ub[i] - lb[i]);
    }
    return c == 0;
}

int ko_branch_follow(const ko_model *m, double th0, double fq0, double th1,
                     double fq1, const double *x0, const double *w,
                     const double *lb, const double *ub,
                     const ko_solver_opts *opts, double *x,
                     ko_solve_info *info, double *theta_fold)
{
    long nfev = 0;
    ko_solve_info own;
    memset(&own, 0, sizeof own);
    own.residual = HUGE_VAL;
    own.reason = KO_REASON_STALLED;
    int rc = follow(m, th0, fq0, th1, fq1, x0, w, lb, ub, opts, x, &own,
                    theta_fold, &nfev);
    /* every path reports its work: the arclength residuals count */
    own.nfev += (int)nfev;
    *info = own;
    return rc;
}
