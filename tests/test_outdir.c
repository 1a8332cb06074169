/*
 * test_outdir.c - one owner per output directory, and clean outputs
 * (issue 9, items 1 and 3).
 *
 * What broke: two `optimize` runs into one directory both exited 0 in 12
 * of 76 races and left a log matching neither; `--resume` against a live
 * run duplicated rows; the overwrite guard looked only for
 * evaluations.log (now evaluations.bin), so a run into a directory with a
 * shipped pareto.csv replaced it; a killed run's `*.tmp.*` files stayed for
 * ever; `study -o` into a used directory mixed stale case files with the new
 * summary.
 */
#include <setjmp.h>
#include <stdarg.h>
#include <stddef.h>
#include <stdint.h>
#include <cmocka.h>

#include <dirent.h>
#include <sys/stat.h>
#include <time.h>

#include "support/cli_run.h"
#include "support/spawn_run.h"
#include "support/store_text.h"

#define DESIGN KO_SOURCE_DIR "/problems/hinge_design.yaml"
#define STUDY KO_SOURCE_DIR "/problems/thesis_hinge_ap.yaml"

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

static int exists_in(const char *dir, const char *name)
{
    char p[600];
    struct stat sb;
    snprintf(p, sizeof p, "%s/%s", dir, name);
    return lstat(p, &sb) == 0;
}

static int lines_of(const char *s)
{
    int n = 0;
    for (; s && *s; s++)
        n += *s == '\n';
    return n;
}

