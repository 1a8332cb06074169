/*
 * newton.c - bounded damped Newton and Levenberg-Marquardt for the square
 * weighted systems of the knee models.
 *
 * Newton: J dx = -f by LU with partial pivoting (the systems are 7x7 or
 * 9x9, so a dense factorisation on the stack is the fastest choice);
 * backtracking on the merit 0.5 |f|^2 with the Armijo condition, every
 * trial point projected onto the box.  When the Newton direction fails
 * (singular J, or no decrease after the halvings) an LM step is tried
 * before giving up: far from a solution LM is the robust method, near one
 * Newton is the fast one (Dennis & Schnabel, ch. 6 and 10).
 */
#include "kneeopt/solver.h"
#include "kneeopt/status.h"

#include <float.h>
#include <math.h>
#include <string.h>

enum { NMAX = KO_MAX_X };

#include "solve/lu.h"

/* The factorisation and solve of a Newton step: for 7 and 9 unknowns the
 * structured eliminations of lu7_factor and lu9_factor (the same factors
 * as lu_factor's, see lu.h), which fall back to the dense one by
 * themselves; otherwise the dense one skipping rows with a zero
 * multiplier (eval has checked that the Jacobian is finite). */
KO_INLINE int factor(int n, double *LU, int *piv, double *dinv, double jmax,
                     int *sparse)
{
    if (n == 7)
        return lu7_factor(LU, piv, dinv, jmax, sparse);
    if (n == 9)
        return lu9_factor(LU, piv, dinv, jmax, sparse);
    *sparse = 0;
    if (!(jmax > 0.0))
        return 1;
    return lu_factor_from(n, LU, piv, dinv, jmax * 64.0 * DBL_EPSILON, 0, 1);
}

KO_INLINE void apply(int n, const double *LU, const int *piv,
                     const double *dinv, int sparse, double *b)
{
    if (n == 7 && sparse)
        lu7_apply_sparse(LU, piv, dinv, b);
    else if (n == 9 && sparse)
        lu9_apply_sparse(LU, piv, dinv, b);
    else
        lu_apply(n, LU, piv, dinv, b);
}

int ko_solver_opts_resolve(const ko_solver_opts *in, ko_solver_opts *out)
{
    ko_solver_opts o = {0};
    if (in)
        o = *in;
    if (!(o.ftol >= 0.0) || !(o.xtol >= 0.0) || o.max_iter < 0 ||
        o.assembly_iter < 0 || o.max_halvings < 0)
        return KO_ERR_ARG;
    if (o.ftol == 0.0)
        o.ftol = 1e-9;
    if (o.xtol == 0.0)
        o.xtol = 1e-14;
    if (o.max_iter == 0)
        o.max_iter = 40;
    if (o.assembly_iter == 0)
        o.assembly_iter = 1000;
    if (o.max_halvings == 0)
        o.max_halvings = 10;
    *out = o;
    return KO_OK;
}

/* Weighted residual and Jacobian; returns the model's code, or 2 when the
 * result is not finite.  phi = 0.5 |f|^2, fmax = max |f_i|, and with J
 * also jmax = max |J_ij| (the scale for the singularity test, gathered
 * here so that the factorisation needs no pass of its own). */
