/*
 * test_optimizers.c - NLopt and Ipopt searches on the shipped hinge design
 * problem (issue 7).
 *
 * What must hold: an optimizer's front is byte-identical on one and two
 * threads (stochastic algorithms too: each subproblem is seeded from the
 * run's seed and its own number); a run killed with SIGKILL in the middle
 * of a round of subproblems and resumed ends exactly as an uninterrupted
 * run (NLopt and Ipopt, whose chain carries its dual solution across the
 * kill); a subproblem that meets failing designs goes on and the run
 * completes; every design an optimizer evaluated re-evaluates bit for bit
 * with `kneeopt evaluate --set`; --algorithm and --opt are validated; and
 * the optimizers reach the quality the issue measured with other tools.
 *
 * Reference figures (issue 7, measured independently of this code: the
 * union of many optimizer runs, pagmo NSGA-II, NLopt through SciPy-style
 * drivers): best known front hypervolume 107.63 with the problem's own
 * reference point; Sobol 100,000 designs 104.86.
 */
#include <setjmp.h>
#include <stdarg.h>
#include <stddef.h>
#include <stdint.h>
#include <cmocka.h>

#include <fcntl.h>
#include <math.h>
#include <signal.h>
#include <spawn.h>
#include <sys/wait.h>
#include <time.h>

#include "support/cli_run.h"
#include "support/store_text.h"

#define DESIGN KO_SOURCE_DIR "/problems/hinge_design.yaml"
#define BEST_KNOWN_HV 107.63

extern char **environ;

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

static char *read_in(const char *dir, const char *name)
{
    char p[512];
    snprintf(p, sizeof p, "%s/%s", dir, name);
    return slurp_file(p);
}

/* A number after "key": in run.json. */
static double json_num(const char *json, const char *key)
{
    char pat[96];
    snprintf(pat, sizeof pat, "\"%s\": ", key);
    const char *s = strstr(json, pat);
    return s ? strtod(s + strlen(pat), NULL) : NAN;
}

/* Runs the real executable; argv after "optimize DESIGN -o dir". */
static pid_t spawn_opt(const char *dir, const char *const *extra)
{
    const char *argv[32] = {KO_KNEEOPT_EXE, "optimize",   DESIGN, "-o", dir,
                            "-q",           "--no-curves"};
    int n = 7;
    for (int i = 0; extra[i] && n < 31; i++)
        argv[n++] = extra[i];
    argv[n] = NULL;
    pid_t pid;
    posix_spawn_file_actions_t fa;
    posix_spawn_file_actions_init(&fa);
    posix_spawn_file_actions_addopen(&fa, 2, "/dev/null", O_WRONLY, 0);
    int rc = posix_spawn(&pid, KO_KNEEOPT_EXE, &fa, NULL, (char *const *)argv,
                         environ);
    posix_spawn_file_actions_destroy(&fa);
    assert_int_equal(rc, 0);
    return pid;
}

static int run_opt(const char *dir, const char *const *extra)
{
    int status;
    waitpid(spawn_opt(dir, extra), &status, 0);
    return WIFEXITED(status) ? WEXITSTATUS(status) : -1;
}

/* Two runs wrote the same pareto.csv and evaluations.csv, byte for byte,
 * and a front of at least one design. */
static void assert_same_outputs(const char *d1, const char *d2)
{
    static const char *const files[] = {"pareto.csv", "evaluations.csv"};
    for (int f = 0; f < 2; f++) {
        char *a = read_in(d1, files[f]), *b = read_in(d2, files[f]);
        assert_non_null(a);
        assert_non_null(b);
        assert_non_null(strchr(strchr(a, '\n') + 1, '\n')); /* a row */
        assert_string_equal(a, b);
        free(a);
        free(b);
    }
}

/* Lines of the log that close a round ("# round R end"). */
static int rounds_logged(const char *dir)
{
    char *log = store_text(dir);
    int n = 0;
    for (const char *s = log; s && (s = strstr(s, " end\n")); s++)
        n++;
    free(log);
    return n;
}

