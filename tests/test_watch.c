/*
 * test_watch.c - a night that can be watched (issue 9, item 4, and the
 * small things of item 7 around it).
 *
 * What broke: while running only the log existed and run.json said
 * "running" with 0 evaluations; SIGHUP killed the run with no outputs;
 * after a kill run.json said "running" for ever; the Ctrl-C hint left out
 * options the fingerprint checks; the budget was fingerprinted, so a
 * finished Sobol night could not be extended; a search with no feasible
 * design exited 0 and no run said why its designs were infeasible;
 * --progress --quiet was taken; study progress into a file was one line of
 * carriage returns; --threads above the core count went unremarked.
 */
#include <setjmp.h>
#include <stdarg.h>
#include <stddef.h>
#include <stdint.h>
#include <cmocka.h>

#include <sys/stat.h>
#include <time.h>

#include "support/cli_run.h"
#include "support/spawn_run.h"

#define DESIGN KO_SOURCE_DIR "/problems/hinge_design.yaml"
#define STUDY KO_SOURCE_DIR "/problems/thesis_hinge_ap.yaml"

static char tmpdir[256];

static int setup(void **state)
{
    (void)state;
    make_tmpdir(tmpdir, sizeof tmpdir);
    /* the outputs refreshed every 0.2 s instead of every minute, for the
     * runs started here */
    setenv("KNEEOPT_REFRESH_SECONDS", "0.2", 1);
    return tmpdir[0] ? 0 : -1;
}

static int teardown(void **state)
{
    (void)state;
    return remove_tmpdir(tmpdir);
}

/* The number after "key": in a JSON text, or -1 (absent or null). */
static double json_num(const char *json, const char *key)
{
    char k[80];
    snprintf(k, sizeof k, "\"%s\": ", key);
    const char *s = json ? strstr(json, k) : NULL;
    if (!s || !strncmp(s + strlen(k), "null", 4))
        return -1;
    return strtod(s + strlen(k), NULL);
}

static void sleep_ms(long ms)
{
    struct timespec ts = {ms / 1000, (ms % 1000) * 1000000};
    nanosleep(&ts, NULL);
}

/* Waits (up to about 20 s) until run.json in dir says "running" with
 * some evaluations, the process still alive; returns its text. */
static char *wait_running(const char *dir, pid_t pid)
{
    for (int i = 0; i < 4000; i++) {
        char *j = read_in(dir, "run.json");
        if (j && strstr(j, "\"status\": \"running\"") &&
            json_num(j, "evaluations") > 0)
            return j;
        free(j);
        assert_int_equal(waitpid(pid, NULL, WNOHANG), 0);
        sleep_ms(5);
    }
    fail_msg("run.json never showed the run going");
    return NULL;
}

static void outputs_are_refreshed_while_running(void **state)
{
    (void)state;
    char dir[300];
    snprintf(dir, sizeof dir, "%s/watched", tmpdir);
    const char *a[] = {"optimize", DESIGN,      "-o", dir,  "--budget",
                       "40000",    "--threads", "1",  "-q", NULL};
    pid_t pid = spawn_kneeopt(a, NULL);
    char *j = wait_running(dir, pid);
    /* counts, rate, time left and the reasons so far, and the front */
    assert_true(json_num(j, "evaluations") >= 1);
    assert_true(json_num(j, "rate_per_s") > 0);
    assert_true(json_num(j, "eta_s") > 0);
    assert_true(json_num(j, "pid") == (double)pid);
    assert_non_null(strstr(j, "\"infeasible\": {\""));
    free(j);
    char *pareto = read_in(dir, "pareto.csv"), *svg = read_in(dir, "front.svg");
    assert_non_null(pareto);
    assert_true(!strncmp(pareto, "index,", 6));
    assert_non_null(svg);
    free(pareto);
    free(svg);
    /* and again later, with more */
    char *j0 = read_in(dir, "run.json");
    double first = json_num(j0, "evaluations");
    free(j0);
    for (int i = 0; i < 4000; i++) {
        char *k = read_in(dir, "run.json");
        double n = json_num(k, "evaluations");
        free(k);
        if (n > first)
            break;
        assert_int_equal(waitpid(pid, NULL, WNOHANG), 0);
        sleep_ms(5);
    }
    kill(pid, SIGINT);
    assert_int_equal(wait_exit(pid), 130);
    j = read_in(dir, "run.json");
    assert_true(json_num(j, "evaluations") > first);
    assert_non_null(strstr(j, "\"status\": \"interrupted\""));
    assert_true(json_num(j, "eta_s") < 0); /* null once stopped */
    free(j);
}