KO_INLINE int eval(const int n, const ko_model *m, const ko_frame_ctx *ctx,
                   const double *w, const double *x, double *f, double *J,
                   double *phi, double *fmax_out, double *jmax)
{
    int rc = m->cls->residual(m->self, ctx, x, f, J);
    if (rc != 0)
        return rc;
    double s = 0.0, mx = 0.0;
    /* J's max and sum in four interleaved partial reductions (by column
     * mod 4), not one chain of 81 dependent additions and maxima: the
     * max of non-negative numbers is the same value in any order, so jm
     * is the sequential loop's bits (a NaN is skipped by both); the sum
     * only tells whether some entry is NaN or inf, which any order shows,
     * and neither order overflows while every entry is at most
     * DBL_MAX / (2 n^2); above that (an inf entry too) the one-chain sum
     * decides, as before, since the order can then decide an overflow
     * (test_solver). */
    double jm4[4] = {0.0, 0.0, 0.0, 0.0}, js4[4] = {0.0, 0.0, 0.0, 0.0};
    for (int i = 0; i < n; i++) {
        f[i] *= w[i];
        s += f[i] * f[i];
        double a = fabs(f[i]);
        mx = a > mx ? a : mx;
        if (J)
            for (int j = 0; j < n; j++) {
                J[i * n + j] *= w[i];
                a = fabs(J[i * n + j]);
                jm4[j & 3] = a > jm4[j & 3] ? a : jm4[j & 3];
                js4[j & 3] += a; /* NaN or inf anywhere shows in the sum */
            }
    }
    double jm = jm4[0];
    for (int k = 1; k < 4; k++)
        jm = jm4[k] > jm ? jm4[k] : jm;
    double js = (js4[0] + js4[1]) + (js4[2] + js4[3]);
    if (J && jm > DBL_MAX / (2.0 * n * n)) {
        js = 0.0;
        for (int q = 0; q < n * n; q++)
            js += fabs(J[q]);
    }
    if (!isfinite(s) || !isfinite(js))
        return 2;
    *phi = 0.5 * s;
    *fmax_out = mx;
    if (jmax)
        *jmax = jm;
    return 0;
}

/* The normal equations of an LM step at one (J, f): the lower triangle
 * of J^T J, the gradient g = -J^T f and the damping's diagonal D =
 * diag(J^T J) floored at 1e-12 of its largest entry (a column that
 * vanishes still gets damped).  They do not depend on the damping mu,
 * so they are formed once for each Jacobian and reused by every mu tried
 * on it (Newton's fallback tries up to 12, LM retries after each
 * rejected step): lm_solve then does the same arithmetic, in the same
 * order, as forming them anew for each mu did, so the steps are the
 * same bits at a fraction of the cost.  Returns 0, or 1 when J^T J has
 * no positive diagonal entry (then no mu gives a step). */
typedef struct lm_normal {
    double A[NMAX * NMAX], g[NMAX], d[NMAX];
} lm_normal;

KO_INLINE int lm_normal_eq(int n, const double *J, const double *f,
                           lm_normal *ne)
{
    double *A = ne->A;
    for (int i = 0; i < n; i++) {
        double s = 0.0;
        for (int k = 0; k < n; k++)
            s += J[k * n + i] * f[k];
        ne->g[i] = -s;
        for (int j = 0; j <= i; j++) {
            double a = 0.0;
            for (int k = 0; k < n; k++)
                a += J[k * n + i] * J[k * n + j];
            A[i * n + j] = a;
        }
    }
    double dmax = 0.0;
    for (int i = 0; i < n; i++)
        if (A[i * n + i] > dmax)
            dmax = A[i * n + i];
    if (!(dmax > 0.0))
        return 1;
    for (int i = 0; i < n; i++) {
        double d = A[i * n + i];
        ne->d[i] = d < 1e-12 * dmax ? 1e-12 * dmax : d;
    }
    return 0;
}

/* Solves (J^T J + mu D) dx = -J^T f from the normal equations by
 * Cholesky, the factor L in an array of its own (the normal equations
 * are only read, and stay for the next mu).  Returns 0, or 1 if the matrix is not positive definite. */