static void two_runs_into_one_directory_never_both_succeed(void **state)
{
    (void)state;
    /* two different seeds, started together, many times: exactly one
     * wins and the directory is all its own (the log's fingerprint, the
     * row count and run.json agree) */
    for (int race = 0; race < 30; race++) {
        char dir[300], e1[320], e2[320];
        snprintf(dir, sizeof dir, "%s/race%02d", tmpdir, race);
        snprintf(e1, sizeof e1, "%s/race%02d_1.err", tmpdir, race);
        snprintf(e2, sizeof e2, "%s/race%02d_2.err", tmpdir, race);
        const char *a1[] = {"optimize", DESIGN, "-o",          dir,
                            "--budget", "300",  "--threads",   "1",
                            "--seed",   "1",    "--no-curves", "-q",
                            NULL};
        const char *a2[] = {"optimize", DESIGN, "-o",          dir,
                            "--budget", "300",  "--threads",   "1",
                            "--seed",   "2",    "--no-curves", "-q",
                            NULL};
        pid_t p1 = spawn_kneeopt(a1, e1), p2 = spawn_kneeopt(a2, e2);
        int r1 = wait_exit(p1), r2 = wait_exit(p2);
        assert_true((r1 == 0 && r2 == 2) || (r1 == 2 && r2 == 0));
        char *loser = slurp_file(r1 == 2 ? e1 : e2);
        assert_non_null(loser);
        /* refused either while the winner runs (naming it) or after */
        assert_true(strstr(loser, "is in use: process ") ||
                    strstr(loser, "already holds a run"));
        free(loser);
        char *log = store_text(dir), *json = read_in(dir, "run.json");
        assert_non_null(log);
        assert_non_null(json);
        assert_non_null(strstr(log, r1 == 0 ? "seed=1 " : "seed=2 "));
        assert_non_null(
            strstr(json, r1 == 0 ? "\"seed\": 1," : "\"seed\": 2,"));
        assert_non_null(strstr(json, "\"evaluations\": 300,"));
        assert_int_equal(lines_of(log), 301);          /* fingerprint, rows */
        assert_false(exists_in(dir, ".kneeopt.lock")); /* released */
        free(log);
        free(json);
    }
    /* two --resume of one interrupted run, started together: without the
     * lock both appended the same rows */
    char base[300], *full;
    snprintf(base, sizeof base, "%s/resumed", tmpdir);
    cli_result r = cli_run("optimize", DESIGN, "-o", base, "--budget", "800",
                           "--threads", "1", "--no-curves", "-q", NULL);
    assert_int_equal(r.status, 0);
    cli_free(&r);
    /* the store cut after its first blocks (fingerprint, texts, rows) */
    char bp[400];
    snprintf(bp, sizeof bp, "%s/" KO_STORE_FILE, base);
    full = slurp_file(bp);
    long long cut = store_block_end(base, 2);
    assert_non_null(full);
    assert_true(cut > 0);
    for (int race = 0; race < 20; race++) {
        char dir[300], p[400];
        snprintf(dir, sizeof dir, "%s/rrace%02d", tmpdir, race);
        mkdir(dir, 0777);
        snprintf(p, sizeof p, "%s/" KO_STORE_FILE, dir);
        FILE *f = fopen(p, "wb");
        assert_non_null(f);
        assert_int_equal(fwrite(full, 1, (size_t)cut, f), (size_t)cut);
        fclose(f);
        const char *a[] = {"optimize",    DESIGN, "-o",        dir,
                           "--budget",    "800",  "--threads", "1",
                           "--no-curves", "-q",   "--resume",  NULL};
        pid_t p1 = spawn_kneeopt(a, NULL), p2 = spawn_kneeopt(a, NULL);
        int r1 = wait_exit(p1), r2 = wait_exit(p2);
        /* the second waits for nobody: refused, or (the first done)
         * resuming a finished run */
        assert_true((r1 == 0 || r1 == 2) && (r2 == 0 || r2 == 2));
        assert_true(r1 == 0 || r2 == 0);
        char *log = store_text(dir);
        const char *l = strchr(log, '\n') + 1; /* after the fingerprint */
        long expect = 0;
        for (; *l; l = strchr(l, '\n') + 1, expect++)
            assert_int_equal(strtol(l + 4, NULL, 10), expect); /* "row N" */
        assert_int_equal(expect, 800);
        free(log);
    }
    free(full);

    /* two studies the same way */
    for (int race = 0; race < 10; race++) {
        char dir[300];
        snprintf(dir, sizeof dir, "%s/srace%02d", tmpdir, race);
        const char *a[] = {"study", STUDY, "-o", dir, "-q", NULL};
        pid_t p1 = spawn_kneeopt(a, NULL), p2 = spawn_kneeopt(a, NULL);
        int r1 = wait_exit(p1), r2 = wait_exit(p2);
        /* a study may write into its own: both may succeed in turn, but
         * never into each other's files at once */
        assert_true(r1 == 0 || r1 == 2);
        assert_true(r2 == 0 || r2 == 2);
        assert_true(r1 == 0 || r2 == 0);
        char *sum = read_in(dir, "summary.csv");
        assert_non_null(sum);
        assert_int_equal(lines_of(sum), 8);
        free(sum);
    }
}

/* Waits until the run in dir has logged some designs. */
static void wait_for_rows(const char *dir, pid_t pid)
{
    struct timespec ts = {0, 2000000};
    for (int i = 0; i < 5000; i++) {
        char *log = store_text(dir);
        int n = lines_of(log);
        free(log);
        if (n > 2)
            return;
        assert_int_equal(waitpid(pid, NULL, WNOHANG), 0); /* still running */
        nanosleep(&ts, NULL);
    }
    fail_msg("the run logged nothing");
}