/* Regression: the first refresh came a minute into the run, and
 * `kneeopt report` of a run in its first minute failed ("pareto.csv:
 * cannot open").  With the interval at an hour, pareto.csv must still
 * appear after the first batch, and the report be made from it. */
static void the_front_is_written_after_the_first_batch(void **state)
{
    (void)state;
    char dir[300], html[340];
    snprintf(dir, sizeof dir, "%s/young", tmpdir);
    snprintf(html, sizeof html, "%s/young.html", tmpdir);
    setenv("KNEEOPT_REFRESH_SECONDS", "3600", 1);
    const char *a[] = {"optimize", DESIGN,      "-o", dir,  "--budget",
                       "400000",   "--threads", "1",  "-q", NULL};
    pid_t pid = spawn_kneeopt(a, NULL);
    setenv("KNEEOPT_REFRESH_SECONDS", "0.2", 1);
    free(wait_running(dir, pid));
    char *pareto = NULL;
    for (int i = 0; i < 4000 && !pareto; i++) {
        pareto = read_in(dir, "pareto.csv");
        if (!pareto) {
            assert_int_equal(waitpid(pid, NULL, WNOHANG), 0);
            sleep_ms(5);
        }
    }
    assert_non_null(pareto);
    assert_true(!strncmp(pareto, "index,", 6));
    free(pareto);
    cli_result r = cli_run("report", dir, "-o", html, "-q", NULL);
    assert_int_equal(r.status, 0);
    cli_free(&r);
    kill(pid, SIGINT);
    assert_int_equal(wait_exit(pid), 130);
}

static void sighup_stops_cleanly_like_sigint(void **state)
{
    (void)state;
    char dir[300], errf[320];
    snprintf(dir, sizeof dir, "%s/hup", tmpdir);
    snprintf(errf, sizeof errf, "%s/hup.err", tmpdir);
    const char *a[] = {"optimize", DESIGN,      "-o", dir, "--budget",
                       "40000",    "--threads", "1",  NULL};
    pid_t pid = spawn_kneeopt(a, errf);
    free(wait_running(dir, pid));
    kill(pid, SIGHUP);
    assert_int_equal(wait_exit(pid), 130);
    char *j = read_in(dir, "run.json"), *e = slurp_file(errf);
    assert_non_null(strstr(j, "\"status\": \"interrupted\""));
    assert_non_null(strstr(e, "kneeopt: continue with:"));
    free(j);
    free(e);
    char *pareto = read_in(dir, "pareto.csv");
    assert_non_null(pareto);
    free(pareto);
}

static void run_json_says_interrupted_after_a_kill_9(void **state)
{
    (void)state;
    char dir[300];
    snprintf(dir, sizeof dir, "%s/killed", tmpdir);
    const char *a[] = {"optimize", DESIGN,      "-o", dir,  "--budget",
                       "40000",    "--threads", "1",  "-q", NULL};
    pid_t pid = spawn_kneeopt(a, NULL);
    free(wait_running(dir, pid));
    kill(pid, SIGKILL);
    assert_int_equal(wait_exit(pid), 128 + SIGKILL);
    /* the next run into it (refused: no --resume) sets the record right */
    cli_result r =
        cli_run("optimize", DESIGN, "-o", dir, "--budget", "40000", "-q", NULL);
    assert_int_equal(r.status, 2);
    cli_free(&r);
    char *j = read_in(dir, "run.json");
    assert_non_null(strstr(j, "\"status\": \"interrupted\""));
    assert_null(strstr(j, "\"running\""));
    free(j);
}

