/*
 * test_mpi.c - the MPI build (issue 13): `mpirun -n N kneeopt optimize`
 * and `study` against one process, and a job that loses a rank, then
 * resumed.
 *
 * Built and registered only with -DKNEEOPT_WITH_MPI=ON.  Every run goes
 * through the real mpirun (Open MPI) with the settings of docs/mpi.md for
 * one machine: --oversubscribe (more ranks than cores), --bind-to none,
 * the shared-memory transport, --allow-run-as-root where CI runs as root.
 *
 * The expected results are not made by the code under test's MPI path:
 * they are a single process's outputs (the default path, tested by
 * test_search and test_optimizers), compared byte for byte.
 */
#include <setjmp.h>
#include <stdarg.h>
#include <stddef.h>
#include <stdint.h>
#include <cmocka.h>

#include <dirent.h>
#include <stdlib.h>
#include <string.h>
#include <sys/wait.h>
#include <unistd.h>

#include "support/cli_run.h"

#define DESIGN KO_SOURCE_DIR "/problems/hinge_design.yaml"
/* a study of 11 x 10 cases (tubercle x ligament length) */
#define STUDY KO_SOURCE_DIR "/problems/thesis_os.yaml"

static char tmpdir[256];

static int setup(void **state)
{
    (void)state;
    make_tmpdir(tmpdir, sizeof tmpdir);
    /* containers often forbid the cross-process copy (CMA) that the
     * shared-memory transport tries first */
    setenv("OMPI_MCA_btl_vader_single_copy_mechanism", "none", 1);
    return tmpdir[0] ? 0 : -1;
}

static int teardown(void **state)
{
    (void)state;
    return remove_tmpdir(tmpdir);
}

/* Runs a shell command line, standard error into errfile; its exit
 * status (128 + signal if killed). */
static int run(const char *cmd, const char *errfile)
{
    char line[5200];
    snprintf(line, sizeof line, "%s 2>'%s' >/dev/null", cmd, errfile);
    int st = system(line);
    if (st == -1)
        fail_msg("system(%s) failed", cmd);
    return WIFEXITED(st) ? WEXITSTATUS(st) : 128 + WTERMSIG(st);
}

/* "mpirun ... -n N kneeopt" (the options of docs/mpi.md for one node). */
static void mpirun(char *buf, size_t len, int n)
{
    snprintf(buf, len,
             "'%s' --oversubscribe --bind-to none --mca btl self,vader%s "
             "-n %d '%s'",
             KO_MPIEXEC, getuid() == 0 ? " --allow-run-as-root" : "", n,
             KO_KNEEOPT_EXE);
}

/* Fails unless dirs a and b hold the same bytes in pareto.csv and
 * evaluations.csv. */
static void assert_same_outputs(const char *a, const char *b)
{
    static const char *const names[] = {"pareto.csv", "evaluations.csv"};
    for (size_t i = 0; i < 2; i++) {
        char pa[600], pb[600];
        snprintf(pa, sizeof pa, "%s/%s", a, names[i]);
        snprintf(pb, sizeof pb, "%s/%s", b, names[i]);
        char *x = slurp_file(pa), *y = slurp_file(pb);
        if (!x || !y)
            fail_msg("%s missing in %s or %s", names[i], a, b);
        /* a header alone would compare equal and prove nothing */
        assert_true(strlen(x) > 200);
        if (strcmp(x, y))
            fail_msg("%s differs between %s and %s", names[i], a, b);
        free(x);
        free(y);
    }
}

/* A single process's run of `optimize ... args` into tmpdir/name. */
static void single(const char *name, const char *args, char *dir, size_t len)
{
    char cmd[2048], errf[600];
    snprintf(dir, len, "%s/%s", tmpdir, name);
    snprintf(errf, sizeof errf, "%s.err", dir);
    snprintf(cmd, sizeof cmd, "'%s' optimize '%s' -o '%s' %s", KO_KNEEOPT_EXE,
             DESIGN, dir, args);
    assert_int_equal(run(cmd, errf), 0);
}