static void resume_of_a_live_run_is_refused_naming_its_pid(void **state)
{
    (void)state;
    char dir[300], errf[320], want[64];
    snprintf(dir, sizeof dir, "%s/live", tmpdir);
    snprintf(errf, sizeof errf, "%s/live.err", tmpdir);
    const char *a[] = {"optimize", DESIGN,        "-o",        dir,
                       "--budget", "20000",       "--threads", "1",
                       "-q",       "--no-curves", NULL};
    pid_t pid = spawn_kneeopt(a, NULL);
    wait_for_rows(dir, pid);
    const char *again[] = {"optimize", DESIGN,        "-o",        dir,
                           "--budget", "20000",       "--threads", "1",
                           "-q",       "--no-curves", "--resume",  NULL};
    assert_int_equal(wait_exit(spawn_kneeopt(again, errf)), 2);
    char *msg = slurp_file(errf);
    snprintf(want, sizeof want, "is in use: process %ld ", (long)pid);
    assert_non_null(strstr(msg, want));
    free(msg);
    /* a study into it is refused the same way */
    cli_result s = cli_run("study", STUDY, "-o", dir, "-q", NULL);
    assert_int_equal(s.status, 2);
    assert_non_null(strstr(s.err, want));
    cli_free(&s);
    kill(pid, SIGINT);
    assert_int_equal(wait_exit(pid), 130);
    /* no row twice: the indices run 0, 1, 2, ... */
    char *log = store_text(dir);
    const char *l = strchr(log, '\n') + 1; /* after the fingerprint */
    long expect = 0;
    for (; *l; l = strchr(l, '\n') + 1, expect++)
        assert_int_equal(strtol(l + 4, NULL, 10), expect); /* "row N" */
    assert_true(expect > 0);
    free(log);
}

static void any_earlier_output_makes_a_new_run_refuse(void **state)
{
    (void)state;
    static const char *const outputs[] = {"pareto.csv", "run.json", "front.svg",
                                          "evaluations.csv", "curves"};
    for (size_t i = 0; i < sizeof outputs / sizeof outputs[0]; i++) {
        char dir[300], p[400];
        snprintf(dir, sizeof dir, "%s/earlier%zu", tmpdir, i);
        mkdir(dir, 0777);
        snprintf(p, sizeof p, "%s/%s", dir, outputs[i]);
        if (!strcmp(outputs[i], "curves"))
            mkdir(p, 0777);
        else
            write_file(p, "shipped\n");
        snprintf(p, sizeof p, "%s/README.md", dir);
        write_file(p, "keep me\n");
        cli_result r = cli_run("optimize", DESIGN, "-o", dir, "--budget", "50",
                               "-q", NULL);
        assert_int_equal(r.status, 2);
        assert_non_null(strstr(r.err, "already holds a run"));
        assert_non_null(strstr(r.err, outputs[i]));
        assert_non_null(strstr(r.err, "--force"));
        cli_free(&r);
        /* untouched */
        if (strcmp(outputs[i], "curves")) {
            char *s = read_in(dir, outputs[i]);
            assert_string_equal(s, "shipped\n");
            free(s);
        }
        /* --force replaces the run's outputs and keeps the rest */
        r = cli_run("optimize", DESIGN, "-o", dir, "--budget", "50", "-q",
                    "--force", NULL);
        assert_int_equal(r.status, 0);
        cli_free(&r);
        char *s = read_in(dir, "README.md");
        assert_string_equal(s, "keep me\n");
        free(s);
        s = read_in(dir, "pareto.csv");
        assert_non_null(s);
        assert_true(!strncmp(s, "index,", 6));
        free(s);
    }
    cli_result r = cli_run("optimize", DESIGN, "-o", tmpdir, "--budget", "50",
                           "--force", "--resume", NULL);
    assert_int_equal(r.status, 2);
    assert_non_null(strstr(r.err, "give one of them"));
    cli_free(&r);
}

