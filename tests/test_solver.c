/*
 * test_solver.c - the inner solver and the sweep on systems with known
 * roots (after NLopt's testfuncs and GSL's multiroots tests: each problem
 * is run through every solver variant).
 */
#include <setjmp.h>
#include <stdarg.h>
#include <stddef.h>
#include <stdint.h>
#include <cmocka.h>

#include <float.h>
#include <math.h>
#include <stdio.h>
#include <string.h>

#include "kneeopt/model.h"
#include "kneeopt/solver.h"
#include "kneeopt/status.h"

/* ---------------------------------------------------------------- toy models
 * A toy model's `self` is a struct toy; theta is passed through. */
typedef struct toy {
    int n;
    double lb[4], ub[4];
    int (*f)(double theta, const double *x, double *f, double *J);
    double root[4];
} toy;

static const char *const names[4] = {"a", "b", "c", "d"};
static const int toy_bound_reason[4] = {KO_REASON_PATELLA_OFF, KO_REASON_OK,
                                        KO_REASON_OK, KO_REASON_OK};

static int toy_residual(const void *self, const ko_frame_ctx *ctx,
                        const double *x, double *f, double *J)
{
    return ((const toy *)self)->f(ctx->theta, x, f, J);
}
static void toy_bounds(const void *self, double *lb, double *ub)
{
    const toy *t = self;
    memcpy(lb, t->lb, (size_t)t->n * sizeof *lb);
    memcpy(ub, t->ub, (size_t)t->n * sizeof *ub);
}
static int toy_check(const void *self, const ko_frame_ctx *ctx, const double *x)
{
    (void)self, (void)ctx, (void)x;
    return KO_REASON_OK;
}
static int toy_outputs(const void *self, const ko_frame_ctx *ctx,
                       const double *x, double *out)
{
    (void)self, (void)ctx;
    out[0] = 2.0 * x[0];
    return 0;
}

static ko_model_class toy_class(int n)
{
    ko_model_class c = {0};
    c.name = "toy";
    c.nx = n;
    c.x_names = names;
    c.x_units = names;
    c.nout = 1;
    c.bounds = toy_bounds;
    c.bound_reason = toy_bound_reason;
    c.residual = toy_residual;
    c.check = toy_check;
    c.outputs = toy_outputs;
    return c;
}

/* A linear system: Newton's first step is exact. */
static int f_linear(double th, const double *x, double *f, double *J)
{
    (void)th;
    static const double A[9] = {4, -2, 1, 3, 6, -4, 2, 1, 8};
    static const double b[3] = {12, -25, 32};
    for (int i = 0; i < 3; i++) {
        f[i] = -b[i];
        for (int j = 0; j < 3; j++) {
            f[i] += A[3 * i + j] * x[j];
            if (J)
                J[3 * i + j] = A[3 * i + j];
        }
    }
    return 0;
}

/* Rosenbrock as a square system (More, Garbow & Hillstrom 1981, no. 1). */
static int f_rosenbrock(double th, const double *x, double *f, double *J)
{
    (void)th;
    f[0] = 10.0 * (x[1] - x[0] * x[0]);
    f[1] = 1.0 - x[0];
    if (J) {
        J[0] = -20.0 * x[0];
        J[1] = 10.0;
        J[2] = -1.0;
        J[3] = 0.0;
    }
    return 0;
}

/* Powell's badly scaled function (MGH no. 3): root near (1.098e-5, 9.106). */
static int f_powell(double th, const double *x, double *f, double *J)
{
    (void)th;
    f[0] = 1e4 * x[0] * x[1] - 1.0;
    f[1] = exp(-x[0]) + exp(-x[1]) - 1.0001;
    if (J) {
        J[0] = 1e4 * x[1];
        J[1] = 1e4 * x[0];
        J[2] = -exp(-x[0]);
        J[3] = -exp(-x[1]);
    }
    return 0;
}