/* The same on n ranks; returns its standard error (malloc'd). */
static char *ranks(int n, const char *name, const char *args, int want_rc,
                   char *dir, size_t len)
{
    char cmd[2048], mr[1024], errf[600];
    mpirun(mr, sizeof mr, n);
    snprintf(dir, len, "%s/%s", tmpdir, name);
    snprintf(errf, sizeof errf, "%s.err", dir);
    snprintf(cmd, sizeof cmd, "%s optimize '%s' -o '%s' %s", mr, DESIGN, dir,
             args);
    int rc = run(cmd, errf);
    char *err = slurp_file(errf);
    if (rc != want_rc)
        fail_msg("%s: exit %d, expected %d; stderr:\n%s", cmd, rc, want_rc,
                 err ? err : "");
    return err;
}

/* The designs each rank evaluated, from the "kneeopt: mpi:" line. */
static uint64_t evaluated_in_all(const char *err, int n)
{
    const char *s = strstr(err, "batch designs evaluated by each:");
    assert_non_null(s);
    s += strlen("batch designs evaluated by each:");
    uint64_t sum = 0;
    for (int r = 0; r < n; r++) {
        char *end;
        unsigned long long v = strtoull(s, &end, 10);
        assert_true(end != s);
        sum += v;
        s = end;
    }
    return sum;
}

static void sampler_on_two_and_three_ranks_equals_one_process(void **state)
{
    (void)state;
    char one[300], two[300], three[300];
    single("sobol1", "--budget 1500 -j 1 -q", one, sizeof one);
    char *e = ranks(2, "sobol2", "--budget 1500 -j 1", 0, two, sizeof two);
    assert_same_outputs(one, two);
    /* both ranks took a share of the designs, and all 1500 were done */
    assert_int_equal(evaluated_in_all(e, 2), 1500);
    assert_null(strstr(e, "designs evaluated by each: 0 ") );
    free(e);
    /* three ranks of two threads: other chunks, the same bytes */
    e = ranks(3, "sobol3", "--budget 1500 -j 2", 0, three, sizeof three);
    assert_same_outputs(one, three);
    assert_int_equal(evaluated_in_all(e, 3), 1500);
    free(e);
}

static void optimizer_on_two_and_three_ranks_equals_one_process(void **state)
{
    (void)state;
    char one[300], two[300], three[300];
    const char *args = "-a nlopt:slsqp --budget 300 -j 1";
    char a1[200];
    snprintf(a1, sizeof a1, "%s -q", args);
    single("slsqp1", a1, one, sizeof one);
    char *e = ranks(2, "slsqp2", args, 0, two, sizeof two);
    assert_same_outputs(one, two);
    /* the subproblems were shared: the worker ran some */
    const char *s = strstr(e, "subproblems run by each:");
    assert_non_null(s);
    unsigned long long r0 = 0, r1 = 0;
    assert_int_equal(sscanf(s, "subproblems run by each: %llu %llu", &r0, &r1),
                     2);
    assert_true(r1 > 0);
    free(e);
    e = ranks(3, "slsqp3", args, 0, three, sizeof three);
    assert_same_outputs(one, three);
    free(e);
}

static void killed_rank_then_resume_recomputes_nothing_logged(void **state)
{
    (void)state;
    char whole[300], dir[300];
    const char *args = "--budget 4000 -j 1";
    char a1[200];
    snprintf(a1, sizeof a1, "%s -q", args);
    single("whole", a1, whole, sizeof whole);
    /* rank 2 dies (SIGKILL, as a node that crashes) before its 17th
     * chunk: batches of 768 designs (3 ranks x 1 thread x 256), 24 chunks
     * each, a third of them rank 2's, so in the third batch; mpirun then
     * ends the job */
    setenv("KNEEOPT_MPI_TEST_KILL", "2:16", 1);
    char cmd[2048], mr[1024], errf[600];
    mpirun(mr, sizeof mr, 3);
    snprintf(dir, sizeof dir, "%s/killed", tmpdir);
    snprintf(errf, sizeof errf, "%s.err", dir);
    snprintf(cmd, sizeof cmd, "%s optimize '%s' -o '%s' %s", mr, DESIGN, dir,
             args);
    int rc = run(cmd, errf);
    unsetenv("KNEEOPT_MPI_TEST_KILL");
    assert_int_not_equal(rc, 0);
    /* the whole job is restarted with --resume */
    char *e = ranks(3, "killed", "--budget 4000 -j 1 --resume", 0, dir,
                    sizeof dir);
    char rj[400];
    snprintf(rj, sizeof rj, "%s/run.json", dir);
    char *json = slurp_file(rj);
    assert_non_null(json);
    const char *s = strstr(json, "\"resumed_from\": ");
    assert_non_null(s);
    uint64_t logged = strtoull(s + strlen("\"resumed_from\": "), NULL, 10);
    /* some batches were logged before the kill, not all */
    assert_true(logged >= 768);
    assert_true(logged < 4000);
    print_message("killed job logged %llu designs; resumed, evaluated %llu\n",
                  (unsigned long long)logged,
                  (unsigned long long)evaluated_in_all(e, 3));
    /* the resumed job evaluated exactly the designs not logged */
    assert_int_equal(evaluated_in_all(e, 3), 4000 - logged);
    assert_same_outputs(whole, dir);
    free(json);
    free(e);
}