static void problem_file_is_never_an_output(void **state)
{
    (void)state;
    char dir[300], p[400];
    snprintf(dir, sizeof dir, "%s/own_problem", tmpdir);
    mkdir(dir, 0777);
    snprintf(p, sizeof p, "%s/run.json", dir);
    char *text = slurp_file(DESIGN);
    /* a problem file that a run would overwrite (base: paths are
     * relative to the file, so point it back at the shipped problems) */
    int ln;
    char *t = edit_line(
        text, "base:", "base: " KO_SOURCE_DIR "/problems/hinged_thesis.yaml",
        &ln);
    write_file(p, t);
    cli_result r =
        cli_run("optimize", p, "-o", dir, "--budget", "50", "--force", NULL);
    assert_int_equal(r.status, 2);
    assert_non_null(strstr(r.err, "the problem file is where"));
    cli_free(&r);
    char *after = slurp_file(p);
    assert_string_equal(after, t);
    free(after);
    /* sweep -o / --plot and evaluate -o / --curves onto it (by another
     * spelling of its path, too) */
    char other[420];
    snprintf(other, sizeof other, "%s/../own_problem/run.json", dir);
    const char *cmds[][6] = {{"sweep", p, "-o", p, NULL},
                             {"sweep", p, "--plot", other, NULL},
                             {"evaluate", p, "-o", other, NULL},
                             {"evaluate", p, "--curves", p, NULL}};
    for (size_t i = 0; i < sizeof cmds / sizeof cmds[0]; i++) {
        r = cli_run(cmds[i][0], cmds[i][1], cmds[i][2], cmds[i][3], NULL);
        assert_int_equal(r.status, 2);
        assert_non_null(strstr(r.err, "is the problem file being read"));
        cli_free(&r);
        after = slurp_file(p);
        assert_string_equal(after, t);
        free(after);
    }
    free(t);
    free(text);
}

static void orphan_temporaries_are_removed_at_the_next_start(void **state)
{
    (void)state;
    char dir[300], p[400];
    snprintf(dir, sizeof dir, "%s/orphans", tmpdir);
    cli_result r =
        cli_run("optimize", DESIGN, "-o", dir, "--budget", "60", "-q", NULL);
    assert_int_equal(r.status, 0);
    cli_free(&r);
    /* what a kill during the final writes leaves */
    snprintf(p, sizeof p, "%s/pareto.csv.tmp.Ab12Cd", dir);
    write_file(p, "half");
    snprintf(p, sizeof p, "%s/curves/design_000007.csv.tmp.zz9ZZ9", dir);
    write_file(p, "half");
    snprintf(p, sizeof p, "%s/notes.tmp.txt", dir); /* not one of ours */
    write_file(p, "mine");
    r = cli_run("optimize", DESIGN, "-o", dir, "--budget", "60", "-q",
                "--resume", NULL);
    assert_int_equal(r.status, 0);
    cli_free(&r);
    assert_false(exists_in(dir, "pareto.csv.tmp.Ab12Cd"));
    assert_false(exists_in(dir, "curves/design_000007.csv.tmp.zz9ZZ9"));
    assert_true(exists_in(dir, "notes.tmp.txt"));
}

static int count_cases(const char *dir)
{
    DIR *d = opendir(dir);
    struct dirent *e;
    int n = 0;
    while (d && (e = readdir(d)) != NULL)
        n += !strncmp(e->d_name, "case_", 5);
    if (d)
        closedir(d);
    return n;
}