KO_INLINE int lm_solve(int n, const lm_normal *ne, double mu, double *dx)
{
    double L[NMAX * NMAX];
    const double *A = ne->A;
    /* Cholesky of the damped matrix, lower triangle */
    for (int j = 0; j < n; j++) {
        double s = A[j * n + j] + mu * ne->d[j];
        for (int k = 0; k < j; k++)
            s -= L[j * n + k] * L[j * n + k];
        if (!(s > 0.0))
            return 1;
        double l = sqrt(s);
        L[j * n + j] = l;
        for (int i = j + 1; i < n; i++) {
            double t = A[i * n + j];
            for (int k = 0; k < j; k++)
                t -= L[i * n + k] * L[j * n + k];
            L[i * n + j] = t / l;
        }
    }
    for (int i = 0; i < n; i++) {
        double s = ne->g[i];
        for (int k = 0; k < i; k++)
            s -= L[i * n + k] * dx[k];
        dx[i] = s / L[i * n + i];
    }
    for (int i = n - 1; i >= 0; i--) {
        double s = dx[i];
        for (int k = i + 1; k < n; k++)
            s -= L[k * n + i] * dx[k];
        dx[i] = s / L[i * n + i];
    }
    return 0;
}

KO_INLINE void project(int n, const double *lb, const double *ub, double *x)
{
    /* selects the compiler makes without branches; a NaN passes */
    for (int i = 0; i < n; i++)
        x[i] = x[i] < lb[i] ? lb[i] : (x[i] > ub[i] ? ub[i] : x[i]);
}

/* The reason for a failed solve whose iterate sits on a bound with a
 * reason attached (a contact point at the end of its surface). */
static int bound_reason(const ko_model *m, const double *lb, const double *ub,
                        const double *x, int fallback)
{
    const int *br = m->cls->bound_reason;
    if (!br)
        return fallback;
    for (int i = 0; i < m->cls->nx; i++)
        if (br[i] != KO_REASON_OK && (x[i] <= lb[i] || x[i] >= ub[i]))
            return br[i];
    return fallback;
}

static void finish(const ko_model *m, const ko_frame_ctx *ctx, const double *lb,
                   const double *ub, const double *x, int ok, int reason,
                   double fmax, ko_solve_info *info)
{
    info->residual = fmax; /* what the tolerance tests */
    if (ok) {
        int r = m->cls->check(m->self, ctx, x);
        info->converged = r == KO_REASON_OK;
        info->reason = r;
    } else {
        info->converged = 0;
        info->reason = bound_reason(m, lb, ub, x, reason);
    }
}

/* Newton's fallback: LM steps from x on the Jacobian J there (f the
 * residual, phi the merit), damped by mu = 1e-4, 1e-3, ... 1e7 in turn;
 * the first trial point that lowers the merit is accepted into xt, ft,
 * *pt and *mt.  Returns 1 when one was, 0 when none, KO_ERR_INTERNAL on
 * a fatal model error; counts the evaluations in info->nfev. */
KO_INLINE int lm_fallback(const int n, const ko_model *m,
                          const ko_frame_ctx *ctx, const double *w,
                          const double *lb, const double *ub, const double *x,
                          const double *J, const double *f, double phi,
                          double *xt, double *ft, double *pt, double *mt,
                          ko_solve_info *info)
{
    double dx[NMAX];
    lm_normal ne;
    const int no_ne = lm_normal_eq(n, J, f, &ne);
    for (double mu = 1e-4; mu < 1e8; mu *= 10.0) {
        if (no_ne || lm_solve(n, &ne, mu, dx) != 0)
            continue;
        for (int i = 0; i < n; i++)
            xt[i] = x[i] + dx[i];
        project(n, lb, ub, xt);
        int rc = eval(n, m, ctx, w, xt, ft, NULL, pt, mt, NULL);
        info->nfev++;
        if (rc < 0)
            return KO_ERR_INTERNAL;
        if (rc == 0 && *pt < phi)
            return 1;
    }
    return 0;
}

/* The fallback out of line, one copy per model size as newton_7 and
 * newton_9: its normal equations and Cholesky factor (1.4 kB) inlined
 * into newton() enlarged the stack frame of the loop every frame runs
 * from 5.1 to 7.6 kB, and a design took about 2 % more CPU time for
 * 1.4 % fewer instructions (kneeopt_bench_designs, 1 thread). */
