/*
 * test_problem.c - problem files and the command line: bad input gives
 * exit status 2 and a message naming the file, the line and the key; good
 * input and --set overrides give the same results as edited files.
 *
 * Each bad file is the shipped problems/hinged_thesis.yaml with one line
 * edited, so the expected line number is known independently of the
 * loader: it is where the edit was made.
 */
#include <setjmp.h>
#include <stdarg.h>
#include <stddef.h>
#include <stdint.h>
#include <cmocka.h>

#include "support/cli_run.h"

#include "kneeopt/problem.h"
#include "kneeopt/status.h"

#define THESIS KO_SOURCE_DIR "/problems/hinged_thesis.yaml"

static char tmpdir[256];
static char *thesis_text;

static int setup(void **state)
{
    (void)state;
    make_tmpdir(tmpdir, sizeof tmpdir);
    thesis_text = slurp_file(THESIS);
    return tmpdir[0] && thesis_text ? 0 : -1;
}

static int teardown(void **state)
{
    (void)state;
    free(thesis_text);
    return remove_tmpdir(tmpdir);
}

/* Writes the thesis problem with one line edited; returns the path. */
static const char *edited(const char *name, const char *match, const char *repl,
                          int *line)
{
    static char path[512];
    char *t = edit_line(thesis_text, match, repl, line);
    assert_int_not_equal(*line, 0); /* the edit found its line */
    snprintf(path, sizeof path, "%s/%s", tmpdir, name);
    write_file(path, t);
    free(t);
    return path;
}

/* Runs `sweep path` and checks: exit 2, the message names the file and
 * "path:line:", and contains each of the words. */
static void expect_input_error(const char *path, int line, const char *w1,
                               const char *w2)
{
    cli_result r = cli_run("sweep", path, NULL);
    char where[600];
    snprintf(where, sizeof where, "%s:%d:", path, line);
    if (r.status != 2 || !strstr(r.err, where) || (w1 && !strstr(r.err, w1)) ||
        (w2 && !strstr(r.err, w2))) {
        fprintf(stderr, "expected exit 2 with '%s' '%s' '%s', got %d: %s\n",
                where, w1 ? w1 : "", w2 ? w2 : "", r.status, r.err);
        fail();
    }
    assert_string_equal(r.out, ""); /* no partial CSV */
    cli_free(&r);
}

static void syntax_error_names_file_and_line(void **state)
{
    (void)state;
    int line;
    const char *p =
        edited("syntax.yaml", "  x: 3.44853", "  x: [3.44853", &line);
    /* libyaml notices the unclosed flow sequence on the next line */
    cli_result r = cli_run("sweep", p, NULL);
    assert_int_equal(r.status, 2);
    assert_non_null(strstr(r.err, p));
    char a[600], b[600];
    snprintf(a, sizeof a, "%s:%d:", p, line);
    snprintf(b, sizeof b, "%s:%d:", p, line + 1);
    assert_true(strstr(r.err, a) || strstr(r.err, b));
    cli_free(&r);
}

static void missing_key_names_the_key(void **state)
{
    (void)state;
    int line;
    const char *p = edited("missing.yaml", "  length: 6.93214", NULL, &line);
    /* the message points at the 'ligament' mapping, one line above the
     * deleted key, and names the missing key */
    expect_input_error(p, line - 1, "ligament.length", "missing");
}

static void unknown_key_names_the_key_and_its_line(void **state)
{
    (void)state;
    int line;
    const char *p = edited("unknown.yaml", "  y: 5.99815",
                           "+  z: 1.0                # a typo", &line);
    expect_input_error(p, line, "hinge.z", "unknown key");
}

static void nan_is_rejected_with_its_key(void **state)
{
    (void)state;
    int line;
    const char *p = edited("nan.yaml", "  x: 3.44853", "  x: .nan", &line);
    expect_input_error(p, line, "hinge.x", "not a finite number");
}

static void negative_length_is_rejected(void **state)
{
    (void)state;
    int line;
    const char *p =
        edited("neg.yaml", "  length: 6.93214", "  length: -6.9", &line);
    expect_input_error(p, line, "ligament.length", "out of range");
}

