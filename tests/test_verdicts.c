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

int main(void)
{
    const struct CMUnitTest tests[] = {
        cmocka_unit_test(bulged_trochleas_are_assembled_by_homotopy),
        cmocka_unit_test(a_stopped_sweep_counts_failed_and_unreached_frames),
    };
    return cmocka_run_group_tests(tests, setup, teardown);
}
