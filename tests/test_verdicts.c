/*
 * test_verdicts.c - which designs are declared infeasible, and why: the
 * first assembly that finds a root when one exists, folds of the
 * equilibrium branch named with their angle, convergence that does not
 * depend on the size of the load, and honest failure counts.
 *
 * The reference values of the two bulged-trochlea designs come from an
 * independent SciPy implementation of the thesis appendix equations
 * (reported with kneeopt issue 8): first frame Fr 331.54 N, tp 3.0807,
 * tf 13.4323; ma_eff_mean 3.99942 cm, Fr_max 1177.12 N for the first,
 * ma_eff_mean 4.02038 cm, Fr_max 1162.24 N for the second.
 */
#include <setjmp.h>
#include <stdarg.h>
#include <stddef.h>
#include <stdint.h>
#include <cmocka.h>

#include <math.h>

#include "kneeopt/design.h"
#include "kneeopt/hinged.h"
#include "kneeopt/spline.h"
#include "kneeopt/status.h"
#include "solve/lu.h"
#include "support/cli_run.h"

#define DESIGN KO_SOURCE_DIR "/problems/hinge_design.yaml"

static char tmpdir[256];

static int setup(void **state)
{
    (void)state;
    make_tmpdir(tmpdir, sizeof tmpdir);
    return tmpdir[0] ? 0 : -1;
}

static int teardown(void **state)
{
    (void)state;
    return remove_tmpdir(tmpdir);
}

/* Field `col` of CSV line `line` as a double (NaN when empty). */
static double field(const char *line, int col)
{
    for (int i = 0; i < col; i++)
        line = strchr(line, ',') + 1;
    if (*line == ',' || *line == '\n' || *line == '\0')
        return NAN;
    return strtod(line, NULL);
}

/* Field `col` of line `line` as a string in buf. */
static const char *sfield(const char *line, int col, char *buf, size_t len)
{
    for (int i = 0; i < col; i++)
        line = strchr(line, ',') + 1;
    size_t n = strcspn(line, ",\n");
    if (n >= len)
        n = len - 1;
    memcpy(buf, line, n);
    buf[n] = '\0';
    return buf;
}

/* Design values of issue 8 (from evaluations.csv of a 20,000-design
 * Sobol search): the warm start and the initial guess both stalled at
 * the first frame. */
static const char *const bulged[2][5] = {
    {"hinge.x=3.323898979276419", "hinge.y=5.868496453389525",
     "ligament.length=7.14554222994484", "shape.distal=-0.07981760803610087",
     "shape.trochlea=0.0780896380916238"},
    {"hinge.x=3.490708061307669", "hinge.y=5.662624871358275",
     "ligament.length=6.9053017514292145",
     "shape.distal=-0.05976877991110087",
     "shape.trochlea=0.07831424746662378"}};

static cli_result evaluate_bulged(int i, const char *curves)
{
    const char *const *b = bulged[i];
    return cli_run("evaluate", DESIGN, "--set", b[0], "--set", b[1], "--set",
                   b[2], "--set", b[3], "--set", b[4], "--curves", curves, NULL);
}

static void bulged_trochleas_are_assembled_by_homotopy(void **state)
{
    (void)state;
    static const double ma[2] = {3.99942, 4.02038}, fr[2] = {1177.12, 1162.24};
    char curves[300], buf[64];
    snprintf(curves, sizeof curves, "%s/curves.csv", tmpdir);
    for (int i = 0; i < 2; i++) {
        cli_result e = evaluate_bulged(i, curves);
        assert_int_equal(e.status, 0);
        const char *row = strchr(e.out, '\n') + 1;
        assert_string_equal(
            sfield(row, csv_column(e.out, "assembly"), buf, sizeof buf),
            "homotopy");
        assert_true(field(row, csv_column(e.out, "feasible")) == 1.0);
        assert_true(field(row, csv_column(e.out, "frames_converged")) == 451);
        /* the reference has 6 significant digits */
        assert_true(fabs(field(row, csv_column(e.out, "ma_eff_mean")) - ma[i]) <
                    6e-6);
        assert_true(fabs(field(row, csv_column(e.out, "Fr_max")) - fr[i]) <
                    6e-3);
        cli_free(&e);
        if (i == 0) {
            char *c = slurp_file(curves);
            assert_non_null(c);
            const char *r0 = strchr(c, '\n') + 1;
            assert_true(fabs(field(r0, csv_column(c, "theta")) - 0.0) == 0.0);
            assert_true(fabs(field(r0, csv_column(c, "Fr")) - 331.54) < 6e-3);
            assert_true(fabs(field(r0, csv_column(c, "tp")) - 3.0807) < 6e-5);
            assert_true(fabs(field(r0, csv_column(c, "tf")) - 13.4323) < 6e-5);
            free(c);
        }
    }
}