/* Helical valley (MGH no. 7): root (1, 0, 0). */
static int f_helical(double th, const double *x, double *f, double *J)
{
    (void)th;
    const double tp = 2.0 * 3.14159265358979323846;
    double r = hypot(x[0], x[1]);
    double t = atan2(x[1], x[0]) / tp;
    if (t < 0)
        t += 0.5 * 0 + 0; /* atan2 already gives the branch we need */
    f[0] = 10.0 * (x[2] - 10.0 * t);
    f[1] = 10.0 * (r - 1.0);
    f[2] = x[2];
    if (J) {
        double r2 = x[0] * x[0] + x[1] * x[1];
        J[0] = 100.0 * x[1] / (tp * r2);
        J[1] = -100.0 * x[0] / (tp * r2);
        J[2] = 10.0;
        J[3] = 10.0 * x[0] / r;
        J[4] = 10.0 * x[1] / r;
        J[5] = 0.0;
        J[6] = J[7] = 0.0;
        J[8] = 1.0;
    }
    return 0;
}

/* Root outside the box: x = 3 wanted, x <= 2 allowed. */
static int f_outside(double th, const double *x, double *f, double *J)
{
    (void)th;
    f[0] = x[0] - 3.0;
    if (J)
        J[0] = 1.0;
    return 0;
}

/* No real root: x^2 + 1. */
static int f_noroot(double th, const double *x, double *f, double *J)
{
    (void)th;
    f[0] = x[0] * x[0] + 1.0;
    if (J)
        J[0] = 2.0 * x[0];
    return 0;
}

typedef struct known {
    const char *name;
    int n;
    int (*f)(double, const double *, double *, double *);
    double x0[4], root[4];
    double lb[4], ub[4];
} known;

static const known knowns[] = {
    {"linear",
     3,
     f_linear,
     {0, 0, 0},
     {1, -2, 4},
     {-1e9, -1e9, -1e9},
     {1e9, 1e9, 1e9}},
    {"rosenbrock",
     2,
     f_rosenbrock,
     {-1.2, 1},
     {1, 1},
     {-1e9, -1e9},
     {1e9, 1e9}},
    {"powell",
     2,
     f_powell,
     {0, 1},
     {1.098159329699759e-05, 9.106146739866},
     {-1e9, -1e9},
     {1e9, 1e9}},
    {"helical",
     3,
     f_helical,
     {-1, 0, 0},
     {1, 0, 0},
     {-1e9, -1e9, -1e9},
     {1e9, 1e9, 1e9}},
};

typedef int (*solver_fn)(const ko_model *, double, double, const double *,
                         const double *, const double *, double *,
                         const ko_solver_opts *, ko_solve_info *);

static void run_known(solver_fn solve, const char *sname)
{
    ko_solver_opts o;
    const ko_solver_opts in = {.ftol = 1e-12, .max_iter = 200};
    assert_int_equal(ko_solver_opts_resolve(&in, &o), KO_OK);
    for (size_t k = 0; k < sizeof knowns / sizeof knowns[0]; k++) {
        const known *p = &knowns[k];
        toy t = {.n = p->n, .f = p->f};
        memcpy(t.lb, p->lb, sizeof t.lb);
        memcpy(t.ub, p->ub, sizeof t.ub);
        ko_model_class c = toy_class(p->n);
        ko_model m = {&c, &t};
        double x[4], w[4] = {1, 1, 1, 1};
        memcpy(x, p->x0, sizeof x);
        ko_solve_info info;
        assert_int_equal(solve(&m, 0.0, 1.0, w, p->lb, p->ub, x, &o, &info),
                         KO_OK);
        double err = 0.0;
        for (int i = 0; i < p->n; i++)
            err = fmax(err, fabs(x[i] - p->root[i]) / (1.0 + fabs(p->root[i])));
        if (!info.converged || err > 1e-8) {
            fprintf(stderr, "%s on %s: converged %d (%s) after %d, error %g\n",
                    sname, p->name, info.converged,
                    ko_reason_token(info.reason), info.iterations, err);
            fail();
        }
        assert_true(info.residual <= 1e-12 * sqrt((double)p->n));
        assert_int_equal(info.reason, KO_REASON_OK);
    }
}

static void newton_finds_known_roots(void **state)
{
    (void)state;
    run_known(ko_newton_solve, "newton");
}

static void lm_finds_known_roots(void **state)
{
    (void)state;
    run_known(ko_lm_solve, "lm");
}

