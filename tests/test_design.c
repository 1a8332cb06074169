/*
 * test_design.c - design problems, kneeopt evaluate and kneeopt optimize.
 *
 * What must hold (issue 4): evaluate agrees with a sweep of the same
 * design; the front does not depend on the thread count; a run killed
 * with SIGKILL and resumed ends with the same pareto.csv as an
 * uninterrupted run; SIGINT stops cleanly and writes the front so far;
 * every row of pareto.csv re-evaluates to the same objectives; a design
 * whose patella leaves its surface is infeasible with that reason; bad
 * design files give exit status 2 naming the file and line.
 */
#include <setjmp.h>
#include <stdarg.h>
#include <stddef.h>
#include <stdint.h>
#include <cmocka.h>

#include <math.h>
#include <fcntl.h>
#include <signal.h>
#include <spawn.h>
#include <sys/stat.h>
#include <sys/wait.h>
#include <time.h>

#include "support/cli_run.h"
#include "support/store_text.h"

#define DESIGN KO_SOURCE_DIR "/problems/hinge_design.yaml"

extern char **environ;

static char tmpdir[256];
static char *design_text;

static int setup(void **state)
{
    (void)state;
    make_tmpdir(tmpdir, sizeof tmpdir);
    design_text = slurp_file(DESIGN);
    return tmpdir[0] && design_text ? 0 : -1;
}

static int teardown(void **state)
{
    (void)state;
    free(design_text);
    return remove_tmpdir(tmpdir);
}

/* Field `col` of a CSV line as a double. */
static double field(const char *line, int col)
{
    for (int i = 0; i < col; i++)
        line = strchr(line, ',') + 1;
    return strtod(line, NULL);
}

static void evaluate_agrees_with_a_sweep_of_the_same_design(void **state)
{
    (void)state;
    cli_result e = cli_run("evaluate", DESIGN, "--set", "hinge.x=3.7", "--set",
                           "ligament.length=7.1", NULL);
    cli_result s = cli_run("sweep", DESIGN, "--set", "hinge.x=3.7", "--set",
                           "ligament.length=7.1", NULL);
    assert_int_equal(e.status, 0);
    assert_int_equal(s.status, 0);
    /* the aggregates computed here, independently, from the sweep CSV */
    int cma = csv_column(s.out, "ma_eff"), cfr = csv_column(s.out, "Fr");
    double sum = 0.0, frmax = -HUGE_VAL;
    int n = 0;
    for (const char *l = strchr(s.out, '\n') + 1; *l; l = strchr(l, '\n') + 1) {
        sum += field(l, cma);
        frmax = fmax(frmax, field(l, cfr));
        n++;
    }
    assert_int_equal(n, 451);
    const char *row = strchr(e.out, '\n') + 1;
    double mean = field(row, csv_column(e.out, "ma_eff_mean"));
    double fmx = field(row, csv_column(e.out, "Fr_max"));
    /* the sweep CSV has 12 significant digits */
    assert_true(fabs(mean - sum / n) < 1e-9 * fabs(mean));
    assert_true(fabs(fmx - frmax) < 1e-9 * fmx);
    assert_true(field(row, csv_column(e.out, "feasible")) == 1.0);
    cli_free(&e);
    cli_free(&s);
}

static void patella_leaving_its_surface_makes_a_design_infeasible(void **state)
{
    (void)state;
    /* a short ligament with a high hinge: at deep flexion the contact
     * point reaches the superior end of the patellar surface */
    cli_result e = cli_run("evaluate", DESIGN, "--set", "ligament.length=6.6",
                           "--set", "hinge.y=6.5", "--json", NULL);
    assert_int_equal(e.status, 1);
    assert_non_null(strstr(e.out, "\"feasible\": false"));
    assert_non_null(strstr(e.out, "\"reason\": \"frames_failed\""));
    assert_non_null(strstr(e.out, "patella_off_surface"));
    cli_free(&e);
    /* and the sweep shows why: tp (the patellar contact parameter) runs
     * up to the end of its range (10: 11 points) before the failure */
    cli_result s = cli_run("sweep", DESIGN, "--set", "ligament.length=6.6",
                           "--set", "hinge.y=6.5", NULL);
    int ctp = csv_column(s.out, "tp"), cc = csv_column(s.out, "converged");
    double last_tp = NAN;
    for (const char *l = strchr(s.out, '\n') + 1; *l; l = strchr(l, '\n') + 1)
        if (field(l, cc) == 1.0)
            last_tp = field(l, ctp);
    assert_true(last_tp > 9.9 && last_tp <= 10.0);
    cli_free(&s);
}