/* A count of "kneeopt: error:" lines. */
static int errors_in(const char *err)
{
    int n = 0;
    for (const char *s = err; (s = strstr(s, "kneeopt: error:")); s++)
        n++;
    return n;
}

static void a_worker_error_is_one_message_from_rank_0(void **state)
{
    (void)state;
    char bad[300], cmd[4096], mr[1024], errf[400], dir[300];
    snprintf(bad, sizeof bad, "%s/bad.yaml", tmpdir);
    /* a problem file that is not YAML: an error naming it and the line */
    write_file(bad, "name: [unclosed\n");
    snprintf(dir, sizeof dir, "%s/err", tmpdir);
    snprintf(errf, sizeof errf, "%s.err", dir);
    /* every rank reads the bad file: rank 0's message, once */
    mpirun(mr, sizeof mr, 3);
    snprintf(cmd, sizeof cmd, "%s optimize '%s' -o '%s' --budget 100", mr,
             bad, dir);
    assert_int_equal(run(cmd, errf), 2);
    char *e = slurp_file(errf);
    assert_int_equal(errors_in(e), 1);
    assert_non_null(strstr(e, "bad.yaml"));
    free(e);
    /* only rank 1 reads it (an MPMD job): rank 0 names the rank */
    char mr1[1024];
    mpirun(mr1, sizeof mr1, 1);
    snprintf(cmd, sizeof cmd,
             "%s optimize '%s' -o '%s' --budget 100 : -n 1 '%s' optimize "
             "'%s' -o '%s' --budget 100",
             mr1, DESIGN, dir, KO_KNEEOPT_EXE, bad, dir);
    assert_int_equal(run(cmd, errf), 2);
    e = slurp_file(errf);
    assert_int_equal(errors_in(e), 1);
    assert_non_null(strstr(e, "kneeopt: error: rank 1 ("));
    assert_non_null(strstr(e, "bad.yaml"));
    free(e);
    /* the same file with another value on rank 1: not the same problem */
    snprintf(cmd, sizeof cmd,
             "%s optimize '%s' -o '%s' --budget 100 : -n 1 '%s' optimize "
             "'%s' -o '%s' --budget 100 --set flexion.step=0.5",
             mr1, DESIGN, dir, KO_KNEEOPT_EXE, DESIGN, dir);
    assert_int_equal(run(cmd, errf), 2);
    e = slurp_file(errf);
    assert_int_equal(errors_in(e), 1);
    assert_non_null(strstr(e, "rank 1 ("));
    assert_non_null(strstr(e, "is not rank 0's"));
    free(e);
    /* no directory was made by any rank */
    assert_int_not_equal(access(dir, F_OK), 0);
}

/* Another library's MPI stubs ahead of Open MPI (Debian's sequential
 * MUMPS ships them in libmpiseq_seq, put first here with LD_PRELOAD):
 * every rank must stop with the message, even when the launcher gives
 * the rank only in PMIX_RANK (srun's direct launch has no
 * OMPI_COMM_WORLD_RANK), and none may run the search on its own. */