static void newton_solves_a_linear_system_in_one_step(void **state)
{
    (void)state;
    toy t = {.n = 3, .f = f_linear};
    ko_model_class c = toy_class(3);
    ko_model m = {&c, &t};
    double x[3] = {10, 10, 10}, w[3] = {1, 1, 1};
    double lb[3] = {-1e9, -1e9, -1e9}, ub[3] = {1e9, 1e9, 1e9};
    ko_solver_opts o;
    ko_solver_opts_resolve(NULL, &o);
    ko_solve_info info;
    ko_newton_solve(&m, 0, 1, w, lb, ub, x, &o, &info);
    assert_true(info.converged);
    assert_int_equal(info.iterations, 1);
    assert_true(fabs(x[0] - 1) < 1e-12 && fabs(x[1] + 2) < 1e-12 &&
                fabs(x[2] - 4) < 1e-12);
}

/* A 3x3 Jacobian of entries +-jac_scale (nonsingular: det = -4
 * jac_scale^3), J[0] replaced by jac_first and J[5] by jac_poison when
 * those are not 0; the residual x - (1, 2, 3) stays small. */
static double jac_scale, jac_first, jac_poison;
static int f_big_jacobian(double th, const double *x, double *f, double *J)
{
    (void)th;
    static const double S[9] = {1, 1, -1, 1, -1, 1, -1, 1, 1};
    for (int i = 0; i < 3; i++)
        f[i] = x[i] - (double)(i + 1);
    if (J) {
        for (int q = 0; q < 9; q++)
            J[q] = jac_scale * S[q];
        if (jac_first != 0.0)
            J[0] = jac_first;
        if (jac_poison != 0.0)
            J[5] = jac_poison;
    }
    return 0;
}

/* Newton calls a Jacobian non-finite exactly when the sum of its |J_ij|
 * in row order is not finite (an entry NaN or inf, or the 9 finite
 * entries summing past DBL_MAX = 1.7977e308), however the sum is
 * gathered: 9 x 1.99e307 = 1.791e308 is finite (a Newton step is then
 * tried), 9 x 2.0e307 = 1.8e308 is not.  In row order DBL_MAX followed by
 * eight 2^969 stays DBL_MAX (each addition is below half its ulp 2^971),
 * while a sum of three of the small ones added to DBL_MAX would round to
 * inf: the order matters there, and the verdict is the row order's. */
static void newton_tells_a_nonfinite_jacobian_from_a_large_one(void **state)
{
    (void)state;
    const struct {
        double scale, first, poison;
        int nonfinite;
    } cs[] = {
        {1.99e307, 0, 0, 0},  {2.0e307, 0, 0, 1},       {1e307, 0, 9e307, 0},
        {1e307, 0, 1e308, 1}, {0x1p969, DBL_MAX, 0, 0}, {1.0, 0, NAN, 1},
        {1.0, 0, -NAN, 1},    {1.0, 0, HUGE_VAL, 1},    {1.0, 0, -HUGE_VAL, 1},
    };
    for (size_t k = 0; k < sizeof cs / sizeof cs[0]; k++) {
        jac_scale = cs[k].scale;
        jac_first = cs[k].first;
        jac_poison = cs[k].poison;
        toy t = {.n = 3, .f = f_big_jacobian};
        ko_model_class c = toy_class(3);
        ko_model m = {&c, &t};
        double x[3] = {0, 0, 0}, w[3] = {1, 1, 1};
        double lb[3] = {-1e9, -1e9, -1e9}, ub[3] = {1e9, 1e9, 1e9};
        ko_solver_opts o;
        ko_solver_opts_resolve(NULL, &o);
        ko_solve_info info;
        assert_int_equal(ko_newton_solve(&m, 0, 1, w, lb, ub, x, &o, &info),
                         KO_OK);
        assert_false(info.converged);
        if (cs[k].nonfinite) {
            assert_int_equal(info.reason, KO_REASON_NONFINITE);
            assert_int_equal(info.nfev, 1);
        } else {
            assert_int_not_equal(info.reason, KO_REASON_NONFINITE);
            assert_true(info.nfev > 1); /* a step was tried */
        }
    }
}

