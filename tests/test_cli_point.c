/*
 * test_cli_point.c - every design can be looked at (issue 11, part 3):
 * `sweep` and `evaluate --plot` take a design's --set values (shape modes
 * included) exactly as `evaluate` does, so a row of pareto.csv sweeps to
 * its own objectives and plots with its values in the title.
 */
#include <setjmp.h>
#include <stdarg.h>
#include <stddef.h>
#include <stdint.h>

#include <cmocka.h>
#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include "support/cli_run.h"

#define DESIGN KO_SOURCE_DIR "/problems/hinge_design.yaml"
#define THESIS KO_SOURCE_DIR "/problems/hinged_thesis.yaml"

/* Field `col` of a CSV line as a number. */
static double field(const char *line, int col)
{
    for (int i = 0; i < col; i++)
        line = strchr(line, ',') + 1;
    return strtod(line, NULL);
}

/* Field `col` of a CSV line as text in buf. */
static void field_text(const char *line, int col, char *buf, size_t len)
{
    for (int i = 0; i < col; i++)
        line = strchr(line, ',') + 1;
    size_t n = strcspn(line, ",\n");
    snprintf(buf, len, "%.*s", (int)(n < len ? n : len - 1), line);
}

static int count_lines(const char *s)
{
    int n = 0;
    for (; *s; s++)
        n += *s == '\n';
    return n;
}

/*
 * A small fresh search; each row of its pareto.csv swept with its
 * variables as --set values (the shape modes among them).  The sweep's
 * objectives, recomputed here from the sweep CSV's columns (the mean of
 * ma_eff and the max of Fr over the frames, as problems/hinge_design.yaml
 * defines them), equal the row's exactly.  Why exactly: the sweep of a
 * design is the search's own evaluation of it, so the frames are the same
 * doubles; with --exact the CSV reads back to them bit for bit, and the
 * mean here sums them in the same order as the library's aggregate
 * (src/design/design.c: frame by frame, then / n), so it is the same
 * double.  (A tolerance of 1e-12 relative, as before, passed without
 * --exact too: the default 12 significant digits are within 5e-13.)  The
 * default 12-digit CSV equals the search's curves/ file byte for byte.
 */
static void pareto_rows_sweep_to_their_own_objectives(void **state)
{
    (void)state;
    char dir[64], path[160];
    make_tmpdir(dir, sizeof dir);
    assert_true(dir[0] != '\0');
    cli_result r = cli_run("optimize", DESIGN, "-o", dir, "--budget", "64",
                           "--threads", "2", "-q", NULL);
    assert_int_equal(r.status, 0);
    cli_free(&r);
    snprintf(path, sizeof path, "%s/pareto.csv", dir);
    char *pareto = slurp_file(path);
    assert_non_null(pareto);
    const int cma = csv_column(pareto, "ma_eff_mean");
    const int cfr = csv_column(pareto, "Fr_max");
    const int ccur = csv_column(pareto, "curves");
    assert_true(cma == 6 && cfr == 7 && ccur > cfr); /* index + 5 variables */
    assert_true(csv_column(pareto, "shape.trochlea") == 5);
    int rows = 0;
    for (const char *l = strchr(pareto, '\n') + 1; *l;
         l = strchr(l, '\n') + 1, rows++) {
        char sets[5][160], *argv[32];
        int argc = 0;
        argv[argc++] = "kneeopt";
        argv[argc++] = "sweep";
        argv[argc++] = (char *)DESIGN;
        for (int j = 0; j < 5; j++) {
            char key[64], val[64];
            field_text(pareto, 1 + j, key, sizeof key); /* the header */
            field_text(l, 1 + j, val, sizeof val);
            snprintf(sets[j], sizeof sets[j], "%s=%s", key, val);
            argv[argc++] = "--set";
            argv[argc++] = sets[j];
        }
        argv[argc++] = "-q";
        argv[argc] = NULL;

        /* the default CSV: the search's curves/ file, byte for byte */
        FILE *o = tmpfile(), *e = tmpfile();
        assert_int_equal(ko_cli_main(argc, argv, o, e), 0);
        char *plain = slurp_stream(o);
        fclose(o);
        fclose(e);
        char cur[128];
        field_text(l, ccur, cur, sizeof cur);
        snprintf(path, sizeof path, "%s/%s", dir, cur);
        char *shipped = slurp_file(path);
        assert_non_null(shipped);
        assert_string_equal(plain, shipped);
        free(plain);
        free(shipped);

        /* --exact: the objectives from the columns */
        argv[argc++] = "--exact";
        argv[argc] = NULL;
        o = tmpfile();
        e = tmpfile();
        assert_int_equal(ko_cli_main(argc, argv, o, e), 0);
        char *csv = slurp_stream(o);
        fclose(o);
        fclose(e);
        int sma = csv_column(csv, "ma_eff"), sfr = csv_column(csv, "Fr");
        int sc = csv_column(csv, "converged");
        assert_true(sma > 0 && sfr > 0 && sc > 0);
        double sum = 0.0, frmax = -HUGE_VAL;
        int n = 0;
        for (const char *s = strchr(csv, '\n') + 1; *s;
             s = strchr(s, '\n') + 1, n++) {
            assert_true(field(s, sc) == 1.0);
            sum += field(s, sma);
            frmax = fmax(frmax, field(s, sfr));
        }
        assert_int_equal(n, 451);
        double ma = field(l, cma), fr = field(l, cfr);
        assert_true(sum / n == ma);
        assert_true(frmax == fr);
        free(csv);
    }
    assert_true(rows >= 1);
    free(pareto);
    assert_int_equal(remove_tmpdir(dir), 0);
}

