/*
 * test_hints.c - regressions of issue 9, item 7 (the loader and
 * command-line parts): the small things a newcomer hit.  What broke:
 *   - a misspelt required key (`hinge.xx`) was reported as the real one
 *     missing ("hinge.x: missing key"), and a misspelt optional key as
 *     unknown with no hint of the right one;
 *   - `--budget 1e6` was refused with "needs a number of designs >= 1",
 *     the samplers' size limits were said only after the problem was read
 *     and a grid ran fewer designs than the budget without a word;
 *   - `sweep --plot -` and `evaluate --curves -` wrote a file named "-";
 *   - the problem's fingerprint hashed the file's bytes, so a comment
 *     added to the problem file (or 1000 spelt 1e3, or the file copied
 *     elsewhere) made `optimize --resume` refuse the same problem;
 * Each bad file is a shipped problem with one line edited, so the
 * expected line is where the edit was made.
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

#define assert_contains(hay, needle)                                           \
    do {                                                                       \
        if (!strstr((hay), (needle)))                                          \
            fail_msg("\"%s\" does not contain \"%s\"", (hay), (needle));       \
    } while (0)

/* The shipped file `from` with one line edited, written into tmpdir; a
 * design problem's `base:` is made absolute. */
static const char *edited(const char *from, const char *name, const char *match,
                          const char *repl, int *line)
{
    static char path[512];
    char *t = slurp_file(from), *t2 = NULL;
    int bl = 0;
    assert_non_null(t);
    if (strstr(t, "\nbase: hinged_thesis.yaml")) {
        t2 = edit_line(t, "base: hinged_thesis.yaml", "base: " THESIS, &bl);
        free(t);
        t = t2;
    }
    char *e = edit_line(t, match, repl, line);
    assert_int_not_equal(*line, 0);
    snprintf(path, sizeof path, "%s/%s", tmpdir, name);
    write_file(path, e);
    free(e);
    free(t);
    return path;
}

/* `CMD path [extra]` must exit 2 with "path:line: " + text. */
static void expect(const char *cmd, const char *path, const char *extra,
                   int line, const char *text)
{
    cli_result r = extra ? cli_run(cmd, path, "--set", extra, NULL)
                         : cli_run(cmd, path, NULL);
    char want[1200];
    if (line > 0)
        snprintf(want, sizeof want, "%s:%d: %s", path, line, text);
    else
        snprintf(want, sizeof want, "%s", text);
    if (r.status != 2 || !strstr(r.err, want))
        fail_msg("expected exit 2 and '%s', got %d: %s", want, r.status, r.err);
    assert_null(strstr(r.err, "missing key"));
    cli_free(&r);
}

static void misspelt_required_key_is_named_with_the_real_one(void **state)
{
    (void)state;
    int line;
    const char *p =
        edited(THESIS, "xx.yaml", "  x: 3.44853", "  xx: 3.44853", &line);
    expect("sweep", p, NULL, line,
           "hinge.xx: unknown key for a hinged problem; did you mean "
           "`hinge.x`?");
    /* two letters swapped */
    p = edited(THESIS, "lenght.yaml", "  length: 6.93214", "  lenght: 6.93214",
               &line);
    expect("sweep", p, NULL, line,
           "ligament.lenght: unknown key for a hinged problem; did you mean "
           "`ligament.length`?");
    /* a whole mapping misspelt, in a design problem */
    p = edited(DESIGN, "flexon.yaml", "flexion: {start",
               "flexon: {start: 0, "
               "stop: 90, step: 0.2}",
               &line);
    expect("evaluate", p, NULL, line,
           "flexon: unknown key for a hinged problem; did you mean "
           "`flexion`?");
    /* inside a list item */
    p = edited(DESIGN, "sence.yaml",
               "    - {name: ma_eff_mean, quantity: ma_eff",
               "    - {name: ma_eff_mean, quantity: ma_eff, aggregate: mean, "
               "sence: maximize}",
               &line);
    expect("evaluate", p, NULL, line,
           "design.objectives[0].sence: unknown key for a hinged problem; "
           "did you mean `design.objectives[0].sense`?");
}

static void misspelt_optional_key_gets_the_nearest(void **state)
{
    (void)state;
    int line;
    const char *p = edited(THESIS, "tol.yaml", "  tolerance: 1e-9",
                           "  tolerence: 1e-9", &line);
    expect("sweep", p, NULL, line,
           "solver.tolerence: unknown key for a hinged problem; did you "
           "mean `solver.tolerance`?");
    /* an unknown's name, from the model's table */
    expect("sweep", THESIS, "solver.weights.Frr=2", 0,
           "--set solver.weights.Frr: unknown key for a hinged problem; did "
           "you mean `solver.weights.Fr`?");
    /* and on the command line */
    expect("sweep", THESIS, "hinge.xx=3", 0,
           "--set hinge.xx: unknown key for a hinged problem; did you mean "
           "`hinge.x`?");
}