static void weights_change_the_test_not_the_root(void **state)
{
    (void)state;
    toy t = {.n = 2, .f = f_rosenbrock};
    ko_model_class c = toy_class(2);
    ko_model m = {&c, &t};
    double x[2] = {0.5, 0.5}, w[2] = {1e3, 1e-3};
    double lb[2] = {-1e9, -1e9}, ub[2] = {1e9, 1e9};
    ko_solver_opts o;
    ko_solver_opts_resolve(NULL, &o);
    ko_solve_info info;
    ko_newton_solve(&m, 0, 1, w, lb, ub, x, &o, &info);
    assert_true(info.converged);
    assert_true(fabs(x[0] - 1) < 1e-9 && fabs(x[1] - 1) < 1e-9);
}

static void
solvers_report_a_root_outside_the_box_with_its_bound_reason(void **state)
{
    (void)state;
    solver_fn solvers[2] = {ko_newton_solve, ko_lm_solve};
    for (int s = 0; s < 2; s++) {
        toy t = {.n = 1, .f = f_outside};
        ko_model_class c = toy_class(1);
        ko_model m = {&c, &t};
        double x[1] = {0}, w[1] = {1}, lb[1] = {0}, ub[1] = {2};
        ko_solver_opts o;
        ko_solver_opts_resolve(NULL, &o);
        ko_solve_info info;
        assert_int_equal(solvers[s](&m, 0, 1, w, lb, ub, x, &o, &info), KO_OK);
        assert_false(info.converged);
        /* pinned at the bound, never beyond it, never "converged" */
        assert_true(x[0] == 2.0);
        assert_int_equal(info.reason, KO_REASON_PATELLA_OFF);
        assert_true(fabs(info.residual - 1.0) < 1e-12);
    }
}

static void solvers_fail_cleanly_without_a_root(void **state)
{
    (void)state;
    solver_fn solvers[2] = {ko_newton_solve, ko_lm_solve};
    for (int s = 0; s < 2; s++) {
        toy t = {.n = 1, .f = f_noroot};
        ko_model_class c = toy_class(1);
        ko_model m = {&c, &t};
        double x[1] = {0.7}, w[1] = {1}, lb[1] = {-1e9}, ub[1] = {1e9};
        ko_solver_opts o;
        ko_solver_opts_resolve(NULL, &o);
        ko_solve_info info;
        assert_int_equal(solvers[s](&m, 0, 1, w, lb, ub, x, &o, &info), KO_OK);
        assert_false(info.converged);
        assert_int_not_equal(info.reason, KO_REASON_OK);
        assert_true(isfinite(x[0]));
        assert_true(info.residual >= 1.0 - 1e-12); /* |x^2+1| >= 1 */
    }
}

static void solver_options_fill_defaults_and_reject_bad_values(void **state)
{
    (void)state;
    ko_solver_opts o, bad = {.ftol = -1.0};
    assert_int_equal(ko_solver_opts_resolve(NULL, &o), KO_OK);
    assert_true(o.ftol > 0 && o.max_iter > 0 && o.max_halvings > 0);
    assert_int_equal(ko_solver_opts_resolve(&bad, &o), KO_ERR_ARG);
    bad.ftol = NAN;
    assert_int_equal(ko_solver_opts_resolve(&bad, &o), KO_ERR_ARG);
}

/* A system whose Jacobian lies: the true one of f is near the identity,
 * the one reported has a spurious 3 above the diagonal, so the Newton
 * direction climbs the merit function (every halving fails) while
 * strongly damped LM steps, near the steepest descent of the reported
 * J^T f, still descend.  Newton falls back to LM and tries several
 * dampings on one Jacobian; LM rejects steps and retries with more
 * damping on the same one. */
static int f_lying_jacobian(double th, const double *x, double *f, double *J)
{
    (void)th;
    f[0] = x[0] + 0.1 * x[1] * x[1];
    f[1] = x[1] - 0.2 * x[0] * x[1];
    if (J) {
        J[0] = 1.0;
        J[1] = 3.0 + 0.2 * x[1];
        J[2] = -0.2 * x[1];
        J[3] = 1.0 - 0.2 * x[0];
    }
    return 0;
}

/* A solve's iterate, counts and residual, against those recorded from
 * the solver before the normal equations were shared between dampings
 * (bit for bit: the arithmetic is +, -, *, / and sqrt, each correctly
 * rounded in IEEE 754, and the build fuses no multiply-add). */
typedef struct recorded {
    double x[2], residual;
    int iterations, nfev, converged, reason;
} recorded;