/* A design of a 100,000-design Sobol search whose homotopy path (steps
 * s = 1/8, 3/8, 5/8, 7/8) fails the step to s = 1, then reaches 15/16
 * and from there s = 1.  The halved step after the first failure still
 * ends at 1, the same solve as the one that failed, and is not run
 * again; the solve at 1 from 15/16 is a new one and must run.  The root
 * it finds lies on a branch that folds before the third frame. */
static void a_homotopy_reaches_its_end_after_failing_there_once(void **state)
{
    (void)state;
    cli_result e = cli_run(
        "evaluate", DESIGN, "--set", "hinge.x=2.9763037644326689", "--set",
        "hinge.y=5.8635526057332754", "--set",
        "ligament.length=7.2848671811167147", "--set",
        "shape.distal=-0.045432842411100863", "--set",
        "shape.trochlea=0.057962684966623781", NULL);
    assert_int_equal(e.status, 1);
    char buf[64];
    const char *row = strchr(e.out, '\n') + 1;
    assert_string_equal(
        sfield(row, csv_column(e.out, "assembly"), buf, sizeof buf),
        "homotopy");
    assert_string_equal(
        sfield(row, csv_column(e.out, "reason"), buf, sizeof buf),
        "branch_jump");
    assert_true(field(row, csv_column(e.out, "frames_converged")) == 2);
    cli_free(&e);
}

static void a_stopped_sweep_counts_failed_and_unreached_frames(void **state)
{
    (void)state;
    /* the patella runs off its surface at 89 deg: 445 frames converge,
     * the frame at 89 deg fails, the 5 after it are never tried */
    cli_result e = cli_run("evaluate", DESIGN, "--set", "hinge.x=3.95", "--set",
                           "hinge.y=6.5", NULL);
    assert_int_equal(e.status, 1);
    const char *row = strchr(e.out, '\n') + 1;
    assert_true(field(row, csv_column(e.out, "frames_converged")) == 445);
    assert_true(field(row, csv_column(e.out, "frames_failed")) == -1);
    assert_true(field(row, csv_column(e.out, "frames_not_reached")) == 5);
    /* margins over part of the range are not reported as if they held */
    assert_true(isnan(field(row, csv_column(e.out, "tp_margin"))));
    assert_true(isnan(field(row, csv_column(e.out, "tf_margin"))));
    assert_true(isnan(field(row, csv_column(e.out, "alpha_margin"))));
    /* the curvature margin does not depend on the sweep */
    assert_true(field(row, csv_column(e.out, "curvature_margin")) == 0);
    cli_free(&e);
}

/* A design of a 20,000-design Sobol search whose sweep stalled at
 * 9.8 deg: a dented trochlea.  Issue 8 found such stalls to be folds. */
static const char *const folding[5] = {
    "hinge.x=2.992661186307669", "hinge.y=5.660671746358275",
    "ligament.length=6.969559563929215", "shape.distal=-0.004456279911100869",
    "shape.trochlea=-0.055123252533376216"};
static const double folding_v[5] = {2.992661186307669, 5.660671746358275,
                                    6.969559563929215, -0.004456279911100869,
                                    -0.055123252533376216};

static double det_weighted(const ko_model *m, double th, double fq,
                           const double *w, const double *x)
{
    double f[KO_MAX_X], J[KO_MAX_X * KO_MAX_X], dinv[KO_MAX_X], amax = 0.0;
    int piv[KO_MAX_X], n = m->cls->nx;
    assert_int_equal(ko_model_residual(m, th, fq, x, f, J), 0);
    for (int i = 0; i < n * n; i++) {
        J[i] *= w[i / n];
        amax = fmax(amax, fabs(J[i]));
    }
    if (lu_factor(n, J, piv, dinv, amax))
        return 0.0;
    double d = 1.0;
    for (int k = 0; k < n; k++)
        d *= (piv[k] != k ? -1.0 : 1.0) / dinv[k];
    return d;
}