static void study_writes_only_into_an_empty_or_its_own_directory(void **state)
{
    (void)state;
    char dir[300], p[400];
    /* an optimize run's directory is not a study's */
    snprintf(dir, sizeof dir, "%s/not_a_study", tmpdir);
    cli_result r = cli_run("optimize", DESIGN, "-o", dir, "--budget", "40",
                           "-q", "--no-curves", NULL);
    assert_int_equal(r.status, 0);
    cli_free(&r);
    r = cli_run("study", STUDY, "-o", dir, "-q", NULL);
    assert_int_equal(r.status, 2);
    assert_non_null(strstr(r.err, "holds no study"));
    cli_free(&r);
    assert_int_equal(count_cases(dir), 0);

    /* and a study's directory is not a search's, even with --force: the
     * outputs would mix */
    char sdir[300];
    snprintf(sdir, sizeof sdir, "%s/a_study", tmpdir);
    r = cli_run("study", STUDY, "-o", sdir, "-q", "--no-plot", NULL);
    assert_int_equal(r.status, 0);
    cli_free(&r);
    for (int force = 0; force < 2; force++) {
        r = cli_run("optimize", DESIGN, "-o", sdir, "--budget", "40", "-q",
                    "--no-curves", force ? "--force" : NULL, NULL);
        assert_int_equal(r.status, 2);
        assert_non_null(strstr(r.err, "holds the output of a study"));
        cli_free(&r);
        assert_false(exists_in(sdir, "run.json"));
        assert_false(exists_in(sdir, "pareto.csv"));
        assert_false(exists_in(sdir, "evaluations.bin"));
    }
    assert_int_equal(count_cases(sdir), 7);

    /* nor a simulation's (rmse.csv, summary.csv), even with --force */
    snprintf(sdir, sizeof sdir, "%s/a_simulation", tmpdir);
    r = cli_run("simulate", KO_SOURCE_DIR "/problems/hinged_simulator.yaml",
                "-o", sdir, "-q", NULL);
    assert_int_equal(r.status, 0);
    cli_free(&r);
    for (int force = 0; force < 2; force++) {
        r = cli_run("optimize", DESIGN, "-o", sdir, "--budget", "40", "-q",
                    "--no-curves", force ? "--force" : NULL, NULL);
        assert_int_equal(r.status, 2);
        assert_non_null(strstr(r.err, "holds the output of a simulation"));
        cli_free(&r);
        assert_false(exists_in(sdir, "run.json"));
        assert_false(exists_in(sdir, "evaluations.bin"));
    }
    assert_true(exists_in(sdir, "rmse.csv"));

    /* but a summary.csv of the user's own (not a study's or a
     * simulation's header) is another file, kept like a README: a search
     * starts beside it, resumes and is replaced with --force */
    snprintf(sdir, sizeof sdir, "%s/own_summary", tmpdir);
    assert_int_equal(mkdir(sdir, 0777), 0);
    char own[400];
    snprintf(own, sizeof own, "%s/summary.csv", sdir);
    write_file(own, "design,note\nA,my notes\n");
    const char *again[] = {NULL, "--resume", "--force"};
    for (int k = 0; k < 3; k++) {
        r = cli_run("optimize", DESIGN, "-o", sdir, "--budget",
                    k == 1 ? "60" : "40", "-q", "--no-curves", again[k],
                    NULL);
        assert_int_equal(r.status, 0);
        cli_free(&r);
        assert_true(exists_in(sdir, "pareto.csv"));
        char *kept = read_in(sdir, "summary.csv");
        assert_non_null(kept);
        assert_string_equal(kept, "design,note\nA,my notes\n");
        free(kept);
    }

    /* a FIFO or a link where a study writes its files: refused before
     * anything is opened (a FIFO blocked the study for ever) */
    char fdir[300], fp[400];
    snprintf(fdir, sizeof fdir, "%s/fifo_study", tmpdir);
    assert_int_equal(mkdir(fdir, 0755), 0);
    snprintf(fp, sizeof fp, "%s/summary.csv", fdir);
    assert_int_equal(mkfifo(fp, 0644), 0);
    r = cli_run("study", STUDY, "-o", fdir, "-q", NULL);
    assert_int_equal(r.status, 2);
    assert_non_null(strstr(r.err, "summary.csv is a FIFO"));
    cli_free(&r);
    assert_int_equal(unlink(fp), 0);
    snprintf(fp, sizeof fp, "%s/case_000.csv", fdir);
    assert_int_equal(symlink("/nonexistent/elsewhere.csv", fp), 0);
    r = cli_run("study", STUDY, "-o", fdir, "-q", NULL);
    assert_int_equal(r.status, 2);
    assert_non_null(strstr(r.err, "case_000.csv is a symbolic link"));
    cli_free(&r);
    assert_int_equal(count_cases(fdir), 1); /* only the link */

    /* its own: a second study with fewer cases leaves no stale case file
     * (a README beside it is kept) */
    snprintf(dir, sizeof dir, "%s/study", tmpdir);
    r = cli_run("study", STUDY, "-o", dir, "-q", NULL);
    assert_int_equal(r.status, 0);
    cli_free(&r);
    assert_int_equal(count_cases(dir), 7);
    snprintf(p, sizeof p, "%s/README.md", dir);
    write_file(p, "notes\n");
    char *text = slurp_file(STUDY), *t;
    int ln;
    t = edit_line(text, "      offsets:",
                  "      offsets: {start: -0.25, stop: 0.25, step: 0.25}", &ln);
    char *t2 = edit_line(
        t, "base:", "base: " KO_SOURCE_DIR "/problems/hinged_thesis.yaml", &ln);
    snprintf(p, sizeof p, "%s/three.yaml", tmpdir);
    write_file(p, t2);
    r = cli_run("study", p, "-o", dir, "-q", "--no-plot", NULL);
    assert_int_equal(r.status, 0);
    cli_free(&r);
    assert_int_equal(count_cases(dir), 3);
    assert_false(exists_in(dir, "curves.svg")); /* not drawn this time */
    assert_true(exists_in(dir, "README.md"));
    char *sum = read_in(dir, "summary.csv");
    assert_int_equal(lines_of(sum), 4);
    free(sum);
    free(t);
    free(t2);
    free(text);
}