#define KO_FALLBACK_ARGS                                                       \
    const ko_model *m, const ko_frame_ctx *ctx, const double *w,               \
        const double *lb, const double *ub, const double *x, const double *J,  \
        const double *f, double phi, double *xt, double *ft, double *pt,       \
        double *mt, ko_solve_info *info
KO_NOINLINE int lm_fallback_7(KO_FALLBACK_ARGS)
{
    return lm_fallback(7, m, ctx, w, lb, ub, x, J, f, phi, xt, ft, pt, mt,
                       info);
}
KO_NOINLINE int lm_fallback_9(KO_FALLBACK_ARGS)
{
    return lm_fallback(9, m, ctx, w, lb, ub, x, J, f, phi, xt, ft, pt, mt,
                       info);
}
KO_NOINLINE int lm_fallback_n(KO_FALLBACK_ARGS)
{
    return lm_fallback(m->cls->nx, m, ctx, w, lb, ub, x, J, f, phi, xt, ft,
                       pt, mt, info);
}
#undef KO_FALLBACK_ARGS

KO_INLINE int newton(const int n, const ko_model *m, const ko_frame_ctx *ctx,
                     const double *w, const double *lb, const double *ub,
                     double *x, const ko_solver_opts *opts, ko_solve_info *info)
{
    /* Newton with chord steps (Shamanskii's method): after a full step
     * that contracted the residual well, the next step reuses the LU
     * factors of the Jacobian already in hand and needs only residual
     * evaluations; as soon as a chord step contracts poorly the Jacobian
     * is re-evaluated.  Every iterate is accepted on its evaluated
     * residual, so convergence is tested as strictly as plain Newton's.
     * From a warm start this is one Jacobian and factorisation a frame. */
    double f[NMAX], ft[NMAX], LU[NMAX * NMAX], dx[NMAX], xt[NMAX];
    double dinv[NMAX];
    int piv[NMAX], sparse = 0;
    double phi = HUGE_VAL, fmax = HUGE_VAL, jmax = 0.0;
    int rc, reason = KO_REASON_MAX_ITER, fresh, slow = 0;

    memset(info, 0, sizeof *info);
    project(n, lb, ub, x);
    rc = eval(n, m, ctx, w, x, f, LU, &phi, &fmax, &jmax);
    info->nfev = 1;
    if (rc < 0)
        return KO_ERR_INTERNAL;
    if (rc > 0) {
        finish(m, ctx, lb, ub, x, 0,
               rc == 2 ? KO_REASON_NONFINITE : KO_REASON_GEOMETRY, HUGE_VAL,
               info);
        return KO_OK;
    }
    if (fmax <= opts->ftol) {
        finish(m, ctx, lb, ub, x, 1, KO_REASON_OK, fmax, info);
        return KO_OK;
    }
    int singular = factor(n, LU, piv, dinv, jmax, &sparse);
    fresh = 1; /* the factors belong to the current x */

    for (int it = 0;; it++) {
        if (it >= opts->max_iter) {
            reason = KO_REASON_MAX_ITER;
            break;
        }
        info->iterations = it + 1;

        int accepted = 0, full = 0;
        double pt = HUGE_VAL, mt = HUGE_VAL;
        if (!singular) {
            for (int i = 0; i < n; i++)
                dx[i] = -f[i];
            apply(n, LU, piv, dinv, sparse, dx);
            /* Armijo backtracking along the projected step; a chord step
             * gets no backtracking: if it fails, refresh J instead. */
            double t = 1.0;
            for (int k = 0; k < (fresh ? 30 : 1) && !accepted; k++, t *= 0.5) {
                for (int i = 0; i < n; i++)
                    xt[i] = x[i] + t * dx[i];
                project(n, lb, ub, xt);
                rc = eval(n, m, ctx, w, xt, ft, NULL, &pt, &mt, NULL);
                info->nfev++;
                if (rc < 0)
                    return KO_ERR_INTERNAL;
                if (rc == 0 && pt <= (1.0 - 1e-4 * t) * phi) {
                    accepted = 1;
                    full = k == 0;
                }
            }
            reason = KO_REASON_STALLED;
        } else {
            reason = KO_REASON_SINGULAR;
        }
        if (!accepted && !fresh) {
            /* The chord step failed: refresh the factors at x, retry. */
            rc = eval(n, m, ctx, w, x, f, LU, &phi, &fmax, &jmax);
            info->nfev++;
            if (rc != 0) {
                /* the residual was fine here; its Jacobian is not */
                if (rc < 0)
                    return KO_ERR_INTERNAL;
                reason = rc == 2 ? KO_REASON_NONFINITE : KO_REASON_GEOMETRY;
                break;
            }
            singular = factor(n, LU, piv, dinv, jmax, &sparse);
            fresh = 1;
            continue;
        }
        if (!accepted) {
            /* Fallback: increasingly damped LM steps from x, which need
             * the unfactored Jacobian (here in LU's place). */
            rc = eval(n, m, ctx, w, x, f, LU, &phi, &fmax, &jmax);
            info->nfev++;
            if (rc != 0) {
                if (rc < 0)
                    return KO_ERR_INTERNAL;
                reason = rc == 2 ? KO_REASON_NONFINITE : KO_REASON_GEOMETRY;
                break;
            }
            accepted = n == 7   ? lm_fallback_7(m, ctx, w, lb, ub, x, LU, f, phi,
                                                xt, ft, &pt, &mt, info)
                       : n == 9 ? lm_fallback_9(m, ctx, w, lb, ub, x, LU, f, phi,
                                                xt, ft, &pt, &mt, info)
                                : lm_fallback_n(m, ctx, w, lb, ub, x, LU, f, phi,
                                                xt, ft, &pt, &mt, info);
            if (accepted < 0)
                return KO_ERR_INTERNAL;
            if (!accepted)
                break;
            full = 0;
            fresh = 0; /* LU now holds a plain Jacobian: refresh below */
        }
        /* A vanishing step with the residual still above tolerance means
         * there is no solution nearby. */
        double step = 0.0, xn = 0.0;
        for (int i = 0; i < n; i++) {
            step += (xt[i] - x[i]) * (xt[i] - x[i]);
            xn += xt[i] * xt[i];
            x[i] = xt[i];
            f[i] = ft[i];
        }
        int contracted = full && mt <= 0.25 * fmax;
        /* Three iterations in a row that gain less than 1 % of the merit
         * function: no root nearby (typically a contact point pinned at
         * the end of its surface); stop instead of grinding on. */
        slow = pt > 0.99 * phi ? slow + 1 : 0;
        phi = pt;
        fmax = mt;
        if (fmax <= opts->ftol) {
            finish(m, ctx, lb, ub, x, 1, KO_REASON_OK, fmax, info);
            return KO_OK;
        }
        if (sqrt(step) <= opts->xtol * (sqrt(xn) + opts->xtol) || slow >= 3) {
            reason = KO_REASON_STALLED;
            break;
        }
        if (contracted) {
            fresh = 0; /* keep the factors for a chord step */
        } else {
            rc = eval(n, m, ctx, w, x, f, LU, &phi, &fmax, &jmax);
            info->nfev++;
            if (rc != 0) {
                if (rc < 0)
                    return KO_ERR_INTERNAL;
                reason = rc == 2 ? KO_REASON_NONFINITE : KO_REASON_GEOMETRY;
                break;
            }
            singular = factor(n, LU, piv, dinv, jmax, &sparse);
            fresh = 1;
        }
    }
    finish(m, ctx, lb, ub, x, 0, reason, fmax, info);
    return KO_OK;
}