static void a_fold_is_named_with_its_angle(void **state)
{
    (void)state;
    cli_result e = cli_run("evaluate", DESIGN, "--set", folding[0], "--set",
                           folding[1], "--set", folding[2], "--set", folding[3],
                           "--set", folding[4], NULL);
    assert_int_equal(e.status, 1);
    const char *row = strchr(e.out, '\n') + 1;
    char buf[64];
    assert_string_equal(
        sfield(row, csv_column(e.out, "reason"), buf, sizeof buf),
        "branch_jump");
    const char *at = strstr(row, "folds at theta = ");
    assert_non_null(at);
    const double fold = strtod(at + strlen("folds at theta = "), NULL);
    assert_true(fold > 9.6 && fold < 9.8);
    cli_free(&e);

    /* Independently of the sweep's continuation: follow the branch in
     * plain Newton steps of 1e-4 deg from 9.6 deg.  At a fold (a
     * quadratic limit point) det J_x vanishes like sqrt(theta* - theta):
     * at 1e-3 deg from the fold it is sqrt(1/10) of its value at 1e-2
     * deg.  Beyond the fold Newton finds no root near the branch. */
    ko_problem *p = NULL;
    char err[512];
    assert_int_equal(ko_problem_load(DESIGN, NULL, 0, &p, err, sizeof err),
                     KO_OK);
    assert_int_equal(ko_design_prepare(p, NULL, err, sizeof err), KO_OK);
    ko_model *m = NULL;
    double fq;
    assert_int_equal(
        ko_design_model(p, folding_v, &m, &fq, err, sizeof err), KO_OK);
    double lb[KO_MAX_X], ub[KO_MAX_X], th[49], x[KO_MAX_X];
    ko_frame fr[49];
    ko_solver_opts so = {0};
    ko_solver_opts_resolve(&p->solver, &so);
    m->cls->bounds(m->self, lb, ub);
    for (int k = 0; k < 49; k++)
        th[k] = 0.2 * k; /* 0 .. 9.6 deg */
    assert_int_equal(ko_sweep_run(m, th, NULL, fq, 49, p->design->x0_warm,
                                  p->weights, &so, fr, NULL),
                     KO_OK);
    assert_true(fr[48].converged);
    memcpy(x, fr[48].x, sizeof x);
    double t = 9.6, d2 = NAN, d3 = NAN;
    ko_solve_info info;
    for (;;) {
        double next = fmin(t + 1e-4, fold - 1e-3);
        if (next <= t)
            break;
        t = next;
        assert_int_equal(
            ko_newton_solve(m, t, fq, p->weights, lb, ub, x, &so, &info),
            KO_OK);
        assert_true(info.converged);
        if (isnan(d2) && t >= fold - 1e-2)
            d2 = det_weighted(m, t, fq, p->weights, x);
    }
    d3 = det_weighted(m, t, fq, p->weights, x);
    const double ratio = d3 / d2;
    fprintf(stderr, "det ratio %.4f (sqrt 0.1 = 0.3162)\n", ratio);
    assert_true(ratio > 0.8 * sqrt(0.1) && ratio < 1.2 * sqrt(0.1));
    double xb[KO_MAX_X];
    memcpy(xb, x, sizeof xb);
    assert_int_equal(ko_newton_solve(m, fold + 1e-3, fq, p->weights, lb, ub,
                                     x, &so, &info),
                     KO_OK);
    assert_true(!info.converged || fabs(x[2] - xb[2]) > 0.1);
    ko_model_destroy(m);
    ko_problem_destroy(p);
}