static void assert_recorded(const double *x, const ko_solve_info *info,
                            const recorded *r)
{
    assert_int_equal(info->iterations, r->iterations);
    assert_int_equal(info->nfev, r->nfev);
    assert_int_equal(info->converged, r->converged);
    assert_int_equal(info->reason, r->reason);
    assert_memory_equal(x, r->x, sizeof r->x);
    assert_memory_equal(&info->residual, &r->residual, sizeof r->residual);
}

/* The LM step's normal equations (J^T J, J^T f, the damping's diagonal)
 * are formed once for each Jacobian and reused by every damping tried on
 * it: in Newton's fallback (here each of 40 iterations fails its
 * halvings and tries several dampings) and after LM's rejected steps
 * (the second solve has them).  The solves must be the
 * ones that formed them anew for each damping. */
static void lm_dampings_reuse_the_normal_equations_bit_for_bit(void **state)
{
    (void)state;
    toy t = {.n = 2, .f = f_lying_jacobian};
    ko_model_class c = toy_class(2);
    ko_model m = {&c, &t};
    double w[2] = {1, 1}, lb[2] = {-1e9, -1e9}, ub[2] = {1e9, 1e9};
    ko_solver_opts o;
    ko_solver_opts_resolve(NULL, &o);
    ko_solve_info info;
    double x[2] = {1.0, 1.0};
    assert_int_equal(ko_newton_solve(&m, 0, 1, w, lb, ub, x, &o, &info), KO_OK);
    const recorded newton = {{0x1.84fe4b65caae6p-9, 0x1.f77f4c5f797f9p-8},
                             0x1.f732caaa3d669p-8,
                             40,
                             1481,
                             0,
                             KO_REASON_MAX_ITER};
    assert_recorded(x, &info, &newton);

    o.assembly_iter = 200;
    double y[2] = {1.0, 1.0};
    assert_int_equal(ko_lm_solve(&m, 0, 1, w, lb, ub, y, &o, &info), KO_OK);
    const recorded lm = {{0x1.99eec481a2146p-31, 0x1.c8f0968790bc2p-31},
                         0x1.c8f096866c0e5p-31,
                         124,
                         125,
                         1,
                         KO_REASON_OK};
    assert_recorded(y, &info, &lm);

    toy r = {.n = 2, .f = f_rosenbrock};
    ko_model mr = {&c, &r};
    double z[2] = {-1.2, 1.0};
    assert_int_equal(ko_lm_solve(&mr, 0, 1, w, lb, ub, z, &o, &info), KO_OK);
    const recorded rosen = {{0x1.fffffff95de33p-1, 0x1.fffffff2b7705p-1},
                            0x1.a88734p-31,
                            32,
                            33,
                            1,
                            KO_REASON_OK};
    assert_recorded(z, &info, &rosen);
}

/* A residual that does not depend on x[1] (the Jacobian's second column
 * vanishes) and whose third row is twice its first: the roots are the
 * line x0 = 1, x2 = 2, whatever x1.  Newton's J is singular, so every
 * step is an LM one, Newton's fallback or LM's own. */
static int f_dead_unknown(double th, const double *x, double *f, double *J)
{
    (void)th;
    f[0] = x[0] + x[2] - 3.0;
    f[1] = x[0] - x[2] + 1.0;
    f[2] = 2.0 * (x[0] + x[2] - 3.0);
    if (J) {
        static const double Jc[9] = {1, 0, 1, 1, 0, -1, 2, 0, 2};
        memcpy(J, Jc, sizeof Jc);
    }
    return 0;
}

/* The LM damping's diagonal is diag(J^T J) floored at 1e-12 of its
 * largest entry: a vanishing column has J^T J_jj = 0, and damping it by
 * mu * J^T J_jj would leave J^T J + mu D singular for every mu (no LM
 * step at all, Newton and LM both give up as singular).  With the floor
 * the dead unknown gets the damping alone: its gradient and its coupling
 * to the others are exact zeros, so its step is exactly 0, and the live
 * ones converge as on a regular system.  Both solvers must reach the
 * root line without moving x1.  (Guards the floor: with mu * A_jj in
 * lm_solve in place of mu * d_j this test fails.) */