static void far_or_valid_keys_are_not_taken_for_typos(void **state)
{
    (void)state;
    int line;
    /* nothing near: the general hint */
    const char *p =
        edited(THESIS, "zz.yaml", "  y: 5.99815", "+  zebra: 1.0", &line);
    expect("sweep", p, NULL, line,
           "hinge.zebra: unknown key for a hinged problem; see `kneeopt "
           "help problem` for the keys");
    /* a one-letter key is no misspelling of another one-letter key */
    expect("sweep", THESIS, "hinge.z=1", 0,
           "--set hinge.z: unknown key for a hinged problem; see");
    /* hinge.x missing while hinge.y (one edit away, not read yet) is
     * there: hinge.y is a key of its own, so hinge.x is missing */
    p = edited(THESIS, "nox.yaml", "  x: 3.44853", NULL, &line);
    cli_result r = cli_run("sweep", p, NULL);
    assert_int_equal(r.status, 2);
    assert_contains(r.err, "hinge.x: missing key");
    assert_null(strstr(r.err, "did you mean"));
    cli_free(&r);
}

/* hinge_design.yaml written another way: comments added, a flow mapping
 * in block style, 90 spelt 9e1, the base named by another path, the
 * objectives' keys in another order. */
static const char *respelt(const char *name)
{
    static char path[512];
    char *t = slurp_file(DESIGN), *a, *b, *c, *d;
    int l;
    a = edit_line(t, "base: hinged_thesis.yaml",
                  "# a comment\nbase:   " KO_SOURCE_DIR
                  "/problems/../problems/hinged_thesis.yaml   # moved",
                  &l);
    b = edit_line(a, "flexion: {start: 0, stop: 90, step: 0.2}",
                  "flexion:\n  step: 0.2\n  start: 0.0\n  stop: 9e1", &l);
    c = edit_line(b, "    - {name: ma_eff_mean, quantity: ma_eff",
                  "    - {quantity: ma_eff, sense: maximize, aggregate: "
                  "mean, name: ma_eff_mean}   # same objective",
                  &l);
    d = edit_line(c, "design:", "\n\ndesign:      # reindented comment", &l);
    assert_int_not_equal(l, 0);
    snprintf(path, sizeof path, "%s/%s", tmpdir, name);
    write_file(path, d);
    free(t);
    free(a);
    free(b);
    free(c);
    free(d);
    return path;
}

static unsigned long long hash_of(const char *path, const char *set)
{
    char err[1024];
    ko_problem *p = NULL;
    int st = ko_problem_load(path, set ? &set : NULL, set ? 1 : 0, &p, err,
                             sizeof err);
    if (st != KO_OK)
        fail_msg("%s: %s", path, err);
    unsigned long long h = p->hash;
    assert_true(h == ko_problem_fingerprint(p));
    ko_problem_destroy(p);
    return h;
}

static void fingerprint_is_what_the_file_means(void **state)
{
    (void)state;
    unsigned long long h0 = hash_of(DESIGN, NULL);
    assert_true(h0 != 0);
    assert_true(hash_of(respelt("respelt.yaml"), NULL) == h0);
    /* a --set of the value the file has already */
    assert_true(hash_of(DESIGN, "ligament.length=6.93214e0") == h0);
    /* but any value that changes a result changes it */
    assert_true(hash_of(DESIGN, "ligament.length=6.93215") != h0);
    assert_true(hash_of(DESIGN, "flexion.step=0.25") != h0);
    assert_true(hash_of(DESIGN, "design.variables[0].upper=3.96") != h0);
    assert_true(hash_of(DESIGN, "solver.tolerance=1e-10") != h0);
    assert_true(hash_of(DESIGN, "femur.points[3][0]=-2.83") != h0);
    assert_true(hash_of(DESIGN, "design.constraints.branch_jump=allowed") !=
                h0);
    /* labels change nothing */
    assert_true(hash_of(DESIGN, "name=another") == h0);
}

/* The end-to-end case: a search, then the problem file respelt, then
 * --resume continues it (it was refused: "written for another problem"). */