static void an_allowed_fold_jumps_to_the_other_branch(void **state)
{
    (void)state;
    char *text = slurp_file(DESIGN), path[300], curves[300];
    int line;
    char *t = edit_line(text, "    curvature_sign: true",
                        "+    branch_jump: allowed", &line);
    assert_true(line > 0);
    snprintf(path, sizeof path, "%s/allowed.yaml", tmpdir);
    snprintf(curves, sizeof curves, "%s/allowed.csv", tmpdir);
    /* the base file is found beside the design file */
    char base[300], *bt = slurp_file(KO_SOURCE_DIR "/problems/hinged_thesis.yaml");
    snprintf(base, sizeof base, "%s/hinged_thesis.yaml", tmpdir);
    write_file(base, bt);
    write_file(path, t);
    cli_result e = cli_run("evaluate", path, "--set", folding[0], "--set",
                           folding[1], "--set", folding[2], "--set", folding[3],
                           "--set", folding[4], "--curves", curves, NULL);
    assert_int_equal(e.status, 0);
    assert_non_null(strstr(e.out, "patella jumps to another branch"));
    cli_free(&e);
    /* the frame at 9.8 deg is on the other branch: the patella's contact
     * point jumps back along its surface by about half an interval */
    char *c = slurp_file(curves);
    int cr = csv_column(c, "reason"), ctp = csv_column(c, "tp"),
        cf = csv_column(c, "fold_theta"), ci = csv_column(c, "iterations"),
        jumps = 0;
    double tp_prev = NAN;
    char buf[64];
    for (const char *l = strchr(c, '\n') + 1; *l; l = strchr(l, '\n') + 1) {
        if (!strcmp(sfield(l, cr, buf, sizeof buf), "branch_jump")) {
            jumps++;
            assert_true(fabs(field(l, 0) - 9.8) < 1e-9);
            assert_true(field(l, cf) > 9.6 && field(l, cf) < 9.8);
            assert_true(tp_prev - field(l, ctp) > 0.4);
            /* the frame's work: the arclength path and the jump's starts
             * (ten at most, each bounded), never a stray count */
            assert_true(field(l, ci) >= 1 && field(l, ci) < 5000);
        } else {
            assert_string_equal(buf, "ok");
            assert_true(isnan(field(l, cf)));
        }
        tp_prev = field(l, ctp);
    }
    assert_int_equal(jumps, 1);
    free(c);
    free(t);
    free(bt);
    free(text);
}

/* A design that an earlier kneeopt called feasible (ma_eff_mean and
 * Fr_max reported, every frame converged at 0.2 deg steps): Newton
 * stepped from 11.2 to 11.4 deg across a fold onto another branch (tp
 * 4.02 -> 3.61).  In 0.01 deg steps the fold is plain; both must name
 * it at the same angle. */
static void a_fold_crossed_in_one_step_is_found(void **state)
{
    (void)state;
    /* 0.2 deg (the problem's), 2 deg (the arclength steps must not hop
     * the fold's narrow gap to the next branch either), 0.01 deg */
    static const char *const steps[3] = {"flexion.step=0.2", "flexion.step=2",
                                         "flexion.step=0.01"};
    double at[3];
    for (int pass = 0; pass < 3; pass++) {
        cli_result e = cli_run(
            "evaluate", DESIGN, "--set", "hinge.x=3.251450248807669", "--set",
            "hinge.y=5.688992058858275", "--set",
            "ligament.length=7.049540032679214", "--set",
            "shape.distal=-0.07992502991110087", "--set",
            "shape.trochlea=-0.05402950253337622", "--set",
            steps[pass], NULL);
        assert_int_equal(e.status, 1);
        const char *f = strstr(e.out, "folds at theta = ");
        assert_non_null(f);
        at[pass] = strtod(f + strlen("folds at theta = "), NULL);
        cli_free(&e);
    }
    assert_true(at[0] > 11.2 && at[0] < 11.4);
    assert_true(fabs(at[0] - at[2]) < 1e-3);
    assert_true(fabs(at[1] - at[2]) < 1e-3);
}

/* A sweep of design v of hinge_design.yaml from the warm start, over
 * 0 .. 90 deg in steps of `step`: frames into fr (caller's, n of them),
 * totals into *st. */
static void sweep_design_at(const double *v, const double *th, size_t n,
                            ko_frame *fr, ko_sweep_stats *st);

static void sweep_design(const double *v, double step, size_t n, ko_frame *fr,
                         ko_sweep_stats *st)
{
    double *th = malloc(n * sizeof *th);
    assert_non_null(th);
    for (size_t k = 0; k < n; k++)
        th[k] = step * (double)k;
    sweep_design_at(v, th, n, fr, st);
    free(th);
}

/* The same over the caller's flexion angles th (n of them). */
static void sweep_design_at(const double *v, const double *th, size_t n,
                            ko_frame *fr, ko_sweep_stats *st)
{
    ko_problem *p = NULL;
    char err[512];
    assert_int_equal(ko_problem_load(DESIGN, NULL, 0, &p, err, sizeof err),
                     KO_OK);
    assert_int_equal(ko_design_prepare(p, NULL, err, sizeof err), KO_OK);
    ko_model *m = NULL;
    double fq;
    assert_int_equal(ko_design_model(p, v, &m, &fq, err, sizeof err), KO_OK);
    ko_solver_opts so = p->solver;
    so.stop_on_failure = 1; /* as a design's evaluation sweeps */
    assert_int_equal(ko_sweep_run(m, th, NULL, fq, n, p->design->x0_warm,
                                  p->weights, &so, fr, st),
                     KO_OK);
    ko_model_destroy(m);
    ko_problem_destroy(p);
}