/* Regression: a weight of 1e-306 let every frame "converge" at its
 * initial guess (max |w_i F_i| <= 1e-9 held for any residual).  The
 * pair tolerance / weight may accept at most 1e-4 in the equation's
 * units; the message names the key that made the pair: the weight when
 * it is not the model's own, else the tolerance.  The thesis problem's
 * own pair (1e-9 / 1) passes, as every other test shows. */
static void weights_that_accept_anything_are_refused(void **state)
{
    (void)state;
    int line;
    const char *p = edited("tinyw.yaml", "  weights: {Fr: 1,",
                           "  weights: {Fr: 1e-306, Fpl: 1, tp: 5, tf: 600, "
                           "tx: 600, ty: 5000, alpha: 600}",
                           &line);
    expect_input_error(p, line, "solver.weights.Fr", "accepts a residual of");
    p = edited("tol.yaml", "  tolerance: 1e-9", "  tolerance: 0.01", &line);
    expect_input_error(p, line, "solver.tolerance", "accepts a residual of");
    /* the limit itself: 1e-4 / 1 passes, 1e-4 / 0.999 does not */
    cli_result r =
        cli_run("sweep", THESIS, "--set", "solver.tolerance=1e-4", NULL);
    assert_int_equal(r.status, 0);
    cli_free(&r);
    r = cli_run("sweep", THESIS, "--set", "solver.tolerance=1e-4", "--set",
                "solver.weights.Fpl=0.999", NULL);
    assert_int_equal(r.status, 2);
    assert_non_null(strstr(r.err, "--set solver.weights.Fpl"));
    cli_free(&r);
}

/* Regression: a weight of 1e308 was accepted, and then every frame
 * failed as nonfinite (the weighted residual of a force of the model's
 * scale overflows Newton's sum of squares).  Weights above 1e100 are
 * refused at their key (src/io/problem.c, KO_MAX_WEIGHT, says why that
 * bound); 1e100 itself is accepted and its frames get a verdict. */
static void weights_that_overflow_are_refused(void **state)
{
    (void)state;
    int line;
    const char *p = edited("hugew.yaml", "  weights: {Fr: 1,",
                           "  weights: {Fr: 1, Fpl: 1e308, tp: 5, tf: 600, "
                           "tx: 600, ty: 5000, alpha: 600}",
                           &line);
    expect_input_error(p, line, "solver.weights.Fpl", "at most 1e+100");
    cli_result r = cli_run("sweep", THESIS, "--set",
                           "solver.weights.alpha=1.0000001e100", NULL);
    assert_int_equal(r.status, 2);
    assert_non_null(strstr(r.err, "--set solver.weights.alpha"));
    assert_non_null(strstr(r.err, "overflow"));
    /* only weights from ~1e153 (Fr) or 1e155 (alpha) on make frames
     * nonfinite (1e101..1e150 stall them): the refusal must not claim
     * every frame would be */
    assert_null(strstr(r.err, "nonfinite"));
    cli_free(&r);
    r = cli_run("sweep", THESIS, "--set", "solver.weights.alpha=1e100", NULL);
    assert_int_equal(r.status, 1); /* every frame stalls, none nonfinite */
    assert_null(strstr(r.out, "nonfinite"));
    assert_non_null(strstr(r.out, "stalled"));
    cli_free(&r);
}

static void too_few_spline_points_are_rejected(void **state)
{
    (void)state;
    /* keep three patellar points: cut the other eight lines */
    char *t = strdup(thesis_text), *tmp;
    int line = 0, l2;
    static const char *const cut[] = {"    - [0.69176138", "    - [0.78161642",
                                      "    - [0.84768944", "    - [0.86614,",
                                      "    - [0.83076796", "    - [0.74197972",
                                      "    - [0.63265812", "    - [0.4649216"};
    for (size_t i = 0; i < sizeof cut / sizeof cut[0]; i++) {
        tmp = edit_line(t, cut[i], NULL, &l2);
        assert_int_not_equal(l2, 0);
        free(t);
        t = tmp;
    }
    tmp = edit_line(t, "  points:", "  points:", &line); /* patella's */
    free(tmp);
    char path[512];
    snprintf(path, sizeof path, "%s/few.yaml", tmpdir);
    write_file(path, t);
    free(t);
    /* the sequence node starts on the line after "points:" */
    expect_input_error(path, line + 1, "patella.points", "3 points");
}