static int count_files(const char *dir)
{
    DIR *d = opendir(dir);
    struct dirent *e;
    int n = 0;
    while (d && (e = readdir(d)) != NULL)
        n += e->d_name[0] != '.';
    if (d)
        closedir(d);
    return n;
}

static void
outputs_after_a_stop_and_resume_are_an_uninterrupted_runs(void **state)
{
    (void)state;
    char whole[300], dir[300], sub[400];
    snprintf(whole, sizeof whole, "%s/whole", tmpdir);
    cli_result r = cli_run("optimize", DESIGN, "-o", whole, "--budget", "3000",
                           "--threads", "2", "-q", NULL);
    assert_int_equal(r.status, 0);
    cli_free(&r);
    /* the outputs are refreshed often here, so that a stop finds
     * curves/ of an earlier front to clean up */
    setenv("KNEEOPT_REFRESH_SECONDS", "0.05", 1);
    static const int sigs[] = {SIGINT, SIGTERM, SIGKILL};
    for (size_t k = 0; k < sizeof sigs / sizeof sigs[0]; k++) {
        snprintf(dir, sizeof dir, "%s/stopped%zu", tmpdir, k);
        const char *a[] = {"optimize", DESIGN,      "-o", dir,  "--budget",
                           "3000",     "--threads", "2",  "-q", NULL};
        pid_t pid = spawn_kneeopt(a, NULL);
        wait_for_rows(dir, pid);
        kill(pid, sigs[k]);
        int rc = wait_exit(pid);
        if (rc == 0)
            continue; /* finished before the signal: nothing to check */
        assert_int_equal(rc, sigs[k] == SIGKILL ? 128 + SIGKILL : 130);
        r = cli_run("optimize", DESIGN, "-o", dir, "--budget", "3000",
                    "--threads", "2", "-q", "--resume", NULL);
        assert_int_equal(r.status, 0);
        cli_free(&r);
        assert_int_equal(same_in(whole, dir, "pareto.csv"), 0);
        assert_int_equal(same_in(whole, dir, "evaluations.csv"), 0);
        assert_int_equal(same_in(whole, dir, "front.svg"), 0);
        /* before: files of designs no longer on the front stayed */
        snprintf(sub, sizeof sub, "%s/curves", whole);
        int nw = count_files(sub);
        snprintf(sub, sizeof sub, "%s/curves", dir);
        assert_int_equal(count_files(sub), nw);
        assert_int_equal(same_in(whole, dir, "curves"), 0);
    }
    unsetenv("KNEEOPT_REFRESH_SECONDS");
}

/* A run writes only regular files of its own: a symbolic link among its
 * outputs (which would send writes, truncations or --force's removals to
 * another directory) or a FIFO (which would block the run) is refused
 * with exit 2 before anything is opened, and the link's target is left
 * alone.  And --resume with outputs but no store to continue from is
 * refused, not taken for a fresh start that replaces them. */