/* Sobol design 1 of the search (seed 1), feasible: its 0.2 deg sweep
 * raises off-branch alarms where an unknown's change grows quickly (a
 * force near its turning point) but no fold is near.  Every alarm must
 * be answered by the midpoint check alone (one Newton solve and one
 * slope, about two frames' work): no arclength follow (some 40 frames'
 * work each).  That the alarms were false is shown
 * independently: a sweep in steps of a tenth (0.02 deg) has no fold and
 * meets the 0.2 deg frames at the same roots (1e-6 relative, the
 * sweep's own test of "the same root"; Newton's tolerance puts both
 * within about 1e-9). */
static void a_false_alarm_is_confirmed_without_a_follow(void **state)
{
    (void)state;
    static const double v[5] = {3.2739111863076689, 6.0669217463582754,
                                6.7726845639292144, -0.069456279911100871,
                                -0.050123252533376218};
    enum { N = 451, R = 10 };
    ko_frame *coarse = calloc(N, sizeof *coarse);
    ko_frame *fine = calloc((N - 1) * R + 1, sizeof *fine);
    assert_non_null(coarse);
    assert_non_null(fine);
    ko_sweep_stats st, sf;
    sweep_design(v, 0.2, N, coarse, &st);
    fprintf(stderr, "0.2 deg: %d alarms, %d confirmed, %d follows\n",
            st.alarms, st.confirmed, st.follows);
    assert_int_equal(st.nconverged, N);
    assert_true(st.alarms >= 1);
    assert_int_equal(st.confirmed, st.alarms);
    assert_int_equal(st.follows, 0);
    assert_int_equal(st.folds, 0);
    sweep_design(v, 0.2 / R, (N - 1) * R + 1, fine, &sf);
    assert_int_equal(sf.nconverged, (N - 1) * R + 1);
    assert_int_equal(sf.folds, 0);
    for (size_t k = 0; k < N; k++)
        for (int i = 0; i < 7; i++)
            assert_true(fabs(coarse[k].x[i] - fine[k * R].x[i]) <=
                        1e-6 * (1.0 + fabs(fine[k * R].x[i])));
    free(coarse);
    free(fine);
}

/* The design of a_fold_crossed_in_one_step_is_found, whose 0.2 deg
 * Newton step from 11.2 to 11.4 deg converges across the fold onto
 * another branch: the midpoint check must not confirm that root.  The
 * fold is found through the off-branch alarm and a follow, at 0.2 deg and
 * at 2 deg (the midpoint 1 deg from either frame), at the angle a 0.01
 * deg sweep gives it (11.2-11.4 deg, to 1e-3 deg). */
static void a_fold_between_two_frames_is_not_confirmed(void **state)
{
    (void)state;
    static const double v[5] = {3.251450248807669, 5.688992058858275,
                                7.049540032679214, -0.07992502991110087,
                                -0.05402950253337622};
    static const double steps[3] = {0.2, 2.0, 0.01};
    double at[3];
    for (int pass = 0; pass < 3; pass++) {
        const size_t n = (size_t)lround(90.0 / steps[pass]) + 1;
        ko_frame *fr = calloc(n, sizeof *fr);
        assert_non_null(fr);
        ko_sweep_stats st;
        sweep_design(v, steps[pass], n, fr, &st);
        fprintf(stderr, "%g deg: %d alarms, %d confirmed, %d follows, fold %.6f\n",
                steps[pass], st.alarms, st.confirmed, st.follows,
                st.first_fold);
        assert_int_equal(st.folds, 1);
        assert_true(st.follows >= 1);
        at[pass] = st.first_fold;
        if (pass < 2) {
            /* found by the alarm at the frame past it */
            assert_true(st.alarms > st.confirmed);
            assert_true(fr[st.first_failed].reason == KO_REASON_FOLD);
        }
        free(fr);
    }
    assert_true(at[2] > 11.2 && at[2] < 11.4);
    assert_true(fabs(at[0] - at[2]) < 1e-3);
    assert_true(fabs(at[1] - at[2]) < 1e-3);
}