static void wrong_type_is_rejected(void **state)
{
    (void)state;
    int line;
    const char *p = edited("type.yaml", "  x: 3.44853", "  x: three", &line);
    expect_input_error(p, line, "hinge.x", "expected a number");
}

static void unknown_model_lists_the_models(void **state)
{
    (void)state;
    int line;
    const char *p =
        edited("model.yaml", "model: hinged", "model: hinge", &line);
    expect_input_error(p, line, "unknown model 'hinge'", "hinged");
}

static void missing_file_is_an_input_error(void **state)
{
    (void)state;
    char p[300];
    snprintf(p, sizeof p, "%s/no_such.yaml", tmpdir);
    cli_result r = cli_run("sweep", p, NULL);
    assert_int_equal(r.status, 2);
    assert_non_null(strstr(r.err, p));
    cli_free(&r);
}

static void set_rejects_unknown_keys_and_bad_values(void **state)
{
    (void)state;
    cli_result r = cli_run("sweep", THESIS, "--set", "hinge.q=1", NULL);
    assert_int_equal(r.status, 2);
    assert_non_null(strstr(r.err, "--set"));
    assert_non_null(strstr(r.err, "hinge.q"));
    cli_free(&r);
    r = cli_run("sweep", THESIS, "--set", "hinge.x=abc", NULL);
    assert_int_equal(r.status, 2);
    assert_non_null(strstr(r.err, "--set hinge.x"));
    cli_free(&r);
    r = cli_run("sweep", THESIS, "--set", "ligament.length=0", NULL);
    assert_int_equal(r.status, 2);
    assert_non_null(strstr(r.err, "ligament.length"));
    cli_free(&r);
    r = cli_run("sweep", THESIS, "--set", "hinge.x", NULL);
    assert_int_equal(r.status, 2);
    cli_free(&r);
}

static void set_override_equals_an_edited_file(void **state)
{
    (void)state;
    int line;
    const char *p = edited("moved.yaml", "  x: 3.44853", "  x: 2.69853", &line);
    cli_result a = cli_run("sweep", p, "--set", "flexion.step=5", NULL);
    cli_result b = cli_run("sweep", THESIS, "--set", "hinge.x=2.69853", "--set",
                           "flexion.step=5", NULL);
    assert_int_equal(a.status, 0);
    assert_int_equal(b.status, 0);
    assert_string_equal(a.out, b.out);
    /* and it differs from the nominal sweep */
    cli_result c = cli_run("sweep", THESIS, "--set", "flexion.step=5", NULL);
    assert_string_not_equal(a.out, c.out);
    /* 0:5:90 is 19 frames plus the header */
    int rows = 0;
    for (const char *s = a.out; *s; s++)
        rows += *s == '\n';
    assert_int_equal(rows, 20);
    cli_free(&a);
    cli_free(&b);
    cli_free(&c);
}

static void sweep_csv_has_the_documented_columns(void **state)
{
    (void)state;
    cli_result r = cli_run("sweep", THESIS, "--set", "flexion.stop=1", NULL);
    assert_int_equal(r.status, 0);
    const char *want = "theta,Fr,Fpl,tp,tf,tx,ty,alpha,ma_pl,ma_eff,"
                       "ma_eff_thesis,residual,iterations,converged,reason";
    assert_memory_equal(r.out, want, strlen(want));
    cli_free(&r);
}

static void sweep_with_failed_frames_writes_them_all_and_says_so(void **state)
{
    (void)state;
    /* A ligament this short pulls the patella off the bottom of the
     * femoral surface: frames fail with a reason, and all are written. */
    char out[400];
    snprintf(out, sizeof out, "%s/short.csv", tmpdir);
    cli_result r = cli_run("sweep", THESIS, "--set", "ligament.length=5.0",
                           "--set", "flexion.step=10", "-o", out, NULL);
    assert_int_equal(r.status, 1);
    assert_non_null(strstr(r.err, "did not converge"));
    char *csv = slurp_file(out);
    assert_non_null(csv);
    /* each row on its own: converged 0 with a reason, and no state (the
     * Fr field empty) for a failed frame; converged 1 and "ok" otherwise */
    int rows = 0, failed = 0;
    for (const char *s = strchr(csv, '\n') + 1; *s; s = strchr(s, '\n') + 1) {
        char row[1024];
        size_t len = strcspn(s, "\n");
        snprintf(row, sizeof row, "%.*s", (int)len, s);
        rows++;
        int off = strstr(row, ",0,patella_off_surface,") ||
                  strstr(row, ",0,femur_off_surface,");
        if (off) {
            failed++;
            assert_non_null(strstr(row, ",,")); /* Fr, Fpl, ... empty */
            assert_memory_equal(strchr(row, ','), ",,", 2);
        } else {
            assert_non_null(strstr(row, ",1,ok"));
        }
    }
    assert_int_equal(rows, 10); /* 0:10:90 */
    assert_true(failed > 0);
    free(csv);
    cli_free(&r);
}