static void lm_damping_floor_steps_past_an_unknown_the_residual_ignores(
    void **state)
{
    (void)state;
    solver_fn solvers[2] = {ko_newton_solve, ko_lm_solve};
    const char *snames[2] = {"newton", "lm"};
    for (int s = 0; s < 2; s++) {
        toy t = {.n = 3, .f = f_dead_unknown};
        ko_model_class c = toy_class(3);
        ko_model m = {&c, &t};
        double x[3] = {0.0, 5.0, 0.0}, w[3] = {1, 1, 1};
        double lb[3] = {-1e9, -1e9, -1e9}, ub[3] = {1e9, 1e9, 1e9};
        ko_solver_opts o;
        ko_solver_opts_resolve(NULL, &o);
        ko_solve_info info;
        assert_int_equal(solvers[s](&m, 0, 1, w, lb, ub, x, &o, &info), KO_OK);
        if (!info.converged)
            fprintf(stderr, "%s: %s after %d iterations\n", snames[s],
                    ko_reason_token(info.reason), info.iterations);
        assert_true(info.converged);
        assert_int_equal(info.reason, KO_REASON_OK);
        assert_true(fabs(x[0] - 1.0) < 1e-8 && fabs(x[2] - 2.0) < 1e-8);
        assert_true(x[1] == 5.0); /* the dead unknown did not move */
    }
}

/* Two equal rows with two equal columns of 2^-532: the roots are the line
 * x0 + x1 = 2, J is singular, and J^T J = 2^-1063 [[1, 1], [1, 1]] is
 * subnormal (2048 units of 2^-1074 in each entry). */
static int f_subnormal_normal_eq(double th, const double *x, double *f,
                                 double *J)
{
    (void)th;
    const double c = 0x1p-532;
    f[0] = f[1] = c * (x[0] + x[1] - 2.0);
    if (J)
        J[0] = J[1] = J[2] = J[3] = c;
    return 0;
}

/* Newton's fallback goes on to the next damping when the Cholesky of
 * J^T J + mu D fails for one.  With finite J of normal size that cannot
 * happen: D >= diag(J^T J) and mu >= 1e-4 keep the scaled matrix's least
 * eigenvalue near 1e-4, far above the rounding of forming and factoring
 * it (Higham, Accuracy and Stability, thm 10.7).  It does happen when
 * J^T J is subnormal, where rounding is absolute: here mu = 1e-4 adds 0.2
 * of a unit to 2048 (rounds to nothing) and the rounded L_10^2 leaves no
 * positive pivot, while mu = 1e-3 adds 2 units and factors.  Its step,
 * 2 / (2 + mu) (1, 1) = 0.9995 (1, 1) in exact arithmetic and (0.99902,
 * 1) as rounded in subnormals, lands within 1e-3 of the root line and
 * lowers the merit, so the fallback must take it (ftol 1e-300 keeps the
 * residual, 1.5e-160 at x = 0, above the tolerance).  (Guards the
 * fallback's `continue`: a `break` there returns no step, and x stays
 * at 0.  It needs IEEE 754's gradual underflow, the default: a build that
 * flushed subnormals to zero would see J^T J = 0 and no step at all.) */
static void newton_fallback_tries_the_next_damping_when_one_fails(void **state)
{
    (void)state;
    toy t = {.n = 2, .f = f_subnormal_normal_eq};
    ko_model_class c = toy_class(2);
    ko_model m = {&c, &t};
    double x[2] = {0.0, 0.0}, w[2] = {1, 1};
    double lb[2] = {-1e9, -1e9}, ub[2] = {1e9, 1e9};
    ko_solver_opts o;
    const ko_solver_opts in = {.ftol = 1e-300};
    assert_int_equal(ko_solver_opts_resolve(&in, &o), KO_OK);
    ko_solve_info info;
    assert_int_equal(ko_newton_solve(&m, 0, 1, w, lb, ub, x, &o, &info), KO_OK);
    const double step = 2.0 / (2.0 + 1e-3);
    assert_true(fabs(x[0] - step) < 1e-3 && fabs(x[1] - step) < 1e-3);
    assert_true(fabs(x[0] + x[1] - 2.0) < 1e-3);
    assert_true(info.residual < 1e-2 * 0x1p-531); /* from 2^-531 at x = 0 */
}

/* ---------------------------------------------------------------- sweeps */