static void links_fifos_and_storeless_resumes_are_refused(void **state)
{
    (void)state;
    char dir[300], other[300], p[700], q[700];
    snprintf(dir, sizeof dir, "%s/links", tmpdir);
    snprintf(other, sizeof other, "%s/elsewhere", tmpdir);
    mkdir(dir, 0777);
    mkdir(other, 0777);
    /* a user's own file, which a followed curves/ link would lose */
    snprintf(p, sizeof p, "%s/design_000001.csv", other);
    write_file(p, "mine\n");
    snprintf(q, sizeof q, "%s/curves", dir);
    assert_int_equal(symlink(other, q), 0);
    cli_result r = cli_run("optimize", DESIGN, "-o", dir, "--budget", "50",
                           "-q", "--force", NULL);
    assert_int_equal(r.status, 2);
    assert_non_null(strstr(r.err, "symbolic link"));
    cli_free(&r);
    char *kept = slurp_file(p);
    assert_non_null(kept);
    assert_string_equal(kept, "mine\n");
    free(kept);
    unlink(q);
    /* a FIFO run.json: refused at once (it used to block in open()) */
    snprintf(q, sizeof q, "%s/run.json", dir);
    assert_int_equal(mkfifo(q, 0666), 0);
    r = cli_run("optimize", DESIGN, "-o", dir, "--budget", "50", "-q",
                "--resume", NULL);
    assert_int_equal(r.status, 2);
    assert_non_null(strstr(r.err, "FIFO"));
    cli_free(&r);
    unlink(q);
    /* outputs but no evaluations.bin: --resume has nothing to continue */
    snprintf(q, sizeof q, "%s/pareto.csv", dir);
    write_file(q, "index\n7\n");
    r = cli_run("optimize", DESIGN, "-o", dir, "--budget", "50", "-q",
                "--resume", NULL);
    assert_int_equal(r.status, 2);
    assert_non_null(strstr(r.err, "no evaluations.bin"));
    cli_free(&r);
    kept = slurp_file(q);
    assert_string_equal(kept, "index\n7\n");
    free(kept);
    /* a link among curves/design_N.csv of a run continued: refused now,
     * not by the refresh after the work (exit 1, the target kept) */
    char run[300], cp[800];
    snprintf(run, sizeof run, "%s/links_curves", tmpdir);
    r = cli_run("optimize", DESIGN, "-o", run, "--budget", "40", "-q", NULL);
    assert_int_equal(r.status, 0);
    cli_free(&r);
    snprintf(cp, sizeof cp, "%s/curves/design_000000.csv", run);
    unlink(cp);
    assert_int_equal(symlink(p, cp), 0);
    r = cli_run("optimize", DESIGN, "-o", run, "--budget", "60", "-q",
                "--resume", NULL);
    assert_int_equal(r.status, 2);
    assert_non_null(strstr(r.err, "design_000000.csv is a symbolic link"));
    cli_free(&r);
    kept = slurp_file(p);
    assert_string_equal(kept, "mine\n");
    free(kept);
}

/* An output that cannot be written (its directory missing, or a regular
 * file in the way) fails with exit 1 (README: an output that could not
 * be written) and a message naming it, before the work.  Before, evaluate,
 * animate and report did all their work first and failed at the end.
 * "Before the work" is seen by giving each command an input its work
 * would refuse with exit 2 (a nominal design that does not assemble, a
 * damaged run.json, a summary.csv without its columns): the output's
 * error must come first. */