/* The "continue with:" command printed on standard error. */
static char *resume_hint(const char *errtext)
{
    const char *s = strstr(errtext, "continue with:\n  ");
    assert_non_null(s);
    s += strlen("continue with:\n  ");
    size_t n = strcspn(s, "\n");
    char *cmd = malloc(n + 1);
    memcpy(cmd, s, n);
    cmd[n] = '\0';
    return cmd;
}

static void
resume_hint_repeats_every_option_the_fingerprint_checks(void **state)
{
    (void)state;
    char dir[300], errf[320], whole[300];
    snprintf(dir, sizeof dir, "%s/hint", tmpdir);
    snprintf(whole, sizeof whole, "%s/hint_whole", tmpdir);
    snprintf(errf, sizeof errf, "%s/hint.err", tmpdir);
    /* options in their short and --key=value spellings */
    const char *a[] = {"optimize", DESIGN, "-o", dir,  "-n",  "3000",
                       "--seed=7", "-j",   "1",  "-a", "lhs", NULL};
    pid_t pid = spawn_kneeopt(a, errf);
    free(wait_running(dir, pid));
    kill(pid, SIGINT);
    assert_int_equal(wait_exit(pid), 130);
    char *e = slurp_file(errf), *cmd = resume_hint(e);
    assert_non_null(strstr(cmd, " --algorithm lhs"));
    assert_non_null(strstr(cmd, " --budget 3000"));
    assert_non_null(strstr(cmd, " --seed 7"));
    assert_non_null(strstr(cmd, " --resume"));
    assert_null(strstr(cmd, "-n 3000")); /* given once, not twice */
    /* pasted (with the build's kneeopt), it continues the run */
    char sh[2048];
    const char *rest = strchr(cmd, ' ');
    snprintf(sh, sizeof sh, "%s%s -q 2>/dev/null", KO_KNEEOPT_EXE, rest);
    assert_int_equal(system(sh), 0);
    cli_result r = cli_run("optimize", DESIGN, "-o", whole, "-n", "3000",
                           "--seed", "7", "-j", "1", "-a", "lhs", "-q", NULL);
    assert_int_equal(r.status, 0);
    cli_free(&r);
    char *p1 = read_in(dir, "pareto.csv"), *p2 = read_in(whole, "pareto.csv");
    assert_string_equal(p1, p2);
    free(p1);
    free(p2);
    free(cmd);
    free(e);
}

static void no_feasible_design_exits_1_and_names_the_reasons(void **state)
{
    (void)state;
    char dir[300];
    snprintf(dir, sizeof dir, "%s/none", tmpdir);
    cli_result r =
        cli_run("optimize", DESIGN, "-o", dir, "--budget", "64", "--set",
                "design.constraints.patellar_angle.max=0", NULL);
    assert_int_equal(r.status, 1);
    assert_non_null(strstr(r.err, "none of the 64 designs is feasible"));
    assert_non_null(strstr(r.err, "64 infeasible: "));
    assert_non_null(strstr(r.err, "patellar_angle"));
    cli_free(&r);
    char *j = read_in(dir, "run.json");
    const char *counts = strstr(j, "\"infeasible\": {");
    assert_non_null(counts);
    assert_non_null(strstr(counts, "\"patellar_angle\": "));
    free(j);
    /* a run with feasible designs lists its reasons in the summary */
    snprintf(dir, sizeof dir, "%s/some", tmpdir);
    r = cli_run("optimize", DESIGN, "-o", dir, "--budget", "200", NULL);
    assert_int_equal(r.status, 0);
    assert_non_null(strstr(r.err, " infeasible: "));
    assert_non_null(strstr(r.err, "frames_failed"));
    cli_free(&r);
}