/* x = cbrt(theta + 1) - 1: a smooth path; the predictor should make every
 * frame cheap. */
static int f_path(double th, const double *x, double *f, double *J)
{
    f[0] = (x[0] + 1.0) * (x[0] + 1.0) * (x[0] + 1.0) - (th + 1.0);
    if (J)
        J[0] = 3.0 * (x[0] + 1.0) * (x[0] + 1.0);
    return 0;
}

/* Root x = theta/10, but the residual is undefined more than 0.3 away from
 * it: only short flexion steps can follow it. */
static int f_short_reach(double th, const double *x, double *f, double *J)
{
    double r = th / 10.0;
    if (fabs(x[0] - r) > 0.3)
        return 1;
    f[0] = x[0] - r + 0.1 * (x[0] - r) * (x[0] - r);
    if (J)
        J[0] = 1.0 + 0.2 * (x[0] - r);
    return 0;
}

/* Root sqrt(50 - theta) for theta <= 50, none beyond. */
static int f_ends(double th, const double *x, double *f, double *J)
{
    f[0] = x[0] * x[0] - (50.0 - th);
    if (J)
        J[0] = 2.0 * x[0];
    return 0;
}

static void sweep_follows_a_smooth_path_with_few_iterations(void **state)
{
    (void)state;
    toy t = {.n = 1, .f = f_path, .lb = {-1e9}, .ub = {1e9}};
    ko_model_class c = toy_class(1);
    ko_model m = {&c, &t};
    enum { N = 101 };
    double th[N], x0[1] = {0.1}, w[1] = {1};
    ko_frame fr[N];
    ko_sweep_stats st;
    for (int i = 0; i < N; i++)
        th[i] = 0.5 * i;
    assert_int_equal(ko_sweep_run(&m, th, NULL, 1.0, N, x0, w, NULL, fr, &st),
                     KO_OK);
    assert_int_equal(st.nconverged, N);
    assert_int_equal(st.first_failed, N);
    for (int i = 0; i < N; i++) {
        assert_true(fabs(fr[i].x[0] - (cbrt(th[i] + 1.0) - 1.0)) < 1e-9);
        assert_true(fabs(fr[i].out[0] - 2.0 * fr[i].x[0]) < 1e-15);
        assert_true(fr[i].converged == 1 && fr[i].reason == KO_REASON_OK);
    }
    /* a warm start with a predictor: about two iterations a frame */
    assert_true(st.iterations <= 3 * N);
}

/* x_j = (j + 1) q(theta), q a quartic, as the residual x_j - (j + 1) q:
 * a Newton step lands on the root to rounding, so five evenly spaced
 * states predict the next frame to within rounding too (the quartic's
 * binomial weights are exact), far inside the tolerance: from the sixth
 * frame on no frame needs an iteration.  A predictor that read a stale or
 * misplaced state would be off by about the path's change a step (0.01
 * and more) and need one. */
static double quartic_path(double th)
{
    return (th * th * th * th - 3.0 * th * th * th + 2.0 * th * th + th) / 64.0;
}
static int f_quartic(double th, const double *x, double *f, double *J)
{
    for (int j = 0; j < 3; j++) {
        f[j] = x[j] - (j + 1) * quartic_path(th);
        for (int i = 0; J && i < 3; i++)
            J[j * 3 + i] = i == j ? 1.0 : 0.0;
    }
    return 0;
}

static void
sweep_predicts_a_quartic_path_from_its_last_five_states(void **state)
{
    (void)state;
    toy t = {.n = 3, .f = f_quartic};
    for (int j = 0; j < 3; j++)
        t.lb[j] = -1e9, t.ub[j] = 1e9;
    ko_model_class c = toy_class(3);
    ko_model m = {&c, &t};
    /* the predictor keeps its states in a buffer that is moved down every
     * few frames: sweeps of every length from 1 to 40 frames cross every
     * position of it, and each sweep starts afresh */
    enum { N = 40 };
    double th[N], x0[3] = {0.1, 0.2, 0.3}, w[3] = {1, 1, 1};
    for (int i = 0; i < N; i++)
        th[i] = i;
    for (size_t n = 1; n <= N; n++) {
        ko_frame fr[N];
        ko_sweep_stats st;
        assert_int_equal(
            ko_sweep_run(&m, th, NULL, 1.0, n, x0, w, NULL, fr, &st), KO_OK);
        assert_int_equal(st.nconverged, n);
        for (size_t i = 0; i < n; i++) {
            for (int j = 0; j < 3; j++)
                assert_true(fabs(fr[i].x[j] - (j + 1) * quartic_path(th[i])) <=
                            1e-9 * (1.0 + fabs(fr[i].x[j])));
            if (i >= 5)
                assert_int_equal(fr[i].iterations, 0); /* the guess held */
        }
    }
}