/* The same fold on an uneven flexion list (as a measured trial's, or an
 * API caller's): 0.2 deg steps to 9 deg, then 11, 11.05 and a 0.8 deg
 * step to 11.85 across the fold (11.2-11.4 deg, a 0.01 deg sweep's,
 * checked above).  The midpoint's allowance for the history's curvature
 * once came from the plain second difference of the last three states,
 * which over steps of 2 and 0.05 deg holds a first-derivative term of
 * several times the step's change: the chord test passed whatever the
 * midpoint, the slope alone (0.23 of the change, within its quarter)
 * confirmed Newton's root beyond the fold and the sweep ran on to 90 deg
 * on the other branch.  The fold must be found, at the 0.01 deg sweep's
 * angle (1e-3 deg, as above). */
static void a_fold_on_an_uneven_flexion_list_is_not_confirmed(void **state)
{
    (void)state;
    static const double v[5] = {3.251450248807669, 5.688992058858275,
                                7.049540032679214, -0.07992502991110087,
                                -0.05402950253337622};
    double th[600];
    size_t n = 0;
    for (int k = 0; k <= 45; k++)
        th[n++] = 0.2 * k; /* 0 .. 9 deg */
    th[n++] = 11.0;
    th[n++] = 11.05;
    th[n++] = 11.85;
    for (int k = 1; 11.85 + 0.2 * k <= 90.0; k++)
        th[n++] = 11.85 + 0.2 * k;
    ko_frame *fr = calloc(n, sizeof *fr);
    assert_non_null(fr);
    ko_sweep_stats st;
    sweep_design_at(v, th, n, fr, &st);
    fprintf(stderr,
            "uneven: %d alarms, %d confirmed, %d follows, fold %.6f\n",
            st.alarms, st.confirmed, st.follows, st.first_fold);
    assert_int_equal(st.folds, 1);
    assert_true(st.first_failed == 48); /* the frame at 11.85 deg */
    assert_true(fr[48].reason == KO_REASON_FOLD);
    enum { NF = 9001 };
    ko_frame *fine = calloc(NF, sizeof *fine);
    assert_non_null(fine);
    ko_sweep_stats sf;
    sweep_design(v, 0.01, NF, fine, &sf);
    assert_int_equal(sf.folds, 1);
    assert_true(fabs(st.first_fold - sf.first_fold) < 1e-3);
    free(fine);
    free(fr);
}

/* Design 673 of a Sobol search of hinge_design.yaml with --seed 9: its
 * 0.2 deg sweep folds at 12.68 deg, and Newton's 12.6 -> 12.8 deg step
 * lands on the other branch with its midpoint 0.23 of the step's change
 * off the chord beyond the curvature allowance (the largest over the
 * unknowns) and the slope times the step within 0.16 of the change.  The
 * chord test's 1/16 rejects it; at 1/4 (a looser variant,
 * docs/verdicts.md) the root was confirmed and the design came out
 * feasible (ok, 451 frames) instead of branch_jump.  So this fold guards
 * the threshold: it must be named at the frame past it, at the angle a
 * 0.01 deg sweep gives (1e-3 deg). */
static void a_fold_near_the_chord_threshold_is_not_confirmed(void **state)
{
    (void)state;
    static const double v[5] = {3.2934664588421585, 5.759123895084485,
                                7.220462849759497, -0.03583881329745054,
                                -0.05232771448791027};
    enum { N = 451, NF = 9001 };
    ko_frame *fr = calloc(N, sizeof *fr);
    ko_frame *fine = calloc(NF, sizeof *fine);
    assert_non_null(fr);
    assert_non_null(fine);
    ko_sweep_stats st, sf;
    sweep_design(v, 0.2, N, fr, &st);
    fprintf(stderr,
            "0.2 deg: %d alarms, %d confirmed, %d follows, fold %.6f\n",
            st.alarms, st.confirmed, st.follows, st.first_fold);
    assert_int_equal(st.folds, 1);
    assert_int_equal(st.first_failed, 64); /* the frame at 12.8 deg */
    assert_true(fr[64].reason == KO_REASON_FOLD);
    sweep_design(v, 0.01, NF, fine, &sf);
    assert_int_equal(sf.folds, 1);
    assert_true(sf.first_fold > 12.6 && sf.first_fold < 12.8);
    assert_true(fabs(st.first_fold - sf.first_fold) < 1e-3);
    free(fine);
    free(fr);
}