static void reason_counts_survive_a_resume(void **state)
{
    (void)state;
    char dir[300], whole[300];
    snprintf(dir, sizeof dir, "%s/counts", tmpdir);
    snprintf(whole, sizeof whole, "%s/counts_whole", tmpdir);
    const char *a[] = {"optimize", DESIGN,      "-o", dir,  "--budget",
                       "3000",     "--threads", "1",  "-q", NULL};
    pid_t pid = spawn_kneeopt(a, NULL);
    free(wait_running(dir, pid));
    kill(pid, SIGKILL);
    wait_exit(pid);
    cli_result r = cli_run("optimize", DESIGN, "-o", dir, "--budget", "3000",
                           "--threads", "1", "-q", "--resume", NULL);
    assert_int_equal(r.status, 0);
    cli_free(&r);
    r = cli_run("optimize", DESIGN, "-o", whole, "--budget", "3000",
                "--threads", "1", "-q", NULL);
    assert_int_equal(r.status, 0);
    cli_free(&r);
    char *j1 = read_in(dir, "run.json"), *j2 = read_in(whole, "run.json");
    const char *c1 = strstr(j1, "\"infeasible\""),
               *c2 = strstr(j2, "\"infeasible\"");
    assert_non_null(c1);
    assert_non_null(c2);
    assert_memory_equal(c1, c2, strcspn(c2, "}"));
    free(j1);
    free(j2);
}

static void progress_quiet_threads_and_study_progress_lines(void **state)
{
    (void)state;
    char dir[300];
    snprintf(dir, sizeof dir, "%s/small", tmpdir);
    cli_result r =
        cli_run("optimize", DESIGN, "-o", dir, "--progress", "-q", NULL);
    assert_int_equal(r.status, 2);
    assert_non_null(strstr(r.err, "--progress and --quiet"));
    cli_free(&r);
    r = cli_run("study", STUDY, "-o", dir, "--progress", "--quiet", NULL);
    assert_int_equal(r.status, 2);
    cli_free(&r);
    /* progress into a file: whole lines, for a search too */
    char sdir[320];
    snprintf(sdir, sizeof sdir, "%s/small_search", tmpdir);
    r = cli_run("optimize", DESIGN, "-o", sdir, "--budget", "64", "--progress",
                NULL);
    assert_int_equal(r.status, 0);
    assert_non_null(strstr(r.err, "kneeopt: 64/64 designs"));
    assert_null(strchr(r.err, '\r'));
    cli_free(&r);

    r = cli_run("study", STUDY, "-o", dir, "--progress", NULL);
    assert_int_equal(r.status, 0);
    assert_non_null(strstr(r.err, "kneeopt: case 7/7"));
    assert_null(strchr(r.err, '\r'));
    cli_free(&r);
    /* more threads than cores: a note (and the same results) */
    r = cli_run("study", STUDY, "-o", dir, "--threads", "4096", NULL);
    assert_int_equal(r.status, 0);
    assert_non_null(strstr(r.err, "note: --threads 4096 is more than the"));
    cli_free(&r);
    r = cli_run("study", STUDY, "-o", dir, "--threads", "4096", "-q", NULL);
    assert_null(strstr(r.err, "note:"));
    cli_free(&r);
}

static void assert_same_run(const char *a, const char *b)
{
    static const char *const names[] = {"pareto.csv", "evaluations.csv",
                                        "front.svg", "curves"};
    for (size_t i = 0; i < sizeof names / sizeof names[0]; i++)
        if (same_in(a, b, names[i]))
            fail_msg("%s differs between %s and %s", names[i], a, b);
}