static void nlopt_fronts_are_identical_on_one_and_two_threads(void **state)
{
    (void)state;
    /* exact gradients, finite differences, a stochastic global method */
    static const char *const algs[] = {"nlopt:slsqp", "nlopt:slsqp",
                                       "nlopt:isres"};
    static const char *const opts[] = {"gradient=exact", "gradient=differences",
                                       "population=0"};
    for (int a = 0; a < 3; a++) {
        char d1[300], d2[300];
        snprintf(d1, sizeof d1, "%s/threads_%d_1", tmpdir, a);
        snprintf(d2, sizeof d2, "%s/threads_%d_2", tmpdir, a);
        const char *x1[] = {"--algorithm", algs[a],     "--budget",
                            "1200",        "--threads", "1",
                            "--opt",       opts[a],     NULL};
        const char *x2[] = {"--algorithm", algs[a],     "--budget",
                            "1200",        "--threads", "2",
                            "--opt",       opts[a],     NULL};
        assert_int_equal(run_opt(d1, x1), 0);
        assert_int_equal(run_opt(d2, x2), 0);
        assert_same_outputs(d1, d2);
        /* more than one round ran in parallel */
        assert_true(rounds_logged(d1) >= 2);
    }
}

/* Kills a run once `rounds` rounds are in its log (and the next has
 * begun), resumes it, and compares with an uninterrupted run. */
static void kill_and_resume_as(const char *tag, const char *const *extra,
                               const char *const *again, int rounds);

static void kill_and_resume(const char *tag, const char *const *extra,
                            int rounds)
{
    kill_and_resume_as(tag, extra, extra, rounds);
}

/* As kill_and_resume, the resumed run given the options `again`. */
static void kill_and_resume_as(const char *tag, const char *const *extra,
                               const char *const *again, int rounds)
{
    char df[300], dk[300];
    snprintf(df, sizeof df, "%s/%s_full", tmpdir, tag);
    snprintf(dk, sizeof dk, "%s/%s_killed", tmpdir, tag);
    assert_int_equal(run_opt(df, extra), 0);
    int total = rounds_logged(df);
    assert_true(total > rounds); /* else the kill could not be mid-run */

    pid_t pid = spawn_opt(dk, extra);
    struct timespec ts = {0, 1000000};
    int status, exited = 0;
    while (rounds_logged(dk) < rounds) {
        if (waitpid(pid, &status, WNOHANG) == pid) {
            exited = 1;
            break;
        }
        nanosleep(&ts, NULL);
    }
    assert_false(exited);
    kill(pid, SIGKILL);
    waitpid(pid, &status, 0);
    assert_true(WIFSIGNALED(status));
    int at_kill = rounds_logged(dk);
    assert_true(at_kill >= rounds && at_kill < total);
    /* nothing half-written: pareto.csv, written after the first batch
     * and at each refresh by rename, is absent or whole */
    char *pk = read_in(dk, "pareto.csv");
    assert_true(!pk || csv_is_whole(pk, "index"));
    free(pk);

    const char *resume[32];
    int n = 0;
    for (; again[n]; n++)
        resume[n] = again[n];
    resume[n++] = "--resume";
    resume[n] = NULL;
    assert_int_equal(run_opt(dk, resume), 0);
    assert_same_outputs(df, dk);
    char *rj = read_in(dk, "run.json");
    assert_true(json_num(rj, "resumed_from") > 0);
    assert_non_null(strstr(rj, "\"status\": \"complete\""));
    free(rj);
}

static void nlopt_run_killed_mid_round_resumes_to_the_same_front(void **state)
{
    (void)state;
    const char *x[] = {"--algorithm", "nlopt:cobyla", "--budget",
                       "2500",        "--threads",    "2",
                       NULL};
    kill_and_resume("cobyla", x, 2);
}

/* The options are compared in a canonical form: a resume may give them
 * in another order and spelling (reported by a new user: the pasted
 * command failed on the order of two --opt). */
