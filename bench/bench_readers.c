/*
 * bench_readers.c - how problem-file reading scales with the number of
 * keys in one mapping (issue 9: the duplicate-key check and base merging
 * were quadratic, 80,000 keys took 17 s, 58 s at the top level).
 *
 *   kneeopt_bench_readers [--max N]
 *
 * For n = 10,000, 20,000, ... up to N (default 160,000) keys it writes a
 * file of n keys in one mapping, and one that inherits from it (base:)
 * and overrides half of them, and times ko_ydoc_load of each (best of 3).
 * Linear reading shows as a constant time per key down the column.
 */
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <unistd.h>

#include "io/clock.h"
#include "io/ydoc.h"
#include "kneeopt/status.h"

static double best_load(const char *path)
{
    double best = 1e300;
    for (int r = 0; r < 3; r++) {
        char err[512];
        ko_ydoc *doc = NULL;
        double t = ko_now();
        int st = ko_ydoc_load(path, &doc, err, sizeof err);
        t = ko_now() - t;
        ko_ydoc_destroy(doc);
        if (st != KO_OK) {
            fprintf(stderr, "bench_readers: %s\n", err);
            exit(1);
        }
        if (t < best)
            best = t;
    }
    return best;
}

int main(int argc, char **argv)
{
    long max = 160000;
    for (int i = 1; i < argc; i++)
        if (!strcmp(argv[i], "--max") && i + 1 < argc)
            max = strtol(argv[++i], NULL, 10);
    char dir[] = "/tmp/kneeopt_bench_readers_XXXXXX";
    if (!mkdtemp(dir))
        return 1;
    char base[64], top[64];
    snprintf(base, sizeof base, "%s/base.yaml", dir);
    snprintf(top, sizeof top, "%s/top.yaml", dir);
    printf("%8s %12s %12s %14s %14s\n", "keys", "one map (s)", "us/key",
           "with base (s)", "us/key");
    for (long n = 10000; n <= max; n *= 2) {
        FILE *f = fopen(base, "w");
        for (long i = 0; i < n; i++)
            fprintf(f, "k%ld: %ld\n", i, i);
        fclose(f);
        f = fopen(top, "w");
        fprintf(f, "base: base.yaml\n");
        for (long i = 0; i < n; i += 2)
            fprintf(f, "k%ld: -%ld\n", i, i);
        fclose(f);
        double a = best_load(base), b = best_load(top);
        printf("%8ld %12.4f %12.3f %14.4f %14.3f\n", n, a, 1e6 * a / (double)n,
               b, 1e6 * b / (double)n);
    }
    unlink(base);
    unlink(top);
    rmdir(dir);
    return 0;
}