static void sweep_draws_its_plot(void **state)
{
    (void)state;
    char svg[400];
    snprintf(svg, sizeof svg, "%s/sweep.svg", tmpdir);
    cli_result r = cli_run("sweep", THESIS, "--set", "flexion.step=5", "-q",
                           "--plot", svg, NULL);
    assert_int_equal(r.status, 0);
    cli_free(&r);
    char *s = slurp_file(svg);
    assert_non_null(s);
    assert_memory_equal(s, "<svg", 4);
    assert_non_null(strstr(s, "moment arms"));
    assert_non_null(strstr(s, "ma_eff_thesis"));
    assert_non_null(strstr(s, "</svg>"));
    free(s);
}

static void unwritable_output_is_an_error_naming_the_path(void **state)
{
    (void)state;
    char out[400];
    /* a regular file used as a directory: fails even for root */
    snprintf(out, sizeof out, "%s/moved.yaml/out.csv", tmpdir);
    cli_result r = cli_run("sweep", THESIS, "-o", out, NULL);
    assert_int_equal(r.status, 1);
    assert_non_null(strstr(r.err, out));
    cli_free(&r);
}

static void unwritable_study_directory_is_an_error_naming_it(void **state)
{
    (void)state;
    char dir[400];
    snprintf(dir, sizeof dir, "%s/moved.yaml/study", tmpdir);
    cli_result r =
        cli_run("study", KO_SOURCE_DIR "/problems/thesis_hinge_ap.yaml", "-o",
                dir, NULL);
    assert_int_equal(r.status, 1);
    assert_non_null(strstr(r.err, dir));
    cli_free(&r);
}

static void study_values_are_checked_like_the_files_own(void **state)
{
    (void)state;
    /* review finding: a study could set quadriceps.force to 0 (frames
     * "converged" with ma_eff = inf) */
    char path[400];
    snprintf(path, sizeof path, "%s/fq_study.yaml", tmpdir);
    write_file(path, "base: " KO_SOURCE_DIR "/problems/hinged_thesis.yaml\n"
                     "study:\n"
                     "  vary:\n"
                     "    - key: quadriceps.force\n"
                     "      values: [0, 500]\n");
    char dir[450];
    snprintf(dir, sizeof dir, "%s/fq_out", tmpdir);
    cli_result r = cli_run("study", path, "-o", dir, NULL);
    char where[500];
    snprintf(where, sizeof where, "%s:5:", path);
    assert_int_equal(r.status, 2);
    assert_non_null(strstr(r.err, where));
    assert_non_null(strstr(r.err, "quadriceps.force"));
    cli_free(&r);
}

static void help_and_version_work(void **state)
{
    (void)state;
    cli_result r = cli_run("--help", NULL);
    assert_int_equal(r.status, 0);
    assert_non_null(strstr(r.out, "sweep"));
    assert_non_null(strstr(r.out, "study"));
    cli_free(&r);
    r = cli_run("sweep", "--help", NULL);
    assert_int_equal(r.status, 0);
    assert_non_null(strstr(r.out, "--set KEY=VALUE"));
    cli_free(&r);
    r = cli_run("--version", NULL);
    assert_int_equal(r.status, 0);
    assert_memory_equal(r.out, "kneeopt ", 8);
    cli_free(&r);
    r = cli_run("frobnicate", NULL);
    assert_int_equal(r.status, 2);
    cli_free(&r);
    r = cli_run("sweep", THESIS, "--bogus", NULL);
    assert_int_equal(r.status, 2);
    assert_non_null(strstr(r.err, "--bogus"));
    cli_free(&r);
}