/* Runs the real executable in the background. */
static pid_t spawn_optimize(const char *dir, const char *threads,
                            const char *budget, int resume)
{
    const char *argv[] = {KO_KNEEOPT_EXE,
                          "optimize",
                          DESIGN,
                          "-o",
                          dir,
                          "--budget",
                          budget,
                          "--threads",
                          threads,
                          "-q",
                          "--no-curves",
                          resume ? "--resume" : NULL,
                          NULL};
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

static int run_optimize(const char *dir, const char *threads,
                        const char *budget, int resume)
{
    int status;
    pid_t pid = spawn_optimize(dir, threads, budget, resume);
    waitpid(pid, &status, 0);
    return WIFEXITED(status) ? WEXITSTATUS(status) : -1;
}

static int log_lines(const char *dir)
{
    return store_lines(dir);
}

/* Starts a run and sends sig once its log holds some evaluations. */
static int interrupt_run(const char *dir, int sig)
{
    pid_t pid = spawn_optimize(dir, "2", "6000", 0);
    struct timespec ts = {0, 2000000};
    int status, waited = 0;
    while (log_lines(dir) < 3) {
        if (waitpid(pid, &status, WNOHANG) == pid) {
            waited = 1;
            break;
        }
        nanosleep(&ts, NULL);
    }
    if (!waited) {
        kill(pid, sig);
        waitpid(pid, &status, 0);
    }
    return status;
}

static char *read_in(const char *dir, const char *name)
{
    char p[512];
    snprintf(p, sizeof p, "%s/%s", dir, name);
    return slurp_file(p);
}

static void
front_is_the_same_for_one_and_two_threads_and_after_a_kill(void **state)
{
    (void)state;
    char d1[300], d2[300], dk[300], di[300];
    snprintf(d1, sizeof d1, "%s/t1", tmpdir);
    snprintf(d2, sizeof d2, "%s/t2", tmpdir);
    snprintf(dk, sizeof dk, "%s/killed", tmpdir);
    snprintf(di, sizeof di, "%s/interrupted", tmpdir);
    assert_int_equal(run_optimize(d1, "1", "6000", 0), 0);
    assert_int_equal(run_optimize(d2, "2", "6000", 0), 0);
    char *p1 = read_in(d1, "pareto.csv"), *p2 = read_in(d2, "pareto.csv");
    assert_non_null(p1);
    assert_string_equal(p1, p2);
    char *e1 = read_in(d1, "evaluations.csv"),
         *e2 = read_in(d2, "evaluations.csv");
    assert_string_equal(e1, e2);
    /* a real front: more than one design, a trade-off */
    int rows = 0;
    for (const char *s = p1; *s; s++)
        rows += *s == '\n';
    assert_true(rows >= 3);

    /* kill -9 part way, then --resume: the same front */
    int st = interrupt_run(dk, SIGKILL);
    assert_true(WIFSIGNALED(st) && WTERMSIG(st) == SIGKILL);
    int before = log_lines(dk);
    assert_true(before > 2 && before < 6002);
    /* nothing half-written: pareto.csv, written after the first batch
     * and at each refresh by rename, is absent or whole */
    char *pk0 = read_in(dk, "pareto.csv");
    assert_true(!pk0 || csv_is_whole(pk0, "index"));
    free(pk0);
    assert_int_equal(run_optimize(dk, "2", "6000", 1), 0);
    char *pk = read_in(dk, "pareto.csv");
    assert_string_equal(p1, pk);
    char *ek = read_in(dk, "evaluations.csv");
    assert_string_equal(e1, ek);

    /* SIGINT: a clean stop with the front so far, then --resume */
    st = interrupt_run(di, SIGINT);
    assert_true(WIFEXITED(st) && WEXITSTATUS(st) == 130);
    char *rj = read_in(di, "run.json");
    assert_non_null(rj);
    assert_non_null(strstr(rj, "\"status\": \"interrupted\""));
    char *pi = read_in(di, "pareto.csv");
    assert_non_null(pi);
    assert_int_equal(run_optimize(di, "1", "6000", 1), 0);
    char *pr = read_in(di, "pareto.csv");
    assert_string_equal(p1, pr);

    /* a store cut in the middle of a block (a crash mid-write) resumes
     * too, and evaluations.csv is cut back to match it */
    char logp[400];
    snprintf(logp, sizeof logp, "%s/evaluations.bin", d1);
    FILE *f = fopen(logp, "r+");
    fseek(f, 0, SEEK_END);
    long len = ftell(f);
    assert_int_equal(ftruncate(fileno(f), len / 2), 0);
    fclose(f);
    assert_int_equal(run_optimize(d1, "2", "6000", 1), 0);
    char *pc = read_in(d1, "pareto.csv");
    assert_string_equal(p1, pc);
    char *ec = read_in(d1, "evaluations.csv");
    assert_string_equal(e1, ec);
    free(ec);

    /* a kill before the first batch: a log with its header only, or (had
     * the header not reached the disk) an empty one; --resume starts the
     * run over and ends the same */
    for (int variant = 0; variant < 4; variant++) {
        char de[300], lg[400];
        snprintf(de, sizeof de, "%s/early%d", tmpdir, variant);
        assert_int_equal(mkdir(de, 0777), 0);
        snprintf(lg, sizeof lg, "%s/evaluations.bin", de);
        if (variant == 0 || variant == 2) {
            /* the fingerprint block, or that block cut short */
            long long hend = store_block_end(d2, 0);
            assert_true(hend > 50);
            char src[400];
            snprintf(src, sizeof src, "%s/evaluations.bin", d2);
            FILE *in = fopen(src, "rb"), *out = fopen(lg, "wb");
            char buf[8192];
            size_t want = (size_t)(variant == 0 ? hend : hend - 10);
            assert_true(want <= sizeof buf);
            assert_int_equal(fread(buf, 1, want, in), want);
            fwrite(buf, 1, want, out);
            fclose(in);
            fclose(out);
        } else if (variant == 1) {
            write_file(lg, "");
        } /* variant 3: no store at all */
        assert_int_equal(run_optimize(de, "2", "6000", 1), 0);
        char *pe = read_in(de, "pareto.csv");
        assert_string_equal(p1, pe);
        free(pe);
    }

    /* a fresh run never overwrites an existing one */
    assert_int_equal(run_optimize(d1, "2", "6000", 0), 2);

    free(p1), free(p2), free(e1), free(e2), free(pk), free(ek), free(rj);
    free(pi), free(pr), free(pc);
}

static void every_pareto_row_reproduces_with_evaluate(void **state)
{
    (void)state;
    char d[300];
    snprintf(d, sizeof d, "%s/t2", tmpdir); /* written by the test above */
    char *p = read_in(d, "pareto.csv");
    if (!p) {
        assert_int_equal(run_optimize(d, "2", "6000", 0), 0);
        p = read_in(d, "pareto.csv");
    }
    assert_non_null(p);
    static const char *const keys[] = {"hinge.x", "hinge.y", "ligament.length",
                                       "shape.distal", "shape.trochlea"};
    int cols[5], cma = csv_column(p, "ma_eff_mean"),
                 cfr = csv_column(p, "Fr_max");
    for (int k = 0; k < 5; k++)
        assert_true((cols[k] = csv_column(p, keys[k])) >= 0);
    int rows = 0;
    for (const char *l = strchr(p, '\n') + 1; *l; l = strchr(l, '\n') + 1) {
        char sets[5][96];
        for (int k = 0; k < 5; k++) {
            const char *v = l;
            for (int i = 0; i < cols[k]; i++)
                v = strchr(v, ',') + 1;
            snprintf(sets[k], sizeof sets[k], "%s=%.*s", keys[k],
                     (int)strcspn(v, ","), v);
        }
        cli_result e =
            cli_run("evaluate", DESIGN, "--set", sets[0], "--set", sets[1],
                    "--set", sets[2], "--set", sets[3], "--set", sets[4], NULL);
        assert_int_equal(e.status, 0);
        const char *row = strchr(e.out, '\n') + 1;
        double a = field(row, csv_column(e.out, "ma_eff_mean"));
        double b = field(row, csv_column(e.out, "Fr_max"));
        /* both files print exact (round-trip) numbers: bit for bit */
        assert_true(a == field(l, cma));
        assert_true(b == field(l, cfr));
        cli_free(&e);
        rows++;
    }
    assert_true(rows >= 3);

    /* The front is the trade-off the thesis predicts (sec. 4.2): a more
     * posterior hinge helps both objectives, so every Pareto design has
     * its hinge in the posterior quarter of the range [2.95, 3.95], and
     * along the front more leverage costs more contact force. */
    int cx = csv_column(p, "hinge.x");
    double prev_ma = HUGE_VAL, prev_fr = HUGE_VAL;
    int sorted_tradeoff = 1;
    for (const char *l = strchr(p, '\n') + 1; *l; l = strchr(l, '\n') + 1) {
        assert_true(field(l, cx) >= 3.7);
        double ma = field(l, cma), fr = field(l, cfr);
        /* rows come sorted by the first objective (maximised: descending) */
        sorted_tradeoff &= ma < prev_ma && fr < prev_fr;
        prev_ma = ma;
        prev_fr = fr;
    }
    assert_true(sorted_tradeoff);
    /* and the nominal implant is dominated by a design of the front */
    cli_result nom = cli_run("evaluate", DESIGN, NULL);
    const char *nr = strchr(nom.out, '\n') + 1;
    double nma = field(nr, csv_column(nom.out, "ma_eff_mean"));
    double nfr = field(nr, csv_column(nom.out, "Fr_max"));
    int dominated = 0;
    for (const char *l = strchr(p, '\n') + 1; *l; l = strchr(l, '\n') + 1)
        dominated |= field(l, cma) > nma && field(l, cfr) < nfr;
    assert_true(dominated);
    cli_free(&nom);
    free(p);
}

/* Bad design sections: each an edit of the shipped file. */
static void expect_bad(const char *name, const char *match, const char *repl,
                       const char *word)
{
    int line;
    char *t = edit_line(design_text, match, repl, &line);
    assert_int_not_equal(line, 0);
    char path[400];
    snprintf(path, sizeof path, "%s/%s", tmpdir, name);
    /* the base file is named relative to the design file */
    char *t2 = edit_line(t, "base: hinged_thesis.yaml",
                         "base: " KO_SOURCE_DIR "/problems/hinged_thesis.yaml",
                         &(int){0});
    write_file(path, t2);
    cli_result r = cli_run("evaluate", path, NULL);
    char where[500];
    snprintf(where, sizeof where, "%s:%d:", path, line);
    if (r.status != 2 || !strstr(r.err, where) || !strstr(r.err, word)) {
        fprintf(stderr, "expected 2, '%s' and '%s'; got %d: %s\n", where, word,
                r.status, r.err);
        fail();
    }
    cli_free(&r);
    free(t);
    free(t2);
}

static void unwritable_search_directory_is_an_error_naming_it(void **state)
{
    (void)state;
    char file[400], dir[450];
    snprintf(file, sizeof file, "%s/a_file", tmpdir);
    write_file(file, "not a directory\n");
    snprintf(dir, sizeof dir, "%s/search", file);
    cli_result r =
        cli_run("optimize", DESIGN, "-o", dir, "--budget", "8", NULL);
    assert_int_equal(r.status, 1);
    assert_non_null(strstr(r.err, dir));
    cli_free(&r);
    /* and the usual argument mistakes are usage errors */
    r = cli_run("optimize", DESIGN, "--budget", "0", "-o", dir, NULL);
    assert_int_equal(r.status, 2);
    cli_free(&r);
    r = cli_run("optimize", DESIGN, NULL);
    assert_int_equal(r.status, 2);
    assert_non_null(strstr(r.err, "-o"));
    cli_free(&r);
    r = cli_run("optimize", DESIGN, "-o", dir, "--algorithm", "simplex", NULL);
    assert_int_equal(r.status, 2);
    cli_free(&r);
    /* evaluate checks design values given with --set */
    r = cli_run("evaluate", DESIGN, "--set", "ligament.length=-1", NULL);
    assert_int_equal(r.status, 2);
    assert_non_null(strstr(r.err, "ligament.length"));
    cli_free(&r);
    /* a model problem without a design section */
    r = cli_run("evaluate", KO_SOURCE_DIR "/problems/hinged_thesis.yaml", NULL);
    assert_int_equal(r.status, 2);
    assert_non_null(strstr(r.err, "design"));
    cli_free(&r);
}

static void an_infeasible_nominal_design_needs_a_reference_point(void **state)
{
    (void)state;
    /* review finding: the derived hypervolume reference was NaN and the
     * hypervolume silently 0.  Beyond 99.4 deg the nominal implant's
     * patella leaves its surface. */
    char dir[300];
    snprintf(dir, sizeof dir, "%s/bad_nominal", tmpdir);
    cli_result r = cli_run("optimize", DESIGN, "--set", "flexion.stop=99.6",
                           "--budget", "16", "-o", dir, NULL);
    assert_int_equal(r.status, 2);
    assert_non_null(strstr(r.err, "design.reference_point"));
    assert_non_null(strstr(r.err, "infeasible"));
    cli_free(&r);
    /* with one given, the search runs */
    snprintf(dir, sizeof dir, "%s/bad_nominal_ref", tmpdir);
    r = cli_run("optimize", DESIGN, "--set", "flexion.stop=99.6", "--set",
                "design.reference_point.ma_eff_mean=3.0", "--set",
                "design.reference_point.Fr_max=1400", "--budget", "64", "-o",
                dir, "-q", "--no-curves", NULL);
    assert_int_equal(r.status, 0);
    cli_free(&r);
}

static void searches_with_one_and_three_objectives(void **state)
{
    (void)state;
    static const char *const objs[2] = {
        "    - {name: ma_eff_mean, quantity: ma_eff, aggregate: mean, "
        "sense: maximize}\n",
        "    - {name: ma_eff_mean, quantity: ma_eff, aggregate: mean, "
        "sense: maximize}\n"
        "    - {name: Fr_max, quantity: Fr, aggregate: max, sense: minimize}\n"
        "    - {name: Fr_90, quantity: Fr, aggregate: at, angle: 90, "
        "sense: minimize, per_fq: true}\n"};
    for (int k = 0; k < 2; k++) {
        char path[400], dir[400], text[1200];
        snprintf(path, sizeof path, "%s/objs%d.yaml", tmpdir, k);
        snprintf(text, sizeof text, "base: %s\ndesign:\n  objectives:\n%s",
                 DESIGN, objs[k]);
        write_file(path, text);
        snprintf(dir, sizeof dir, "%s/objs%d", tmpdir, k);
        cli_result r = cli_run("optimize", path, "-o", dir, "--budget", "256",
                               "--no-curves", NULL);
        assert_int_equal(r.status, 0);
        assert_non_null(strstr(r.err, "hypervolume n/a"));
        cli_free(&r);
        char *pareto = read_in(dir, "pareto.csv"),
             *rj = read_in(dir, "run.json");
        int rows = -1;
        for (const char *s = pareto; *s; s++)
            rows += *s == '\n';
        if (k == 0) {
            /* one objective: the single best design (Sobol points are
             * distinct, so no ties) */
            assert_int_equal(rows, 1);
            /* and no hypervolume reference is needed, so an infeasible
             * nominal design is no obstacle */
            char d0[450];
            snprintf(d0, sizeof d0, "%s_nominal_fails", dir);
            cli_result r0 = cli_run("optimize", path, "-o", d0, "--set",
                                    "flexion.stop=99.6", "--budget", "64",
                                    "--no-curves", "-q", NULL);
            assert_int_equal(r0.status, 0);
            cli_free(&r0);
        } else {
            assert_true(rows >= 2);
            assert_non_null(strstr(pareto, "Fr_90"));
        }
        assert_non_null(strstr(rj, "\"hypervolume\": null"));
        free(pareto);
        free(rj);
    }
}

static void evaluate_reports_a_lost_standard_output(void **state)
{
    (void)state;
    /* review finding: `evaluate > /dev/full` exited 0 */
    FILE *full = fopen("/dev/full", "w");
    if (!full)
        skip();
    FILE *e = tmpfile();
    const char *argv[] = {"kneeopt", "evaluate", DESIGN, NULL};
    int rc = ko_cli_main(3, (char *const *)argv, full, e);
    assert_int_equal(rc, 1);
    char *msg = slurp_stream(e);
    assert_non_null(strstr(msg, "standard output"));
    free(msg);
    fclose(e);
    fclose(full);
}

static void bad_design_files_name_file_and_line(void **state)
{
    (void)state;
    expect_bad("unknown_key.yaml", "    - {key: hinge.y,",
               "    - {key: hinge.z, lower: 5.5, upper: 6.5}", "hinge.z");
    expect_bad("bounds.yaml", "    - {key: hinge.y,",
               "    - {key: hinge.y, lower: 6.5, upper: 5.5}", "not below");
    expect_bad("point.yaml", "      points: [2, 3, 4, 5, 6]",
               "      points: [2, 3, 4, 5, 16]", "not a control point");
    expect_bad("surface.yaml", "      surface: femur.points",
               "      surface: tibia.points", "not a surface");
    /* bounds are checked like the key's own values (review finding: a
     * negative quadriceps force was a "feasible" design) */
    expect_bad("fq.yaml", "    - {key: hinge.y,",
               "    - {key: quadriceps.force, lower: -100, upper: 1000}",
               "quadriceps.force");
    expect_bad("lig.yaml", "    - {key: ligament.length,",
               "    - {key: ligament.length, lower: -1, upper: 7.3}",
               "ligament.length");
    expect_bad("wide.yaml", "    - {key: hinge.y,",
               "    - {key: hinge.y, lower: -1e308, upper: 1e308}", "too wide");
    expect_bad("sense.yaml", "    - {name: Fr_max,",
               "    - {name: Fr_max, quantity: Fr, aggregate: max, sense: "
               "lower}",
               "expected maximize or minimize");
}

int main(void)
{
    const struct CMUnitTest tests[] = {
        cmocka_unit_test(evaluate_agrees_with_a_sweep_of_the_same_design),
        cmocka_unit_test(patella_leaving_its_surface_makes_a_design_infeasible),
        cmocka_unit_test(
            front_is_the_same_for_one_and_two_threads_and_after_a_kill),
        cmocka_unit_test(every_pareto_row_reproduces_with_evaluate),
        cmocka_unit_test(bad_design_files_name_file_and_line),
        cmocka_unit_test(unwritable_search_directory_is_an_error_naming_it),
        cmocka_unit_test(an_infeasible_nominal_design_needs_a_reference_point),
        cmocka_unit_test(evaluate_reports_a_lost_standard_output),
        cmocka_unit_test(searches_with_one_and_three_objectives),
    };
    return cmocka_run_group_tests(tests, setup, teardown);
}