/* A design variable given to sweep and to evaluate --curves gives the
 * same frames: one shared reading of --set (cli/point.c). */
static void sweep_and_evaluate_curves_agree_on_a_shape_mode(void **state)
{
    (void)state;
    char dir[64], cpath[160], svg[160];
    make_tmpdir(dir, sizeof dir);
    snprintf(cpath, sizeof cpath, "%s/c.csv", dir);
    snprintf(svg, sizeof svg, "%s/e.svg", dir);
    cli_result e = cli_run("evaluate", DESIGN, "--set", "shape.trochlea=0.05",
                           "--set", "hinge.x=3.9", "--curves", cpath,
                           "--plot", svg, NULL);
    assert_int_equal(e.status, 0);
    cli_result s = cli_run("sweep", DESIGN, "--set", "hinge.x=3.9", "--set",
                           "shape.trochlea=0.05", "-q", NULL);
    assert_int_equal(s.status, 0);
    char *c = slurp_file(cpath);
    assert_non_null(c);
    assert_string_equal(c, s.out);
    /* the mode moved the surface: the sweep differs from the one without
     * it (so the value was not dropped) */
    cli_result s0 = cli_run("sweep", DESIGN, "--set", "hinge.x=3.9", "-q",
                            NULL);
    assert_int_equal(s0.status, 0);
    assert_int_equal(count_lines(s0.out), count_lines(s.out));
    assert_string_not_equal(s0.out, s.out);
    /* evaluate --plot: an SVG whose title names the --set values */
    char *pic = slurp_file(svg);
    assert_non_null(pic);
    assert_non_null(strstr(pic, "<svg"));
    assert_non_null(strstr(pic, "hinge_design (shape.trochlea=0.05, "
                                "hinge.x=3.9)"));
    free(pic);
    free(c);
    cli_free(&e);
    cli_free(&s);
    cli_free(&s0);
    assert_int_equal(remove_tmpdir(dir), 0);
}

static void a_shape_mode_the_problem_lacks_is_named(void **state)
{
    (void)state;
    cli_result r = cli_run("sweep", THESIS, "--set", "shape.trochlea=0.05",
                           NULL);
    assert_int_equal(r.status, 2);
    assert_non_null(strstr(r.err, "--set shape.trochlea"));
    assert_non_null(strstr(r.err, "hinged_thesis.yaml"));
    assert_non_null(strstr(r.err, "no `design:` section"));
    assert_string_equal(r.out, "");
    cli_free(&r);
    r = cli_run("sweep", DESIGN, "--set", "shape.nose=0.05", NULL);
    assert_int_equal(r.status, 2);
    assert_non_null(strstr(r.err, "shape.nose"));
    assert_non_null(strstr(r.err, "design.variables"));
    cli_free(&r);
    r = cli_run("sweep", DESIGN, "--set", "shape.distal=lots", NULL);
    assert_int_equal(r.status, 2);
    assert_non_null(strstr(r.err, "not a finite number"));
    cli_free(&r);
    /* a plain problem's --set keeps its old meaning: the file's sweep */
    r = cli_run("sweep", THESIS, "--set", "hinge.x=2.69853", "-q", NULL);
    assert_int_equal(r.status, 0);
    assert_int_equal(count_lines(r.out), 452);
    cli_free(&r);
}