static void resume_survives_comments_and_formatting(void **state)
{
    (void)state;
    char dir[512];
    snprintf(dir, sizeof dir, "%s/run", tmpdir);
    cli_result r = cli_run("optimize", DESIGN, "-o", dir, "--budget", "8", "-q",
                           "--no-curves", NULL);
    assert_int_equal(r.status, 0);
    cli_free(&r);
    r = cli_run("optimize", respelt("resume.yaml"), "-o", dir, "--budget", "8",
                "-q", "--no-curves", "--resume", NULL);
    if (r.status != 0)
        fail_msg("resume: %d: %s", r.status, r.err);
    cli_free(&r);
    /* and a changed value is still refused */
    r = cli_run("optimize", DESIGN, "-o", dir, "--budget", "8", "-q",
                "--no-curves", "--resume", "--set", "ligament.length=6.9",
                NULL);
    assert_int_equal(r.status, 2);
    cli_free(&r);
}

static void budget_takes_scientific_forms_and_states_limits(void **state)
{
    (void)state;
    char dir[512];
    snprintf(dir, sizeof dir, "%s/budget", tmpdir);
    cli_result r = cli_run("optimize", DESIGN, "-o", dir, "--budget", "1.6e1",
                           "--no-curves", NULL);
    if (r.status != 0)
        fail_msg("--budget 1.6e1: %d: %s", r.status, r.err);
    assert_contains(r.err, "16 designs evaluated");
    cli_free(&r);
    static const char *const bad[] = {"1e6x", "1.5", "-3",    "0x10",
                                      "0",    "inf", "1e300", ""};
    for (size_t i = 0; i < sizeof bad / sizeof bad[0]; i++) {
        snprintf(dir, sizeof dir, "%s/bad%zu", tmpdir, i);
        r = cli_run("optimize", DESIGN, "-o", dir, "--budget", bad[i], NULL);
        assert_int_equal(r.status, 2);
        assert_contains(r.err, "expected a whole number of designs >= 1, "
                               "such as 100000, 1e6 or 2.5e5");
        assert_contains(r.err, "lhs at most 10000000, sobol at most "
                               "4294967295, grid at least 2^variables");
        cli_free(&r);
    }
    /* a sampler's limit, before anything is written */
    snprintf(dir, sizeof dir, "%s/lhs", tmpdir);
    r = cli_run("optimize", DESIGN, "-o", dir, "--budget", "2e7", "-a", "lhs",
                NULL);
    assert_int_equal(r.status, 2);
    assert_contains(r.err, "--budget 20000000: lhs sampler: budget 20000000 "
                           "is above the limit of 10000000");
    assert_int_not_equal(access(dir, F_OK), 0);
    cli_free(&r);
    /* and the help says them */
    r = cli_run("optimize", "--help", NULL);
    assert_contains(r.out, "also as 1e6 or 2.5e5");
    assert_contains(r.out, "lhs at most 10000000 (1e7)");
    cli_free(&r);
}

/* --threads 4097 (or 99999) was refused with "--threads needs a thread
 * count >= 1", which the value was: the message now names the value and
 * both limits, for every command that takes it. */
static void threads_refusal_states_both_limits(void **state)
{
    (void)state;
    static const char *const bad[] = {"4097", "0", "-1", "1e3", "abc", ""};
    static const char *const cmds[][2] = {
        {"optimize", DESIGN},
        {"study", KO_SOURCE_DIR "/problems/thesis_joint_line.yaml"},
        {"simulate", KO_SOURCE_DIR "/problems/hinged_simulator.yaml"}};
    char dir[512], want[128];
    snprintf(dir, sizeof dir, "%s/threads", tmpdir);
    for (size_t c = 0; c < sizeof cmds / sizeof cmds[0]; c++)
        for (size_t i = 0; i < sizeof bad / sizeof bad[0]; i++) {
            cli_result r = cli_run(cmds[c][0], cmds[c][1], "-o", dir,
                                   "--threads", bad[i], NULL);
            assert_int_equal(r.status, 2);
            snprintf(want, sizeof want,
                     "--threads %s: expected a whole number of threads "
                     "from 1 to 4096",
                     *bad[i] ? bad[i] : "''");
            assert_contains(r.err, want);
            cli_free(&r);
        }
    assert_int_not_equal(access(dir, F_OK), 0);
}

/* Regression: a bad value given as --name=value was named twice,
 * "--threads=5000 5000: expected ..." (the option's text kept its
 * "=value" and the message added the value), and an empty one as
 * "--threads= : ...".  Each refusal names the option and its value once,
 * an empty value as '' and a missing one as "(no value)"; an unknown
 * option is still quoted whole. */