static void unwritable_outputs_fail_before_the_work(void **state)
{
    (void)state;
    char file[300], bad[2][400], run[300], study[300], p[400];
    snprintf(file, sizeof file, "%s/a_file", tmpdir);
    write_file(file, "x\n");
    snprintf(bad[0], sizeof bad[0], "%s/missing/dir/out", tmpdir);
    snprintf(bad[1], sizeof bad[1], "%s/out", file);
    /* the work would meet a run record that is no JSON ... */
    snprintf(run, sizeof run, "%s/damaged_run", tmpdir);
    mkdir(run, 0777);
    snprintf(p, sizeof p, "%s/run.json", run);
    write_file(p, "{\n");
    snprintf(p, sizeof p, "%s/pareto.csv", run);
    write_file(p, "index\n");
    /* ... and a study summary without its columns */
    snprintf(study, sizeof study, "%s/damaged_study", tmpdir);
    mkdir(study, 0777);
    snprintf(p, sizeof p, "%s/summary.csv", study);
    write_file(p, "case,x\n0,1\n");
    const char *noassemble = "solver.initial_guess.alpha=1000";
    for (int b = 0; b < 2; b++) {
        const char *o = bad[b];
        const char *cmds[][8] = {
            {"evaluate", DESIGN, "--set", noassemble, "-o", o, NULL},
            {"evaluate", DESIGN, "--set", noassemble, "--curves", o, NULL},
            {"evaluate", DESIGN, "--set", noassemble, "--plot", o, NULL},
            {"animate", DESIGN, "--set", noassemble, "-o", o, NULL},
            {"sweep", DESIGN, "--set", "hinge.x=3.9", "--set", noassemble,
             "-o", o},
            {"sweep", DESIGN, "--set", "hinge.x=3.9", "--set", noassemble,
             "--plot", o},
            {"report", run, "-o", o, NULL},
            {"report", study, "-o", o, NULL}};
        for (size_t i = 0; i < sizeof cmds / sizeof cmds[0]; i++) {
            cli_result r = cli_run(cmds[i][0], cmds[i][1], cmds[i][2],
                                   cmds[i][3], cmds[i][4], cmds[i][5],
                                   cmds[i][6], cmds[i][7], NULL);
            if (r.status != 1 || !strstr(r.err, o) || r.out[0])
                fprintf(stderr, "%s %s %s: status %d, stderr:\n%s\n",
                        cmds[i][0], cmds[i][2], cmds[i][4], r.status, r.err);
            assert_int_equal(r.status, 1);
            assert_non_null(strstr(r.err, o));
            assert_string_equal(r.out, "");
            cli_free(&r);
        }
        /* the commands that write a directory make it with its parents,
         * and refuse a regular file in the way before the work */
        if (b == 1) {
            const char *dcmds[][8] = {
                {"study", STUDY, "-o", o, "-q", NULL},
                {"simulate", KO_SOURCE_DIR "/problems/hinged_simulator.yaml",
                 "-o", o, "-q", NULL},
                {"optimize", DESIGN, "-o", o, "--budget", "20", "-q", NULL}};
            for (size_t i = 0; i < sizeof dcmds / sizeof dcmds[0]; i++) {
                cli_result r = cli_run(dcmds[i][0], dcmds[i][1], dcmds[i][2],
                                       dcmds[i][3], dcmds[i][4], dcmds[i][5],
                                       dcmds[i][6], NULL);
                assert_int_equal(r.status, 1);
                assert_non_null(strstr(r.err, o));
                cli_free(&r);
            }
        }
    }
    assert_false(exists_in(tmpdir, "missing"));
}

int main(void)
{
    const struct CMUnitTest tests[] = {
        cmocka_unit_test(two_runs_into_one_directory_never_both_succeed),
        cmocka_unit_test(links_fifos_and_storeless_resumes_are_refused),
        cmocka_unit_test(resume_of_a_live_run_is_refused_naming_its_pid),
        cmocka_unit_test(any_earlier_output_makes_a_new_run_refuse),
        cmocka_unit_test(problem_file_is_never_an_output),
        cmocka_unit_test(unwritable_outputs_fail_before_the_work),
        cmocka_unit_test(orphan_temporaries_are_removed_at_the_next_start),
        cmocka_unit_test(study_writes_only_into_an_empty_or_its_own_directory),
        cmocka_unit_test(
            outputs_after_a_stop_and_resume_are_an_uninterrupted_runs),
    };
    return cmocka_run_group_tests(tests, setup, teardown);
}