static void resume_accepts_options_reordered_and_respelled(void **state)
{
    (void)state;
    const char *x[] = {"--algorithm", "nlopt:cobyla",  "--budget",
                       "2500",        "--opt",         "subproblems=24",
                       "--opt",       "min_gap=0.001", NULL};
    const char *y[] = {"--budget",     "2500",           "--opt",
                       "min_gap=1e-3", "--algorithm",    "nlopt:cobyla",
                       "--opt",        "subproblems=24", NULL};
    kill_and_resume_as("respelled", x, y, 2);
}

static void ipopt_chain_killed_resumes_to_the_same_front(void **state)
{
    (void)state;
    /* rounds 0-1 are the anchors; the kill falls inside the warm-started
     * chain, whose next subproblem needs the dual solution from the log */
    const char *x[] = {"--algorithm", "ipopt",         "--budget", "800",
                       "--opt",       "subproblems=8", NULL};
    kill_and_resume("ipopt", x, 3);
}

static const char *nth_field(const char *line, int col)
{
    for (int i = 0; i < col; i++)
        line = strchr(line, ',') + 1;
    return line;
}

static void
subproblems_step_over_failing_designs_and_every_design_reevaluates(void **state)
{
    (void)state;
    char d[300];
    snprintf(d, sizeof d, "%s/slsqp", tmpdir);
    const char *x[] = {"--algorithm", "nlopt:slsqp", "--budget", "2500", NULL};
    assert_int_equal(run_opt(d, x), 0);
    char *rj = read_in(d, "run.json");
    assert_non_null(strstr(rj, "\"status\": \"complete\""));
    /* the low-Fr anchor runs into designs whose patella leaves its
     * surface (the sweep fails near 89 deg); the subproblems go on */
    char *ev = read_in(d, "evaluations.csv");
    int failed = 0, after = 0, rows = 0;
    int creason = csv_column(ev, "reason");
    for (const char *l = strchr(ev, '\n') + 1; *l; l = strchr(l, '\n') + 1) {
        rows++;
        int f = !strncmp(nth_field(l, creason), "frames_failed", 13);
        after += failed > 0 && !f;
        failed += f;
    }
    assert_true(failed > 0);
    assert_true(after > 100); /* feasible work after the first failure */
    assert_true(json_num(rj, "subproblems_solved") >= 20);
    assert_int_equal((int)json_num(rj, "evaluations"), rows);

    /* every row is an ordinary design: `evaluate --set` gives the same
     * bits (25 rows spread over the log) */
    int stride = rows / 25 > 1 ? rows / 25 : 1;
    static const char *const keys[] = {"hinge.x", "hinge.y", "ligament.length",
                                       "shape.distal", "shape.trochlea"};
    int cma = csv_column(ev, "ma_eff_mean"), cfr = csv_column(ev, "Fr_max");
    int cfe = csv_column(ev, "feasible"), checked = 0, k = 0;
    for (const char *l = strchr(ev, '\n') + 1; *l;
         l = strchr(l, '\n') + 1, k++) {
        if (k % stride)
            continue;
        char sets[5][96];
        for (int j = 0; j < 5; j++) {
            const char *v = nth_field(l, csv_column(ev, keys[j]));
            snprintf(sets[j], sizeof sets[j], "%s=%.*s", keys[j],
                     (int)strcspn(v, ","), v);
        }
        cli_result e =
            cli_run("evaluate", DESIGN, "--set", sets[0], "--set", sets[1],
                    "--set", sets[2], "--set", sets[3], "--set", sets[4], NULL);
        const char *row = strchr(e.out, '\n') + 1;
        int fe = atoi(nth_field(row, csv_column(e.out, "feasible")));
        assert_int_equal(fe, atoi(nth_field(l, cfe)));
        assert_int_equal(e.status, fe ? 0 : 1); /* 1: infeasible */
        if (fe) {
            assert_true(strtod(nth_field(row, csv_column(e.out, "ma_eff_mean")),
                               NULL) == strtod(nth_field(l, cma), NULL));
            assert_true(strtod(nth_field(row, csv_column(e.out, "Fr_max")),
                               NULL) == strtod(nth_field(l, cfr), NULL));
        }
        cli_free(&e);
        checked++;
    }
    assert_true(checked >= 20);
    free(rj), free(ev);
}