KO_INLINE int lm(const int n, const ko_model *m, const ko_frame_ctx *ctx,
                 const double *w, const double *lb, const double *ub,
                 double *x, const ko_solver_opts *opts, ko_solve_info *info)
{
    double f[NMAX], J[NMAX * NMAX], dx[NMAX], xt[NMAX], ft[NMAX];
    double Jt[NMAX * NMAX];
    double phi = HUGE_VAL, fmax = HUGE_VAL, mu = 1e-3, nu = 2.0;
    double phi_check = HUGE_VAL;
    int since_check = 0;
    int rc, reason = KO_REASON_MAX_ITER;
    /* the normal equations at x, formed again only after an accepted
     * step moves x: a rejected step retries with a larger mu on them */
    lm_normal ne;
    int have_ne = 0, no_ne = 0;

    memset(info, 0, sizeof *info);
    project(n, lb, ub, x);
    rc = eval(n, m, ctx, w, x, f, J, &phi, &fmax, NULL);
    info->nfev = 1;
    if (rc < 0)
        return KO_ERR_INTERNAL;
    if (rc > 0) {
        finish(m, ctx, lb, ub, x, 0,
               rc == 2 ? KO_REASON_NONFINITE : KO_REASON_GEOMETRY, HUGE_VAL,
               info);
        return KO_OK;
    }
    for (int it = 0; it < opts->assembly_iter; it++) {
        if (fmax <= opts->ftol) {
            finish(m, ctx, lb, ub, x, 1, KO_REASON_OK, fmax, info);
            return KO_OK;
        }
        info->iterations = it + 1;
        if (!have_ne) {
            no_ne = lm_normal_eq(n, J, f, &ne);
            have_ne = 1;
        }
        if (no_ne || lm_solve(n, &ne, mu, dx) != 0) {
            mu *= nu;
            nu *= 2.0;
            if (mu > 1e20) {
                reason = KO_REASON_SINGULAR;
                break;
            }
            continue;
        }
        for (int i = 0; i < n; i++)
            xt[i] = x[i] + dx[i];
        project(n, lb, ub, xt);
        double pt = HUGE_VAL, mt = HUGE_VAL;
        rc = eval(n, m, ctx, w, xt, ft, Jt, &pt, &mt, NULL);
        info->nfev++;
        if (rc < 0)
            return KO_ERR_INTERNAL;
        /* Gain ratio of actual to predicted reduction (Nielsen 1999). */
        double pred = 0.0;
        for (int i = 0; i < n; i++) {
            double s = 0.0;
            for (int j = 0; j < n; j++)
                s += J[i * n + j] * (xt[j] - x[j]);
            pred += -f[i] * s - 0.5 * s * s;
        }
        if (rc == 0 && pt < phi && pred > 0.0) {
            double rho = (phi - pt) / pred;
            double c = 2.0 * rho - 1.0;
            double fac = 1.0 - c * c * c;
            mu *= fac > 1.0 / 3.0 ? fac : 1.0 / 3.0;
            nu = 2.0;
            memcpy(x, xt, (size_t)n * sizeof *x);
            memcpy(f, ft, (size_t)n * sizeof *f);
            memcpy(J, Jt, (size_t)(n * n) * sizeof *J);
            have_ne = 0; /* a new J: its own normal equations */
            /* no real progress over 50 accepted steps: stalled */
            if (++since_check >= 50) {
                if (pt > (1.0 - 1e-6) * phi_check) {
                    phi = pt;
                    fmax = mt;
                    reason = KO_REASON_STALLED;
                    break;
                }
                phi_check = pt;
                since_check = 0;
            }
            phi = pt;
            fmax = mt;
        } else {
            mu *= nu;
            nu *= 2.0;
            if (mu > 1e20) {
                reason = KO_REASON_STALLED;
                break;
            }
        }
    }
    if (fmax <= opts->ftol) {
        finish(m, ctx, lb, ub, x, 1, KO_REASON_OK, fmax, info);
        return KO_OK;
    }
    finish(m, ctx, lb, ub, x, 0, reason, fmax, info);
    return KO_OK;
}

