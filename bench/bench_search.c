/*
 * bench_search.c - `kneeopt optimize` end to end: designs/s on 1 and 2
 * threads, bytes on disk a design, and the time a resume takes.
 *
 *   kneeopt_bench_search [DESIGN_PROBLEM] [--budget N] [--rounds N]
 *                        [--csv] [--resume-designs N] [--json]
 *
 * Each round runs the whole search (a Sobol sample of --budget designs,
 * seed 1, no curves) into a fresh directory on 1 thread and then on 2,
 * and resumes the finished 2-thread run once (the store read back, the
 * archive rebuilt, the outputs written again).  Medians of the rounds are
 * reported; the two runs' pareto.csv are compared byte for byte.  Without
 * --csv the runs keep no evaluations.csv (what a night above a budget of
 * 1000000 does); with it they do, and the bytes a design count both files.
 * The resume is also timed on a store of --resume-designs designs
 * (default 4e6) made without evaluating them all: the fingerprint of a
 * run with that budget, then the evaluations of 4096 Sobol designs
 * repeated; that time is extrapolated to a night of 2.3e8 designs
 * linearly (reading the store and rebuilding the archive are linear in
 * it).
 */
#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <sys/stat.h>
#include <unistd.h>

#include "kneeopt/problem.h"
#include "kneeopt/sampler.h"
#include "kneeopt/search.h"
#include "io/clock.h"
#include "search/store.h"
#include "kneeopt/status.h"
#include "kneeopt/version.h"

#define NIGHT 2.3e8 /* designs: 8 hours at about 8,000 designs/s */

static int cmp_double(const void *a, const void *b)
{
    double x = *(const double *)a, y = *(const double *)b;
    return (x > y) - (x < y);
}

static double median(double *x, int n)
{
    qsort(x, (size_t)n, sizeof *x, cmp_double);
    return n % 2 ? x[n / 2] : 0.5 * (x[n / 2 - 1] + x[n / 2]);
}

static long long size_of(const char *dir, const char *name)
{
    char p[1200];
    struct stat sb;
    snprintf(p, sizeof p, "%s/%s", dir, name);
    return stat(p, &sb) == 0 ? (long long)sb.st_size : 0;
}

static char *slurp(const char *dir, const char *name)
{
    char p[1200];
    snprintf(p, sizeof p, "%s/%s", dir, name);
    FILE *f = fopen(p, "rb");
    if (!f)
        return NULL;
    fseek(f, 0, SEEK_END);
    long n = ftell(f);
    rewind(f);
    char *s = malloc((size_t)n + 1);
    if (s && fread(s, 1, (size_t)n, f) == (size_t)n)
        s[n] = '\0';
    fclose(f);
    return s;
}

/* Bytes of the store in rows blocks and in detail-text blocks. */
static void store_split(const char *dir, long long *rows, long long *texts)
{
    char p[1200], err[1400];
    ko_store_reader *rd;
    ko_store_block b;
    int torn;
    *rows = *texts = 0;
    snprintf(p, sizeof p, "%s/evaluations.bin", dir);
    if (ko_store_reader_open(p, &rd, err, sizeof err) != KO_OK)
        return;
    while (ko_store_read(rd, &b, &torn, err, sizeof err) == 1)
        *(b.type == KO_STORE_ROWS ? rows : texts) += b.end - b.offset;
    ko_store_reader_close(rd);
}

static void remove_run(const char *dir)
{
    static const char *const names[] = {"evaluations.bin", "evaluations.csv",
                                        "pareto.csv", "run.json", "front.svg"};
    char p[1200];
    for (size_t i = 0; i < sizeof names / sizeof names[0]; i++) {
        snprintf(p, sizeof p, "%s/%s", dir, names[i]);
        unlink(p);
    }
    rmdir(dir);
}

/* One search; its wall time, or a negative number on failure. */
static double run_stop(ko_problem *p, const char *dir, uint64_t budget,
                       int threads, int resume, int csv,
                       volatile sig_atomic_t *stop)
{
    ko_search_opts o = {0};
    o.stop = stop;
    ko_search_result res;
    char err[2048];
    o.budget = budget;
    o.threads = threads;
    o.seed = 1;
    o.resume = resume;
    o.dir = dir;
    o.csv = csv ? 1 : -1;
    o.command = "kneeopt_bench_search";
    double t0 = ko_now();
    if (ko_search_run(p, &o, &res, err, sizeof err) != KO_OK) {
        fprintf(stderr, "kneeopt_bench_search: %s\n", err);
        return -1.0;
    }
    return ko_now() - t0;
}