static void budget_extends_a_finished_or_interrupted_sobol_run(void **state)
{
    (void)state;
    char dir[300], whole[300], errf[320];
    /* finished at 800, extended to 1600: a 1600 run */
    snprintf(dir, sizeof dir, "%s/extend", tmpdir);
    snprintf(whole, sizeof whole, "%s/extend_whole", tmpdir);
    cli_result r = cli_run("optimize", DESIGN, "-o", dir, "--budget", "800",
                           "-j", "2", "-q", NULL);
    assert_int_equal(r.status, 0);
    cli_free(&r);
    r = cli_run("optimize", DESIGN, "-o", dir, "--budget", "1600", "-j", "2",
                "-q", "--resume", NULL);
    assert_int_equal(r.status, 0);
    cli_free(&r);
    r = cli_run("optimize", DESIGN, "-o", whole, "--budget", "1600", "-j", "2",
                "-q", NULL);
    assert_int_equal(r.status, 0);
    cli_free(&r);
    assert_same_run(dir, whole);
    char *j = read_in(dir, "run.json");
    assert_true(json_num(j, "evaluations") == 1600);
    assert_true(json_num(j, "budget") == 1600);
    free(j);
    /* never cut: a smaller budget than the log holds is refused */
    r = cli_run("optimize", DESIGN, "-o", dir, "--budget", "1000", "-q",
                "--resume", NULL);
    assert_int_equal(r.status, 2);
    assert_non_null(strstr(r.err, "a run is extended, never cut"));
    cli_free(&r);

    /* interrupted, then extended */
    snprintf(dir, sizeof dir, "%s/extend_stopped", tmpdir);
    snprintf(whole, sizeof whole, "%s/extend_stopped_whole", tmpdir);
    snprintf(errf, sizeof errf, "%s/extend.err", tmpdir);
    const char *a[] = {"optimize", DESIGN, "-o", dir,  "--budget",
                       "40000",    "-j",   "1",  "-q", NULL};
    pid_t pid = spawn_kneeopt(a, errf);
    free(wait_running(dir, pid));
    kill(pid, SIGINT);
    assert_int_equal(wait_exit(pid), 130);
    r = cli_run("optimize", DESIGN, "-o", dir, "--budget", "2400", "-j", "2",
                "-q", "--resume", NULL);
    assert_int_equal(r.status, 0);
    cli_free(&r);
    r = cli_run("optimize", DESIGN, "-o", whole, "--budget", "2400", "-j", "2",
                "-q", NULL);
    assert_int_equal(r.status, 0);
    cli_free(&r);
    assert_same_run(dir, whole);

    /* a Latin hypercube's designs depend on its budget: refused, saying
     * so */
    snprintf(dir, sizeof dir, "%s/extend_lhs", tmpdir);
    r = cli_run("optimize", DESIGN, "-o", dir, "--budget", "100", "-a", "lhs",
                "-q", NULL);
    assert_int_equal(r.status, 0);
    cli_free(&r);
    r = cli_run("optimize", DESIGN, "-o", dir, "--budget", "200", "-a", "lhs",
                "-q", "--resume", NULL);
    assert_int_equal(r.status, 2);
    assert_non_null(strstr(r.err, "a sobol run may be extended"));
    cli_free(&r);
}

int main(void)
{
    const struct CMUnitTest tests[] = {
        cmocka_unit_test(outputs_are_refreshed_while_running),
        cmocka_unit_test(the_front_is_written_after_the_first_batch),
        cmocka_unit_test(sighup_stops_cleanly_like_sigint),
        cmocka_unit_test(run_json_says_interrupted_after_a_kill_9),
        cmocka_unit_test(
            resume_hint_repeats_every_option_the_fingerprint_checks),
        cmocka_unit_test(no_feasible_design_exits_1_and_names_the_reasons),
        cmocka_unit_test(reason_counts_survive_a_resume),
        cmocka_unit_test(progress_quiet_threads_and_study_progress_lines),
        cmocka_unit_test(budget_extends_a_finished_or_interrupted_sobol_run),
    };
    return cmocka_run_group_tests(tests, setup, teardown);
}