static void reference_doc_is_current(void **state)
{
    (void)state;
    /* docs/problem-file.md is generated by `kneeopt help problem`; if this
     * fails, regenerate it with
     *   build/kneeopt help problem > docs/problem-file.md */
    char *doc = slurp_file(KO_SOURCE_DIR "/docs/problem-file.md");
    assert_non_null(doc);
    cli_result r = cli_run("help", "problem", NULL);
    assert_int_equal(r.status, 0);
    assert_string_equal(doc, r.out);
    cli_free(&r);
    free(doc);
}

static void
the_problem_hash_does_not_depend_on_how_the_file_is_named(void **state)
{
    (void)state;
    /* review finding: the natural model's resolved contact-table path was
     * hashed, so --resume failed under another spelling of the path */
    char err[1024];
    ko_problem *a = NULL, *b = NULL;
    assert_int_equal(ko_problem_load(KO_SOURCE_DIR "/problems/thesis_os.yaml",
                                     NULL, 0, &a, err, sizeof err),
                     KO_OK);
    assert_int_equal(ko_problem_load(KO_SOURCE_DIR
                                     "/problems/../problems/thesis_os.yaml",
                                     NULL, 0, &b, err, sizeof err),
                     KO_OK);
    assert_true(a->hash == b->hash);
    ko_problem_destroy(b);
    /* and a changed value changes it */
    const char *set[] = {"tubercle.length=0.3"};
    assert_int_equal(ko_problem_load(KO_SOURCE_DIR "/problems/thesis_os.yaml",
                                     set, 1, &b, err, sizeof err),
                     KO_OK);
    assert_true(a->hash != b->hash);
    ko_problem_destroy(a);
    ko_problem_destroy(b);
}

static void every_shipped_problem_loads(void **state)
{
    (void)state;
    static const char *const files[] = {
        "hinged_thesis.yaml",   "hinged_simulator.yaml",
        "thesis_hinge_ap.yaml", "thesis_joint_line.yaml",
        "natural_yz.yaml",      "thesis_os.yaml",
        "hinge_design.yaml",    "hinged_calibration.yaml"};
    for (size_t i = 0; i < sizeof files / sizeof files[0]; i++) {
        char path[512], err[1024];
        ko_problem *p = NULL;
        snprintf(path, sizeof path, "%s/problems/%s", KO_SOURCE_DIR, files[i]);
        int st = ko_problem_load(path, NULL, 0, &p, err, sizeof err);
        if (st != KO_OK) {
            fprintf(stderr, "%s\n", err);
            fail();
        }
        ko_problem_destroy(p);
    }
}

int main(void)
{
    const struct CMUnitTest tests[] = {
        cmocka_unit_test(syntax_error_names_file_and_line),
        cmocka_unit_test(missing_key_names_the_key),
        cmocka_unit_test(unknown_key_names_the_key_and_its_line),
        cmocka_unit_test(nan_is_rejected_with_its_key),
        cmocka_unit_test(negative_length_is_rejected),
        cmocka_unit_test(weights_that_accept_anything_are_refused),
        cmocka_unit_test(weights_that_overflow_are_refused),
        cmocka_unit_test(too_few_spline_points_are_rejected),
        cmocka_unit_test(wrong_type_is_rejected),
        cmocka_unit_test(unknown_model_lists_the_models),
        cmocka_unit_test(missing_file_is_an_input_error),
        cmocka_unit_test(set_rejects_unknown_keys_and_bad_values),
        cmocka_unit_test(set_override_equals_an_edited_file),
        cmocka_unit_test(sweep_csv_has_the_documented_columns),
        cmocka_unit_test(sweep_with_failed_frames_writes_them_all_and_says_so),
        cmocka_unit_test(sweep_draws_its_plot),
        cmocka_unit_test(unwritable_output_is_an_error_naming_the_path),
        cmocka_unit_test(unwritable_study_directory_is_an_error_naming_it),
        cmocka_unit_test(study_values_are_checked_like_the_files_own),
        cmocka_unit_test(help_and_version_work),
        cmocka_unit_test(reference_doc_is_current),
        cmocka_unit_test(
            the_problem_hash_does_not_depend_on_how_the_file_is_named),
        cmocka_unit_test(every_shipped_problem_loads),
    };
    return cmocka_run_group_tests(tests, setup, teardown);
}