static void option_value_errors_name_the_option_once(void **state)
{
    (void)state;
    static const char *const cases[][3] = {
        {"optimize", "--threads=5000", "--threads 5000: expected"},
        {"optimize", "-j=0", "-j 0: expected"},
        {"optimize", "--threads=", "--threads '': expected"},
        {"optimize", "--threads", "--threads (no value): expected"},
        {"optimize", "--budget=abc", "--budget abc: expected"},
        {"optimize", "-n=", "-n '': expected"},
        {"optimize", "--algorithm=foo", "--algorithm foo: unknown"},
        {"study", "--threads=0", "--threads 0: expected"},
        {"simulate", "-j=4097", "-j 4097: expected"},
        {"optimize", "--frobnicate=2", "unknown option '--frobnicate=2'"},
    };
    static const char *const problems[] = {
        DESIGN, KO_SOURCE_DIR "/problems/thesis_joint_line.yaml",
        KO_SOURCE_DIR "/problems/hinged_simulator.yaml"};
    char dir[512];
    snprintf(dir, sizeof dir, "%s/optname", tmpdir);
    for (size_t i = 0; i < sizeof cases / sizeof cases[0]; i++) {
        const char *pb = !strcmp(cases[i][0], "optimize") ? problems[0]
                         : !strcmp(cases[i][0], "study")  ? problems[1]
                                                          : problems[2];
        cli_result r = cli_run(cases[i][0], pb, "-o", dir, cases[i][1], NULL);
        assert_int_equal(r.status, 2);
        assert_contains(r.err, cases[i][2]);
        cli_free(&r);
    }
    assert_int_not_equal(access(dir, F_OK), 0);
}

static void grid_says_when_it_runs_fewer_designs(void **state)
{
    (void)state;
    char dir[512];
    snprintf(dir, sizeof dir, "%s/grid", tmpdir);
    /* 5 variables: 2^5 = 32 <= 40 < 3^5 */
    cli_result r = cli_run("optimize", DESIGN, "-o", dir, "--budget", "40",
                           "-a", "grid", "--no-curves", NULL);
    assert_int_equal(r.status, 0);
    assert_contains(r.err, "note: a full grid of 5 variables at 2 levels is "
                           "32 designs, 8 fewer than the budget of 40 (the "
                           "next, 3 levels, is 243)");
    assert_contains(r.err, "32 designs evaluated");
    cli_free(&r);
    /* an exact grid says nothing */
    snprintf(dir, sizeof dir, "%s/grid32", tmpdir);
    r = cli_run("optimize", DESIGN, "-o", dir, "--budget", "32", "-a", "grid",
                "--no-curves", NULL);
    assert_int_equal(r.status, 0);
    assert_null(strstr(r.err, "note:"));
    cli_free(&r);
}

static void dash_is_refused_where_it_is_no_stream(void **state)
{
    (void)state;
    char here[512];
    assert_non_null(getcwd(here, sizeof here));
    assert_int_equal(chdir(tmpdir), 0);
    cli_result r = cli_run("sweep", THESIS, "--plot", "-", NULL);
    assert_int_equal(r.status, 2);
    assert_contains(r.err, "--plot -: the plot goes to a file");
    assert_string_equal(r.out, "");
    cli_free(&r);
    r = cli_run("evaluate", DESIGN, "--curves", "-", NULL);
    assert_int_equal(r.status, 2);
    assert_contains(r.err, "--curves -: the curves go to a file");
    cli_free(&r);
    assert_int_not_equal(access("-", F_OK), 0); /* no file named "-" */
    assert_int_equal(chdir(here), 0);
}

int main(void)
{
    const struct CMUnitTest tests[] = {
        cmocka_unit_test(misspelt_required_key_is_named_with_the_real_one),
        cmocka_unit_test(misspelt_optional_key_gets_the_nearest),
        cmocka_unit_test(far_or_valid_keys_are_not_taken_for_typos),
        cmocka_unit_test(budget_takes_scientific_forms_and_states_limits),
        cmocka_unit_test(threads_refusal_states_both_limits),
        cmocka_unit_test(option_value_errors_name_the_option_once),
        cmocka_unit_test(grid_says_when_it_runs_fewer_designs),
        cmocka_unit_test(dash_is_refused_where_it_is_no_stream),
        cmocka_unit_test(fingerprint_is_what_the_file_means),
        cmocka_unit_test(resume_survives_comments_and_formatting),
    };
    return cmocka_run_group_tests(tests, setup, teardown);
}