static int newton_7(const ko_model *m, const ko_frame_ctx *ctx, const double *w,
                    const double *lb, const double *ub, double *x,
                    const ko_solver_opts *opts, ko_solve_info *info)
{
    return newton(7, m, ctx, w, lb, ub, x, opts, info);
}

static int newton_9(const ko_model *m, const ko_frame_ctx *ctx, const double *w,
                    const double *lb, const double *ub, double *x,
                    const ko_solver_opts *opts, ko_solve_info *info)
{
    return newton(9, m, ctx, w, lb, ub, x, opts, info);
}

static int newton_n(const ko_model *m, const ko_frame_ctx *ctx, const double *w,
                    const double *lb, const double *ub, double *x,
                    const ko_solver_opts *opts, ko_solve_info *info)
{
    return newton(m->cls->nx, m, ctx, w, lb, ub, x, opts, info);
}

/* LM with the size a constant for the hinged model, as newton_7: the same
 * arithmetic in the same order, its loops unrolled (a design's first
 * assembly by LM cost more than the factorisation of its frames). */
static int lm_7(const ko_model *m, const ko_frame_ctx *ctx, const double *w,
                const double *lb, const double *ub, double *x,
                const ko_solver_opts *opts, ko_solve_info *info)
{
    return lm(7, m, ctx, w, lb, ub, x, opts, info);
}