static void algorithms_and_options_are_validated(void **state)
{
    (void)state;
    char d[300];
    snprintf(d, sizeof d, "%s/bad", tmpdir);
    cli_result r = cli_run("optimize", DESIGN, "-o", d, "--algorithm",
                           "nlopt:nelder-mead", NULL);
    assert_int_equal(r.status, 2);
    /* the message lists the valid names */
    assert_non_null(strstr(r.err, "nlopt:slsqp"));
    assert_non_null(strstr(r.err, "ipopt"));
    cli_free(&r);
    r = cli_run("optimize", DESIGN, "-o", d, "--algorithm", "nlopt:cobyla",
                "--opt", "subproblem=3", NULL);
    assert_int_equal(r.status, 2);
    assert_non_null(strstr(r.err, "subproblem=3"));
    assert_non_null(strstr(r.err, "subproblems")); /* the valid ones */
    cli_free(&r);
    r = cli_run("optimize", DESIGN, "-o", d, "--algorithm", "ipopt", "--opt",
                "tol=-1", NULL);
    assert_int_equal(r.status, 2);
    assert_non_null(strstr(r.err, "tol=-1"));
    cli_free(&r);
    r = cli_run("optimize", DESIGN, "-o", d, "--algorithm", "sobol", "--opt",
                "subproblems=3", NULL);
    assert_int_equal(r.status, 2);
    cli_free(&r);
    r = cli_run("optimize", DESIGN, "-o", d, "--opt", "novalue", NULL);
    assert_int_equal(r.status, 2);
    cli_free(&r);
}

/* design.optimizer in the problem file: defaults that the command line
 * overrides; its mistakes are named by file, line and key. */
static void problem_file_optimizer_section(void **state)
{
    (void)state;
    char pf[300], d1[300], d2[300], bad[300];
    snprintf(pf, sizeof pf, "%s/with_optimizer.yaml", tmpdir);
    snprintf(d1, sizeof d1, "%s/file_opt", tmpdir);
    snprintf(d2, sizeof d2, "%s/file_opt_cli", tmpdir);
    write_file(pf, "base: " DESIGN "\n"
                   "design:\n"
                   "  optimizer:\n"
                   "    algorithm: nlopt:cobyla\n"
                   "    options: {subproblems: 3, per_round: 2}\n");
    cli_result r = cli_run("optimize", pf, "-o", d1, "-q", "--no-curves",
                           "--budget", "600", NULL);
    assert_int_equal(r.status, 0);
    cli_free(&r);
    char *rj = read_in(d1, "run.json");
    assert_non_null(strstr(rj, "\"algorithm\": \"nlopt:cobyla\""));
    assert_true(json_num(rj, "subproblems_solved") == 3);
    free(rj);
    /* --opt overrides the file's value of the same key */
    r = cli_run("optimize", pf, "-o", d2, "-q", "--no-curves", "--budget",
                "600", "--opt", "subproblems=4", NULL);
    assert_int_equal(r.status, 0);
    cli_free(&r);
    rj = read_in(d2, "run.json");
    assert_true(json_num(rj, "subproblems_solved") == 4);
    free(rj);
    /* a bad value in the file: its file, line and key */
    snprintf(bad, sizeof bad, "%s/bad_opt", tmpdir);
    write_file(pf, "base: " DESIGN "\n"
                   "design:\n"
                   "  optimizer:\n"
                   "    algorithm: nlopt:slsqp\n"
                   "    options:\n"
                   "      window: 7\n");
    r = cli_run("optimize", pf, "-o", bad, NULL);
    assert_int_equal(r.status, 2);
    assert_non_null(strstr(r.err, "with_optimizer.yaml:6"));
    assert_non_null(strstr(r.err, "design.optimizer.options.window"));
    cli_free(&r);
    /* an unknown algorithm in the file */
    write_file(pf, "base: " DESIGN "\n"
                   "design:\n"
                   "  optimizer: {algorithm: nlopt:newton}\n");
    r = cli_run("optimize", pf, "-o", bad, NULL);
    assert_int_equal(r.status, 2);
    assert_non_null(strstr(r.err, "with_optimizer.yaml:3"));
    assert_non_null(strstr(r.err, "nlopt:slsqp")); /* the valid names */
    cli_free(&r);
}