/* The overlap check on the thesis implant: a solved state touches at the
 * contact point only (overlap 0 at every 5th frame); pushed by delta
 * into the femur along the femoral normal at the contact point, the
 * patella overlaps by delta there. */
static void overlap_is_zero_at_contact_and_delta_when_pushed(void **state)
{
    (void)state;
    ko_problem *p = NULL;
    ko_model *m = NULL;
    char err[512];
    assert_int_equal(ko_problem_load(KO_SOURCE_DIR "/problems/hinged_thesis.yaml",
                                     NULL, 0, &p, err, sizeof err),
                     KO_OK);
    assert_int_equal(ko_problem_model(p, &m, err, sizeof err), KO_OK);
    assert_non_null(m->cls->penetration);
    ko_frame *fr = calloc(p->nframes, sizeof *fr);
    assert_int_equal(ko_sweep_run(m, p->theta, NULL, p->fq, p->nframes, p->x0,
                                  p->weights, &p->solver, fr, NULL),
                     KO_OK);
    const ko_hinged_params *hp = p->params;
    ko_spline *fem = NULL;
    assert_int_equal(ko_spline_create(hp->femur, hp->n_femur, &fem), KO_OK);
    for (size_t k = 0; k < p->nframes; k += 5) {
        assert_true(fr[k].converged);
        ko_frame_ctx ctx;
        assert_int_equal(ko_model_frame(m, fr[k].theta, fr[k].fq, &ctx), 0);
        double x[KO_MAX_X];
        memcpy(x, fr[k].x, sizeof x);
        assert_true(m->cls->penetration(m->self, &ctx, x) < 1e-9);
        /* the femoral normal at the contact point, tibial frame:
         * R(theta) (-F1y, F1x) / |F1| with R(a) = [c s; -s c] */
        double F[2], F1[2];
        ko_spline_eval(fem, x[KO_HX_TF], F, F1, NULL);
        const double c = cos(fr[k].theta * 3.14159265358979323846 / 180.0),
                     s = sin(fr[k].theta * 3.14159265358979323846 / 180.0), g = hypot(F1[0], F1[1]);
        const double nf[2] = {(c * -F1[1] + s * F1[0]) / g,
                              (-s * -F1[1] + c * F1[0]) / g};
        const double delta = 0.01;
        x[KO_HX_TX] -= delta * nf[0];
        x[KO_HX_TY] -= delta * nf[1];
        double pen = m->cls->penetration(m->self, &ctx, x);
        /* convex against convex: the contact point is the deepest; the
         * check's parabola through the samples around it finds it to a
         * fraction of a per cent (the samples alone fall 12 % short) */
        assert_true(pen > 0.995 * delta && pen <= 1.001 * delta);
    }
    ko_spline_destroy(fem);
    free(fr);
    ko_model_destroy(m);
    ko_problem_destroy(p);
    /* and a design reports the margin: the tolerance less the overlap */
    cli_result e = cli_run("evaluate", DESIGN, NULL);
    assert_int_equal(e.status, 0);
    const char *row = strchr(e.out, '\n') + 1;
    assert_true(fabs(field(row, csv_column(e.out, "overlap_margin")) - 0.001) <
                1e-9);
    cli_free(&e);
}

/* Column `name` of every row of a sweep CSV, into v (at most nmax). */
static int column_values(const char *csv, const char *name, double *v,
                         int nmax)
{
    int c = csv_column(csv, name), n = 0;
    assert_true(c >= 0);
    for (const char *l = strchr(csv, '\n') + 1; *l && n < nmax;
         l = strchr(l, '\n') + 1)
        v[n++] = field(l, c);
    return n;
}

/* Both models are linear in their forces and Fq together: a sweep at any
 * load has the same geometry, and its forces in proportion.  The sweep
 * CSV has 12 significant digits; 1e-9 relative is the test's claim. */
