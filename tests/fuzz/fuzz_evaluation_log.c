/*
 * fuzz_evaluation_log.c - libFuzzer target: the evaluation store's reader that
 * `kneeopt optimize --resume` continues a run from (evaluations.bin,
 * search/search.c).
 *
 * An input is an evaluations.bin.  It is written into a run directory and
 * resumed through the public API (ko_search_run with resume set) on the
 * synthetic problem tests/data/analytic_front.yaml, with the stop flag
 * already raised: the search reads the log back, rebuilds its archive and
 * writes its outputs, and evaluates no new design, which keeps the target
 * thin and fast.  The algorithm, seed and budget are taken from the log's
 * first line (the run's fingerprint), so one target covers the samplers'
 * logs and the optimizers' logs with round markers.
 *
 * The store is binary with checksummed blocks and the kneeopt version and
 * the problem's hash in its fingerprint, so seeds are not committed:
 * run_fuzzers.sh makes them with make_log_seeds.sh from real runs of the
 * kneeopt just built, and they never go stale.
 *
 * KO_FUZZ_VERBOSE=1 prints each input's outcome.  KO_FUZZ_EXPECT_RESUME=1
 * turns a refused log into a crash: CI runs the valid seeds that way, so
 * that seeds made stale by a change of the log's format are noticed
 * (make_log_seeds.sh makes them again).
 */
#include <signal.h>
#include <stdint.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include "fuzz_common.h"
#include "kneeopt/problem.h"
#include "kneeopt/search.h"
#include "kneeopt/status.h"

int LLVMFuzzerInitialize(int *argc, char ***argv);
int LLVMFuzzerTestOneInput(const uint8_t *data, size_t size);

static ko_problem *problem;
static int expect_resume, verbose;
int LLVMFuzzerInitialize(int *argc, char ***argv);
int LLVMFuzzerTestOneInput(const uint8_t *data, size_t size);

static ko_problem *problem;
static int expect_resume, verbose;
int LLVMFuzzerInitialize(int *argc, char ***argv)
{
    (void)argc;
    (void)argv;
    char err[2048];
    fuzz_ws_create();
    if (ko_problem_load(KO_SOURCE_DIR "/tests/data/analytic_front.yaml", NULL,
                        0, &problem, err, sizeof err) != KO_OK) {
        fprintf(stderr, "fuzz: %s\n", err);
        abort();
    }
    const char *e = getenv("KO_FUZZ_EXPECT_RESUME");
    expect_resume = e && strcmp(e, "1") == 0;
    verbose = getenv("KO_FUZZ_VERBOSE") != NULL;
    return 0;
}

/* The value of " KEY=" in the first line of the log, or NULL. */
static const char *header_value(const char *line, const char *key, char *buf,
                                size_t len)
{
    const char *s = strstr(line, key);
    if (!s)
        return NULL;
    s += strlen(key);
    size_t n = strcspn(s, " \n");
    if (n >= len)
        return NULL;
    memcpy(buf, s, n);
    buf[n] = '\0';
    return buf;
}

int LLVMFuzzerTestOneInput(const uint8_t *data, size_t size)
{
    if (size > FUZZ_MAX_INPUT)
        return -1;
    char dir[512];
    snprintf(dir, sizeof dir, "%s/run", fuzz_ws);
    /* the fingerprint is text inside the first block: its first 1 kB,
     * NUL bytes as spaces, is searched for the options */
    char first[1024];
    size_t n = 0;
    while (n < size && n + 1 < sizeof first) {
        first[n] = data[n] ? (char)data[n] : ' ';
        n++;
    }
    first[n] = '\0';

    /* the run's options, from its fingerprint; anything else: sobol */
    char alg[64], num[32];
    const char *a = header_value(first, " algorithm=", alg, sizeof alg);
    if (!a || ko_search_algorithm_check(a) != KO_OK ||
        strncmp(a, "ipopt", 5) == 0)
        a = "sobol"; /* Ipopt is slow to start and not a reader */
    uint64_t budget = 100, seed = 0;
    if (header_value(first, " budget=", num, sizeof num))
        budget = strtoull(num, NULL, 10);
    /* the planned designs bound the memory used; a grid needs at least
     * 2^nvars: an option the command line refuses is no finding here */
    if (budget < 16 || budget > 100000)
        budget = 100;
    if (header_value(first, " seed=", num, sizeof num))
        seed = strtoull(num, NULL, 10);

    fuzz_rm_tree(dir); /* the run before: its outputs */
    if (mkdir(dir, 0777) != 0)
        abort();
    const char *logpath = fuzz_ws_write("run/evaluations.bin", data, size);

    volatile sig_atomic_t stop = 1; /* read the log, evaluate nothing */
    ko_search_opts o = {0};
    o.algorithm = a;
    o.budget = budget;
    o.seed = seed;
    o.threads = 1;
    o.resume = 1;
    o.dir = dir;
    o.curves = 0;
    o.command = "fuzz_evaluation_log";
    o.stop = &stop;
    ko_search_result res;
    char err[4096];
    int st = ko_search_run(problem, &o, &res, err, sizeof err);
    if (verbose)
        fprintf(stderr, "fuzz: status %d, %llu designs resumed%s%s\n", st,
                (unsigned long long)res.resumed_from, st ? ": " : "",
                st ? err : "");
    if (st != KO_OK) {
        const char *names[1] = {logpath};
        fuzz_check_error(st, err, names, 1);
        if (expect_resume) {
            fprintf(stderr, "fuzz: a valid seed was refused: %s\n", err);
            abort();
        }
    } else if (expect_resume && res.resumed_from == 0) {
        fprintf(stderr, "fuzz: a valid seed resumed no design\n");
        abort();
    }
    return 0;
}