static void mpi_stubs_before_open_mpi_are_refused(void **state)
{
    (void)state;
    static const char *const libs[] = {
        "/usr/lib/x86_64-linux-gnu/libmpiseq_seq.so",
        "/usr/lib/aarch64-linux-gnu/libmpiseq_seq.so"};
    const char *lib = NULL;
    for (size_t i = 0; i < 2 && !lib; i++)
        if (access(libs[i], R_OK) == 0)
            lib = libs[i];
    if (!lib)
        skip(); /* coinor-libipopt-dev pulls it in; not on this system */
    char mr[1024], cmd[4096], errf[400], dir[300];
    mpirun(mr, sizeof mr, 2);
    /* mpirun's own rank variable removed: PMIX_RANK is left */
    char *exe = strstr(mr, "'" KO_KNEEOPT_EXE "'");
    assert_non_null(exe);
    *exe = '\0';
    snprintf(dir, sizeof dir, "%s/stubs", tmpdir);
    snprintf(errf, sizeof errf, "%s.err", dir);
    snprintf(cmd, sizeof cmd,
             "%s env -u OMPI_COMM_WORLD_RANK LD_PRELOAD='%s' '%s' optimize "
             "'%s' -o '%s' --budget 50 -j 1 -q",
             mr, lib, KO_KNEEOPT_EXE, DESIGN, dir);
    int rc = run(cmd, errf);
    char *e = slurp_file(errf);
    assert_non_null(e);
    if (rc == 0 || !strstr(e, "MPI_Comm_rank gives rank 0 where the "
                              "launcher started rank 1"))
        fail_msg("exit %d; stderr:\n%s", rc, e);
    free(e);
}

/* The names of dir's files (not the dot files: the directory's lock, run
 * by run), sorted, one a line (malloc'd). */
static char *listing(const char *dir)
{
    struct dirent **e = NULL;
    int n = scandir(dir, &e, NULL, alphasort);
    if (n < 0)
        fail_msg("cannot list %s", dir);
    size_t cap = 1, len = 0;
    for (int i = 0; i < n; i++)
        cap += strlen(e[i]->d_name) + 1;
    char *s = malloc(cap);
    assert_non_null(s);
    s[0] = '\0';
    for (int i = 0; i < n; i++) {
        if (e[i]->d_name[0] != '.')
            len += (size_t)sprintf(s + len, "%s\n", e[i]->d_name);
        free(e[i]);
    }
    free(e);
    return s;
}

/* Fails unless study directories a and b hold the same files, byte for
 * byte; returns how many were compared. */
static int assert_same_study(const char *a, const char *b)
{
    char *la = listing(a), *lb = listing(b);
    if (strcmp(la, lb))
        fail_msg("%s and %s hold other files:\n%s---\n%s", a, b, la, lb);
    int files = 0;
    for (char *name = la, *nl; (nl = strchr(name, '\n')); name = nl + 1) {
        *nl = '\0';
        char pa[700], pb[700];
        snprintf(pa, sizeof pa, "%s/%s", a, name);
        snprintf(pb, sizeof pb, "%s/%s", b, name);
        char *x = slurp_file(pa), *y = slurp_file(pb);
        if (!x || !y)
            fail_msg("cannot read %s or %s", pa, pb);
        /* a header alone would compare equal and prove nothing */
        assert_true(strlen(x) > 100);
        if (strcmp(x, y))
            fail_msg("%s differs between %s and %s", name, a, b);
        free(x);
        free(y);
        files++;
    }
    free(la);
    free(lb);
    return files;
}

/* `study STUDY -o tmpdir/name args` on n ranks (n 0: one process, no
 * mpirun); its standard error (malloc'd). */
static char *study(int n, const char *name, const char *args, int want_rc,
                   char *dir, size_t len)
{
    char cmd[2048], mr[1024], errf[600];
    if (n > 0)
        mpirun(mr, sizeof mr, n);
    else
        snprintf(mr, sizeof mr, "'%s'", KO_KNEEOPT_EXE);
    snprintf(dir, len, "%s/%s", tmpdir, name);
    snprintf(errf, sizeof errf, "%s.err", dir);
    snprintf(cmd, sizeof cmd, "%s study '%s' -o '%s' %s", mr, STUDY, dir,
             args);
    int rc = run(cmd, errf);
    char *err = slurp_file(errf);
    if (rc != want_rc)
        fail_msg("%s: exit %d, expected %d; stderr:\n%s", cmd, rc, want_rc,
                 err ? err : "");
    return err;
}

/* The tasks of cases each of n ranks ran, from the "kneeopt: mpi:" line;
 * their sum. */