static int lm_n(const ko_model *m, const ko_frame_ctx *ctx, const double *w,
                const double *lb, const double *ub, double *x,
                const ko_solver_opts *opts, ko_solve_info *info)
{
    return lm(m->cls->nx, m, ctx, w, lb, ub, x, opts, info);
}

int ko_newton_solve_frame(const ko_model *m, const ko_frame_ctx *ctx,
                          const double *w, const double *lb, const double *ub,
                          double *x, const ko_solver_opts *opts,
                          ko_solve_info *info)
{
    if (!m || !ctx || !w || !lb || !ub || !x || !opts || !info ||
        m->cls->nx < 1 || m->cls->nx > KO_MAX_X)
        return KO_ERR_ARG;
    switch (m->cls->nx) {
    case 7:
        return newton_7(m, ctx, w, lb, ub, x, opts, info);
    case 9:
        return newton_9(m, ctx, w, lb, ub, x, opts, info);
    default:
        return newton_n(m, ctx, w, lb, ub, x, opts, info);
    }
}

int ko_newton_solve(const ko_model *m, double theta, double fq, const double *w,
                    const double *lb, const double *ub, double *x,
                    const ko_solver_opts *opts, ko_solve_info *info)
{
    if (!m || !info)
        return KO_ERR_ARG;
    ko_frame_ctx ctx;
    if (ko_model_frame(m, theta, fq, &ctx) != 0) {
        memset(info, 0, sizeof *info);
        info->residual = HUGE_VAL;
        info->reason = KO_REASON_GEOMETRY;
        return KO_OK;
    }
    return ko_newton_solve_frame(m, &ctx, w, lb, ub, x, opts, info);
}

int ko_lm_solve(const ko_model *m, double theta, double fq, const double *w,
                const double *lb, const double *ub, double *x,
                const ko_solver_opts *opts, ko_solve_info *info)
{
    if (!m || !w || !lb || !ub || !x || !opts || !info || m->cls->nx < 1 ||
        m->cls->nx > KO_MAX_X)
        return KO_ERR_ARG;
    ko_frame_ctx ctx;
    if (ko_model_frame(m, theta, fq, &ctx) != 0) {
        memset(info, 0, sizeof *info);
        info->residual = HUGE_VAL;
        info->reason = KO_REASON_GEOMETRY;
        return KO_OK;
    }
    return m->cls->nx == 7 ? lm_7(m, &ctx, w, lb, ub, x, opts, info)
                           : lm_n(m, &ctx, w, lb, ub, x, opts, info);
}