/* A sweep plot's title names its --set values. */
static void sweep_plot_title_names_the_sets(void **state)
{
    (void)state;
    char dir[64], svg[160];
    make_tmpdir(dir, sizeof dir);
    snprintf(svg, sizeof svg, "%s/s.svg", dir);
    cli_result r = cli_run("sweep", THESIS, "--set", "hinge.x=2.69853", "-q",
                           "--plot", svg, NULL);
    assert_int_equal(r.status, 0);
    char *pic = slurp_file(svg);
    assert_non_null(pic);
    assert_non_null(strstr(pic, "hinged_thesis (hinge.x=2.69853)"));
    free(pic);
    cli_free(&r);
    assert_int_equal(remove_tmpdir(dir), 0);
}

/* Two outputs of one command naming the same file would leave only the
 * last written (the plot over the CSV): refused before any work. */
static void two_outputs_in_one_file_are_refused(void **state)
{
    (void)state;
    char dir[64], csv[160], dcsv[170];
    make_tmpdir(dir, sizeof dir);
    snprintf(csv, sizeof csv, "%s/x.csv", dir);
    snprintf(dcsv, sizeof dcsv, "%s/./x.csv", dir);
    cli_result r = cli_run("sweep", THESIS, "-q", "-o", csv, "--plot", csv,
                           NULL);
    assert_int_equal(r.status, 2);
    assert_non_null(strstr(r.err, "are the same file"));
    assert_non_null(strstr(r.err, "--plot"));
    assert_null(slurp_file(csv)); /* nothing written */
    cli_free(&r);
    write_file(csv, "kept\n"); /* an existing file under two names */
    r = cli_run("evaluate", DESIGN, "-q", "-o", csv, "--curves", dcsv, NULL);
    assert_int_equal(r.status, 2);
    assert_non_null(strstr(r.err, "--curves"));
    cli_free(&r);
    r = cli_run("evaluate", DESIGN, "-q", "--curves", csv, "--plot", csv,
                NULL);
    assert_int_equal(r.status, 2);
    cli_free(&r);
    r = cli_run("evaluate", DESIGN, "-q", "-o", csv, "--plot", csv, NULL);
    assert_int_equal(r.status, 2);
    cli_free(&r);
    char *kept = slurp_file(csv);
    assert_non_null(kept);
    assert_string_equal(kept, "kept\n");
    free(kept);
    /* a directory as an output file: refused before the work, exit 2 */
    r = cli_run("sweep", THESIS, "-q", "--plot", dir, NULL);
    assert_int_equal(r.status, 2);
    assert_non_null(strstr(r.err, "is a directory"));
    assert_string_equal(r.out, "");
    cli_free(&r);
    r = cli_run("sweep", THESIS, "-q", "-o", dir, NULL);
    assert_int_equal(r.status, 2);
    cli_free(&r);
    r = cli_run("evaluate", DESIGN, "-q", "--curves", dir, NULL);
    assert_int_equal(r.status, 2);
    assert_non_null(strstr(r.err, "--curves"));
    cli_free(&r);
    r = cli_run("evaluate", DESIGN, "-q", "--plot", dir, NULL);
    assert_int_equal(r.status, 2);
    cli_free(&r);
    /* standard output twice is not a file */
    r = cli_run("sweep", THESIS, "-q", "-o", "-", "--set", "flexion.step=10",
                NULL);
    assert_int_equal(r.status, 0);
    cli_free(&r);
    assert_int_equal(remove_tmpdir(dir), 0);
}

int main(void)
{
    const struct CMUnitTest tests[] = {
        cmocka_unit_test(pareto_rows_sweep_to_their_own_objectives),
        cmocka_unit_test(sweep_and_evaluate_curves_agree_on_a_shape_mode),
        cmocka_unit_test(a_shape_mode_the_problem_lacks_is_named),
        cmocka_unit_test(sweep_plot_title_names_the_sets),
        cmocka_unit_test(two_outputs_in_one_file_are_refused),
    };
    return cmocka_run_group_tests(tests, NULL, NULL);
}