/* What an edit of the store removes: a line of a marker block that
 * starts with `line`, or (line NULL) the rows block after the marker
 * block that contains `after`. */
typedef struct store_cut {
    const char *line, *after;
    int seen, done;
} store_cut;

/* The first occurrence of text in buf[0, len), or NULL. */
static unsigned char *find_text(unsigned char *buf, size_t len,
                                const char *text)
{
    size_t n = strlen(text);
    for (size_t i = 0; i + n <= len; i++)
        if (!memcmp(buf + i, text, n))
            return buf + i;
    return NULL;
}

static int cut_block(ko_store_block *b, unsigned char *buf, size_t *len,
                     void *ctx)
{
    store_cut *c = ctx;
    if (c->done)
        return 0;
    if (b->type == KO_STORE_MARKER && c->line) {
        unsigned char *at = find_text(buf, *len, c->line);
        if (at) {
            unsigned char *nl = memchr(at, '\n', *len - (size_t)(at - buf));
            size_t cut = (size_t)(nl - at) + 1;
            memmove(at, at + cut, *len - (size_t)(at - buf) - cut);
            *len -= cut;
            c->done = 1;
        }
        return 0;
    }
    if (b->type == KO_STORE_MARKER && !c->line &&
        find_text(buf, *len, c->after))
        c->seen = 1;
    if (b->type == KO_STORE_ROWS && c->seen) {
        c->done = 1;
        return 1;
    }
    return 0;
}

/* Regression (review of issue 7): an edited log resumed with exit 0 and
 * another front: a task line deleted, a row of a closed round deleted.
 * Both must be refused, naming the store, even when the edit comes with
 * sound checksums. */
static void edited_log_markers_are_refused_not_mixed(void **state)
{
    (void)state;
    const char *x[] = {"--algorithm", "nlopt:cobyla",  "--budget", "900",
                       "--opt",       "subproblems=6", NULL};
    const char *xr[] = {"--algorithm", "nlopt:cobyla",  "--budget", "900",
                        "--opt",       "subproblems=6", "--resume", NULL};
    for (int variant = 0; variant < 2; variant++) {
        char d[300];
        snprintf(d, sizeof d, "%s/edited%d", tmpdir, variant);
        assert_int_equal(run_opt(d, x), 0);
        /* the second task line of round 0, or round 1's rows */
        store_cut c = {variant == 0 ? "# round 0 task 1 " : NULL,
                       "# round 0 end", 0, 0};
        assert_int_equal(store_edit(d, cut_block, &c), 0);
        assert_true(c.done);
        cli_result r =
            cli_run("optimize", DESIGN, "-o", d, "-q", "--no-curves", xr[0],
                    xr[1], xr[2], xr[3], xr[4], xr[5], xr[6], NULL);
        assert_int_equal(r.status, 2);
        assert_non_null(strstr(r.err, "evaluations.bin"));
        cli_free(&r);
    }
}

/* Regression (review of issue 7): --budget 1 evaluated 2 designs, and a
 * small budget was shared over 32 starved subproblems (budget 100: 18
 * designs).  Now the budget is a ceiling that a small run uses. */