static double run(ko_problem *p, const char *dir, uint64_t budget, int threads,
                  int resume, int csv)
{
    return run_stop(p, dir, budget, threads, resume, csv, NULL);
}

/* The resume of a store of n designs (made as the header says); its wall
 * time, or a negative number; *bytes the store's size. */
static double resume_scaled(ko_problem *p, const char *dir, uint64_t n,
                            long long *bytes)
{
    volatile sig_atomic_t stop = 1;
    if (run_stop(p, dir, n, 2, 0, 0, &stop) < 0) /* the fingerprint only */
        return -1.0;
    const ko_design_def *d = p->design;
    enum { M = 4096, B = 512 };
    double *v = malloc((size_t)M * (size_t)d->nvars * sizeof *v);
    ko_design_eval *e = malloc(M * sizeof *e);
    ko_sampler *s = NULL;
    ko_evaluator *ev = NULL;
    char err[1200], sp[1200];
    if (!v || !e || ko_sampler_create(KO_SAMPLER_SOBOL, d->nvars, M, 1, &s) ||
        ko_evaluator_create(p, 2, &ev))
        return -1.0;
    for (size_t i = 0; i < M; i++) {
        double u[64];
        ko_sampler_point(s, i, u);
        for (int j = 0; j < d->nvars; j++)
            v[i * (size_t)d->nvars + (size_t)j] =
                d->vars[j].lower + u[j] * (d->vars[j].upper - d->vars[j].lower);
    }
    ko_evaluator_run(ev, v, M, e);
    ko_store_layout L = {d->nvars, d->nobj, d->ncons, 0, p->nframes};
    ko_store_dict dict = {0};
    ko_store *st = NULL;
    snprintf(sp, sizeof sp, "%s/evaluations.bin", dir);
    if (ko_store_open(sp, size_of(dir, "evaluations.bin"), &L, &dict, &st, err,
                      sizeof err) != KO_OK)
        return -1.0;
    for (uint64_t i = 0; i < n;) {
        size_t k = (size_t)(i % M), m = B;
        if (m > n - i)
            m = (size_t)(n - i);
        if (k + m > M)
            m = M - k;
        if (ko_store_put_rows(st, i, m, NULL, e + k, KO_STORE_NO_CSV) != KO_OK)
            return -1.0;
        i += m;
    }
    if (ko_store_close(st) != KO_OK)
        return -1.0;
    ko_store_dict_free(&dict);
    ko_evaluator_destroy(ev);
    ko_sampler_destroy(s);
    free(v);
    free(e);
    *bytes = size_of(dir, "evaluations.bin");
    return run(p, dir, n, 2, 1, 0);
}