static void sweep_halves_the_flexion_step_when_a_frame_fails(void **state)
{
    (void)state;
    toy t = {.n = 1, .f = f_short_reach, .lb = {-1e9}, .ub = {1e9}};
    ko_model_class c = toy_class(1);
    ko_model m = {&c, &t};
    /* steps of 10 deg move the root by 1.0, far beyond the reach of 0.3 */
    double th[4] = {0, 10, 20, 30}, x0[1] = {0}, w[1] = {1};
    ko_frame fr[4];
    ko_sweep_stats st;
    assert_int_equal(ko_sweep_run(&m, th, NULL, 1.0, 4, x0, w, NULL, fr, &st),
                     KO_OK);
    assert_int_equal(st.nconverged, 4);
    assert_true(st.halvings > 0);
    for (int i = 0; i < 4; i++)
        assert_true(fabs(fr[i].x[0] - th[i] / 10.0) < 1e-9);
}

static void
sweep_writes_and_flags_every_frame_past_the_end_of_a_solution(void **state)
{
    (void)state;
    toy t = {.n = 1, .f = f_ends, .lb = {-1e9}, .ub = {1e9}};
    ko_model_class c = toy_class(1);
    ko_model m = {&c, &t};
    enum { N = 91 };
    double th[N], x0[1] = {7}, w[1] = {1};
    ko_frame fr[N];
    ko_sweep_stats st;
    for (int i = 0; i < N; i++)
        th[i] = i;
    assert_int_equal(ko_sweep_run(&m, th, NULL, 1.0, N, x0, w, NULL, fr, &st),
                     KO_OK);
    /* theta = 50 has the double root x = 0, which Newton approaches
     * linearly: it may or may not reach the tolerance; beyond 50 there is
     * no root at all. */
    assert_true(st.first_failed == 50 || st.first_failed == 51);
    assert_int_equal(st.nconverged, st.first_failed);
    for (int i = 0; i < N; i++) {
        assert_true(fr[i].theta == th[i]);
        if (i < 50) {
            assert_true(fr[i].converged);
            assert_true(fabs(fr[i].x[0] - sqrt(50.0 - i)) < 1e-8);
        } else if (i > 50) {
            assert_false(fr[i].converged);
            assert_int_not_equal(fr[i].reason, KO_REASON_OK);
        }
    }
}

int main(void)
{
    const struct CMUnitTest tests[] = {
        cmocka_unit_test(newton_finds_known_roots),
        cmocka_unit_test(lm_finds_known_roots),
        cmocka_unit_test(newton_solves_a_linear_system_in_one_step),
        cmocka_unit_test(weights_change_the_test_not_the_root),
        cmocka_unit_test(newton_tells_a_nonfinite_jacobian_from_a_large_one),
        cmocka_unit_test(
            solvers_report_a_root_outside_the_box_with_its_bound_reason),
        cmocka_unit_test(solvers_fail_cleanly_without_a_root),
        cmocka_unit_test(solver_options_fill_defaults_and_reject_bad_values),
        cmocka_unit_test(lm_dampings_reuse_the_normal_equations_bit_for_bit),
        cmocka_unit_test(
            lm_damping_floor_steps_past_an_unknown_the_residual_ignores),
        cmocka_unit_test(newton_fallback_tries_the_next_damping_when_one_fails),
        cmocka_unit_test(sweep_follows_a_smooth_path_with_few_iterations),
        cmocka_unit_test(
            sweep_predicts_a_quartic_path_from_its_last_five_states),
        cmocka_unit_test(sweep_halves_the_flexion_step_when_a_frame_fails),
        cmocka_unit_test(
            sweep_writes_and_flags_every_frame_past_the_end_of_a_solution),
    };
    return cmocka_run_group_tests(tests, NULL, NULL);
}