static void small_budgets_are_used_and_never_exceeded(void **state)
{
    (void)state;
    static const char *const budgets[] = {"1", "100", "300"};
    for (int i = 0; i < 3; i++) {
        char d[300];
        snprintf(d, sizeof d, "%s/budget%d", tmpdir, i);
        const char *x[] = {"--algorithm", "nlopt:slsqp", "--budget", budgets[i],
                           NULL};
        assert_int_equal(run_opt(d, x), 0);
        char *rj = read_in(d, "run.json");
        double ev = json_num(rj, "evaluations"), b = atof(budgets[i]);
        assert_true(ev <= b);
        assert_true(ev >= 0.9 * b); /* the budget is spent, not left */
        free(rj);
    }
}

/* Regression (review of issue 7): with no feasible design after the
 * anchors the Ipopt chain kept no rows at all (m = 0) and "solved" empty
 * subproblems.  It must keep every row. */
static void ipopt_chain_without_a_front_keeps_its_rows(void **state)
{
    (void)state;
    char pf[300], d[300];
    snprintf(pf, sizeof pf, "%s/infeasible.yaml", tmpdir);
    snprintf(d, sizeof d, "%s/ipopt_infeasible", tmpdir);
    /* every design infeasible (the patellar angle never reaches 100 deg),
     * the nominal still assembles; a reference point since the nominal
     * is infeasible */
    write_file(pf, "base: " DESIGN "\n"
                   "design:\n"
                   "  constraints:\n"
                   "    patellar_angle: {min: 100, max: 180}\n"
                   "  reference_point: {ma_eff_mean: 3.5, Fr_max: 1300}\n");
    cli_result r =
        cli_run("optimize", pf, "-o", d, "-q", "--no-curves", "--algorithm",
                "ipopt", "--budget", "300", "--opt", "subproblems=4", NULL);
    /* no feasible design: it says so and exits 1 (issue 9) */
    assert_int_equal(r.status, 1);
    assert_non_null(strstr(r.err, "none of the"));
    cli_free(&r);
    char *text = store_text(d);
    assert_non_null(text);
    int chain = 0;
    for (const char *s = strstr(text, " g "); s; s = strstr(s + 1, " g ")) {
        assert_true(atoi(s + 3) > 0); /* rows kept */
        chain++;
    }
    assert_true(chain >= 1);
    free(text);
}

static void cobyla_reaches_the_best_known_front(void **state)
{
    (void)state;
    char d[300];
    snprintf(d, sizeof d, "%s/quality", tmpdir);
    const char *x[] = {"--algorithm", "nlopt:cobyla", "--budget", "5000", NULL};
    assert_int_equal(run_opt(d, x), 0);
    char *rj = read_in(d, "run.json");
    double hv = json_num(rj, "hypervolume");
    /* 99.5 % of the best known front with a twentieth of the designs of
     * the 100,000-design Sobol search (which reaches 97.4 %), and not
     * above it by more than the figures' rounding allows */
    assert_true(hv >= 0.995 * BEST_KNOWN_HV);
    assert_true(hv <= 1.002 * BEST_KNOWN_HV);
    assert_true(json_num(rj, "evaluations") <= 5000);
    free(rj);
}

int main(void)
{
    const struct CMUnitTest tests[] = {
        cmocka_unit_test(nlopt_fronts_are_identical_on_one_and_two_threads),
        cmocka_unit_test(nlopt_run_killed_mid_round_resumes_to_the_same_front),
        cmocka_unit_test(ipopt_chain_killed_resumes_to_the_same_front),
        cmocka_unit_test(resume_accepts_options_reordered_and_respelled),
        cmocka_unit_test(
            subproblems_step_over_failing_designs_and_every_design_reevaluates),
        cmocka_unit_test(algorithms_and_options_are_validated),
        cmocka_unit_test(problem_file_optimizer_section),
        cmocka_unit_test(edited_log_markers_are_refused_not_mixed),
        cmocka_unit_test(small_budgets_are_used_and_never_exceeded),
        cmocka_unit_test(ipopt_chain_without_a_front_keeps_its_rows),
        cmocka_unit_test(cobyla_reaches_the_best_known_front),
    };
    return cmocka_run_group_tests(tests, setup, teardown);
}