int main(int argc, char **argv)
{
    const char *path = KO_SOURCE_DIR "/problems/hinge_design.yaml";
    int json = 0, rounds = 3, csv = 0;
    uint64_t budget = 20000, nresume = 4000000;
    for (int i = 1; i < argc; i++) {
        if (!strcmp(argv[i], "--json"))
            json = 1;
        else if (!strcmp(argv[i], "--csv"))
            csv = 1;
        else if (!strcmp(argv[i], "--rounds") && i + 1 < argc)
            rounds = atoi(argv[++i]);
        else if (!strcmp(argv[i], "--resume-designs") && i + 1 < argc)
            nresume = strtoull(argv[++i], NULL, 10);
        else if (!strcmp(argv[i], "--budget") && i + 1 < argc)
            budget = strtoull(argv[++i], NULL, 10);
        else if (!strcmp(argv[i], "--help") || !strcmp(argv[i], "-h")) {
            printf("usage: kneeopt_bench_search [DESIGN_PROBLEM] [--budget N] "
                   "[--rounds N] [--csv] [--resume-designs N] [--json]\n");
            return 0;
        } else
            path = argv[i];
    }
    if (rounds < 1)
        rounds = 1;
    if (budget < 1)
        budget = 1;

    char err[1024], base[] = "/tmp/kneeopt_bench_search_XXXXXX";
    ko_problem *p = NULL;
    if (ko_problem_load(path, NULL, 0, &p, err, sizeof err) != KO_OK ||
        !p->design) {
        fprintf(stderr, "kneeopt_bench_search: %s\n",
                p && !p->design ? "not a design problem" : err);
        return 2;
    }
    if (!mkdtemp(base))
        return 1;
    double *t1 = malloc((size_t)rounds * sizeof *t1),
           *t2 = malloc((size_t)rounds * sizeof *t2),
           *tr = malloc((size_t)rounds * sizeof *tr);
    if (!t1 || !t2 || !tr)
        return 1;
    long long store = 0, csvb = 0, rowsb = 0, textb = 0;
    int same = 1;
    for (int k = 0; k < rounds; k++) {
        char d1[1100], d2[1100];
        snprintf(d1, sizeof d1, "%s/t1_%d", base, k);
        snprintf(d2, sizeof d2, "%s/t2_%d", base, k);
        t1[k] = run(p, d1, budget, 1, 0, csv);
        t2[k] = run(p, d2, budget, 2, 0, csv);
        tr[k] = run(p, d2, budget, 2, 1, csv);
        if (t1[k] < 0 || t2[k] < 0 || tr[k] < 0)
            return 1;
        store = size_of(d2, "evaluations.bin");
        csvb = size_of(d2, "evaluations.csv");
        store_split(d2, &rowsb, &textb);
        char *a = slurp(d1, "pareto.csv"), *b = slurp(d2, "pareto.csv");
        same &= a && b && !strcmp(a, b);
        free(a);
        free(b);
        remove_run(d1);
        remove_run(d2);
    }
    char dr[1100];
    long long rbytes = 0;
    snprintf(dr, sizeof dr, "%s/resume", base);
    double tbig = nresume ? resume_scaled(p, dr, nresume, &rbytes) : 0.0;
    remove_run(dr);
    rmdir(base);
    if (tbig < 0)
        return 1;
    double m1 = median(t1, rounds), m2 = median(t2, rounds),
           mr = median(tr, rounds);
    double d1 = (double)budget / m1, d2 = (double)budget / m2;
    double bpd = (double)(store + csvb) / (double)budget;
    double night_resume =
        (nresume ? tbig / (double)nresume : mr / (double)budget) * NIGHT;
    if (json) {
        printf("{\"kneeopt_version\": \"%s\", \"problem\": \"%s\", "
               "\"budget\": %llu, \"rounds\": %d, \"csv\": %s, "
               "\"designs_per_second_1\": %.1f, \"designs_per_second_2\": "
               "%.1f, \"speedup_2\": %.3f, \"store_bytes_per_design\": %.2f, "
               "\"bytes_per_design\": %.2f, \"row_bytes_per_design\": %.2f, "
               "\"resume_s\": %.3f, "
               "\"resume_designs\": %llu, \"resume_designs_s\": %.3f, "
               "\"resume_store_bytes\": %lld, "
               "\"resume_s_night_extrapolated\": %.1f, "
               "\"identical_1_vs_2\": %s}\n",
               KO_VERSION_STRING, p->path, (unsigned long long)budget, rounds,
               csv ? "true" : "false", d1, d2, d2 / d1,
               (double)store / (double)budget, bpd,
               (double)rowsb / (double)budget, mr, (unsigned long long)nresume,
               tbig, rbytes, night_resume, same ? "true" : "false");
    } else {
        printf("kneeopt %s end-to-end search benchmark: %s\n",
               KO_VERSION_STRING, p->path);
        printf("  Sobol, %llu designs, %s evaluations.csv, median of %d "
               "rounds\n",
               (unsigned long long)budget, csv ? "with" : "without", rounds);
        printf("  1 thread : %8.0f designs/s\n", d1);
        printf("  2 threads: %8.0f designs/s  speedup %.2f\n", d2, d2 / d1);
        printf("  on disk  : %.1f bytes a design (evaluations.bin %.1f)\n", bpd,
               (double)store / (double)budget);
        printf("  resume of the finished run: %.3f s\n", mr);
        if (nresume)
            printf("  resume of a store of %llu designs (%.0f MB): %.2f s\n",
                   (unsigned long long)nresume, (double)rbytes / 1e6, tbig);
        printf("  a night of %.1e designs resumes in about %.0f s "
               "(extrapolated linearly)\n",
               NIGHT, night_resume);
        printf("  pareto.csv identical on 1 and 2 threads: %s\n",
               same ? "yes" : "NO");
    }
    free(t1);
    free(t2);
    free(tr);
    ko_problem_destroy(p);
    return same ? 0 : 1;
}