static unsigned long long study_tasks(const char *err, int n,
                                      unsigned long long *per)
{
    const char *s = strstr(err, "tasks of cases run by each:");
    assert_non_null(s);
    s += strlen("tasks of cases run by each:");
    unsigned long long sum = 0;
    for (int r = 0; r < n; r++) {
        char *end;
        per[r] = strtoull(s, &end, 10);
        assert_true(end != s);
        sum += per[r];
        s = end;
    }
    return sum;
}

static void study_on_two_and_three_ranks_equals_one_process(void **state)
{
    (void)state;
    char one[300], two[300], three[300];
    /* 110 cases at 2 deg steps (46 frames each), to keep it short */
    const char *args = "--set flexion.step=2";
    char a1[200];
    snprintf(a1, sizeof a1, "%s -j 1 -q", args);
    char *e = study(0, "study1", a1, 0, one, sizeof one);
    free(e);
    snprintf(a1, sizeof a1, "%s -j 1", args);
    e = study(2, "study2", a1, 0, two, sizeof two);
    /* 110 case files, summary.csv, curves.svg and the two heat maps */
    assert_int_equal(assert_same_study(one, two), 114);
    /* 110 cases in tasks of 14 (4 a rank): 8 tasks, the worker ran some */
    unsigned long long per[3];
    assert_int_equal(study_tasks(e, 2, per), 8);
    assert_true(per[1] > 0);
    free(e);
    /* three ranks of two threads: other tasks, the same bytes */
    snprintf(a1, sizeof a1, "%s -j 2", args);
    e = study(3, "study3", a1, 0, three, sizeof three);
    assert_int_equal(assert_same_study(one, three), 114);
    /* tasks of 10 cases: 11 */
    assert_int_equal(study_tasks(e, 3, per), 11);
    assert_true(per[1] + per[2] > 0);
    free(e);
}

static void a_study_worker_error_is_one_message_from_rank_0(void **state)
{
    (void)state;
    char bad[300], cmd[4096], mr1[1024], errf[400], dir[300];
    snprintf(bad, sizeof bad, "%s/bad_study.yaml", tmpdir);
    write_file(bad, "name: [unclosed\n");
    snprintf(dir, sizeof dir, "%s/study_err", tmpdir);
    snprintf(errf, sizeof errf, "%s.err", dir);
    /* only rank 1 reads the bad file: rank 0 names the rank, once */
    mpirun(mr1, sizeof mr1, 1);
    snprintf(cmd, sizeof cmd,
             "%s study '%s' -o '%s' : -n 1 '%s' study '%s' -o '%s'", mr1,
             STUDY, dir, KO_KNEEOPT_EXE, bad, dir);
    assert_int_equal(run(cmd, errf), 2);
    char *e = slurp_file(errf);
    assert_int_equal(errors_in(e), 1);
    assert_non_null(strstr(e, "kneeopt: error: rank 1 ("));
    assert_non_null(strstr(e, "bad_study.yaml"));
    free(e);
    /* another study on rank 1: not the same problem */
    snprintf(cmd, sizeof cmd,
             "%s study '%s' -o '%s' : -n 1 '%s' study '%s' -o '%s' --set "
             "flexion.step=2",
             mr1, STUDY, dir, KO_KNEEOPT_EXE, STUDY, dir);
    assert_int_equal(run(cmd, errf), 2);
    e = slurp_file(errf);
    assert_int_equal(errors_in(e), 1);
    assert_non_null(strstr(e, "is not rank 0's"));
    free(e);
    /* no directory was made by any rank */
    assert_int_not_equal(access(dir, F_OK), 0);
}

int main(void)
{
    const struct CMUnitTest tests[] = {
        cmocka_unit_test(sampler_on_two_and_three_ranks_equals_one_process),
        cmocka_unit_test(optimizer_on_two_and_three_ranks_equals_one_process),
        cmocka_unit_test(killed_rank_then_resume_recomputes_nothing_logged),
        cmocka_unit_test(a_worker_error_is_one_message_from_rank_0),
        cmocka_unit_test(mpi_stubs_before_open_mpi_are_refused),
        cmocka_unit_test(study_on_two_and_three_ranks_equals_one_process),
        cmocka_unit_test(a_study_worker_error_is_one_message_from_rank_0),
    };
    return cmocka_run_group_tests(tests, setup, teardown);
}