static void the_load_does_not_change_the_geometry(const char *problem,
                                                  const char *const *geo,
                                                  const char *const *forces,
                                                  double fq_file)
{
    enum { NMAX = 1000 };
    static const char *const loads[] = {
        "quadriceps.force=1e-30", "quadriceps.force=1e-6",
        "quadriceps.force=1e-3",  "quadriceps.force=1",
        "quadriceps.force=1e6",   "quadriceps.force=1e12"};
    static const double fqs[] = {1e-30, 1e-6, 1e-3, 1.0, 1e6, 1e12};
    double *ref = malloc(NMAX * sizeof *ref), *v = malloc(NMAX * sizeof *v);
    cli_result r = cli_run("sweep", problem, NULL);
    assert_int_equal(r.status, 0);
    for (int li = 0; li < 6; li++) {
        cli_result s = cli_run("sweep", problem, "--set", loads[li], NULL);
        assert_int_equal(s.status, 0);
        int nconv = column_values(s.out, "converged", v, NMAX);
        for (int k = 0; k < nconv; k++)
            assert_true(v[k] == 1.0);
        for (int pass = 0; pass < 2; pass++) {
            const char *const *cols = pass ? forces : geo;
            for (int c = 0; cols[c]; c++) {
                int n = column_values(r.out, cols[c], ref, NMAX);
                assert_int_equal(column_values(s.out, cols[c], v, NMAX), n);
                const double sc = pass ? fqs[li] / fq_file : 1.0;
                for (int k = 0; k < n; k++) {
                    double want = ref[k] * sc;
                    if (fabs(v[k] - want) > 1e-9 * fmax(fabs(want), sc)) {
                        print_error("%s at %s, frame %d: %.12g, want %.12g\n",
                                    cols[c], loads[li], k, v[k], want);
                        fail();
                    }
                }
            }
        }
        cli_free(&s);
    }
    cli_free(&r);
    free(ref);
    free(v);
}

static void hinged_geometry_is_independent_of_the_load(void **state)
{
    (void)state;
    static const char *const geo[] = {"tp",     "tf",     "tx", "ty",
                                      "alpha",  "ma_pl",  "ma_eff",
                                      "ma_eff_thesis", "Fr_over_Fq", NULL};
    static const char *const forces[] = {"Fr", "Fpl", "Fq", NULL};
    the_load_does_not_change_the_geometry(
        KO_SOURCE_DIR "/problems/hinged_thesis.yaml", geo, forces, 1000.0);
}

static void natural_geometry_is_independent_of_the_load(void **state)
{
    (void)state;
    static const char *const geo[] = {"h",    "tx",     "ty",    "phi1",
                                      "phi2", "alpha",  "beta",  "ma_act",
                                      "ma_eff", "Fr_over_Fq", NULL};
    static const char *const forces[] = {"Fr", "Fpl", "Fq", NULL};
    the_load_does_not_change_the_geometry(
        KO_SOURCE_DIR "/problems/natural_yz.yaml", geo, forces, 250.0);
}

static void a_vanishing_load_is_refused(void **state)
{
    (void)state;
    static const char *const bad[] = {
        "quadriceps.force=0",   "quadriceps.force=1e-310",
        "quadriceps.force=-5",  "quadriceps.force=1e300",
        "quadriceps.force=nan", "quadriceps.force=inf",
        "quadriceps.force=abc", "quadriceps.force=1e-31"};
    for (int i = 0; i < 8; i++) {
        cli_result s = cli_run("sweep", KO_SOURCE_DIR "/problems/hinged_thesis.yaml",
                               "--set", bad[i], NULL);
        assert_int_equal(s.status, 2);
        assert_non_null(strstr(s.err, "quadriceps.force"));
        cli_free(&s);
    }
}

int main(void)
{
    const struct CMUnitTest tests[] = {
        cmocka_unit_test(bulged_trochleas_are_assembled_by_homotopy),
        cmocka_unit_test(a_homotopy_reaches_its_end_after_failing_there_once),
        cmocka_unit_test(a_stopped_sweep_counts_failed_and_unreached_frames),
        cmocka_unit_test(a_fold_is_named_with_its_angle),
        cmocka_unit_test(an_allowed_fold_jumps_to_the_other_branch),
        cmocka_unit_test(a_fold_crossed_in_one_step_is_found),
        cmocka_unit_test(a_false_alarm_is_confirmed_without_a_follow),
        cmocka_unit_test(a_fold_between_two_frames_is_not_confirmed),
        cmocka_unit_test(a_fold_on_an_uneven_flexion_list_is_not_confirmed),
        cmocka_unit_test(a_fold_near_the_chord_threshold_is_not_confirmed),
        cmocka_unit_test(overlap_is_zero_at_contact_and_delta_when_pushed),
        cmocka_unit_test(hinged_geometry_is_independent_of_the_load),
        cmocka_unit_test(natural_geometry_is_independent_of_the_load),
        cmocka_unit_test(a_vanishing_load_is_refused),
    };
    return cmocka_run_group_tests(tests, setup, teardown);
}
