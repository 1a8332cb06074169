/*
 * report/cloud.h - private: the report's "cloud", a sample of a search's
 * evaluated designs drawn evenly through the run, and the counts per
 * infeasibility reason over every row; read from evaluations.csv
 * (report.c) or, when the run kept none, from the store evaluations.bin
 * (cloud.c, through the store's own reader, search/store.h).
 *
 * Two passes over the rows, in order, so that memory stays bounded
 * whatever the run's size: the first counts (rows, feasible ones,
 * infeasible ones with finite objectives, each reason), the second keeps
 * rows 0, s, 2s, ... of each kind, s = ceil(n / cap) when there are more
 * than cap of them (cap 1,500 feasible, 800 infeasible).  Both sources
 * draw the same rows of the same run.
 */
#ifndef KO_REPORT_CLOUD_H
#define KO_REPORT_CLOUD_H

#include <stddef.h>
#include <stdint.h>

#include "kneeopt/design.h"
#include "kneeopt/problem.h"

#define KO_CLOUD_FEASIBLE 1500
#define KO_CLOUD_INFEASIBLE 800

typedef struct ko_cloud {
    int nvars, nobj;
    int pass;                            /* 1 counting, 2 keeping */
    size_t nrows, nfeas, ninf;           /* pass 1: rows, feasible ones,
                                            infeasible with finite objectives */
    size_t counts[KO_DREASON_COUNT + 1]; /* per ko_dreason, + unknown tokens */
    size_t sf, si;                       /* strides of the sample */
    size_t seen_rows, seen_f, seen_i;    /* pass 2 so far */
    double *feas, *inf; /* kept rows: nvars + nobj + 1 values (the design,
                           NaN when not known; objectives; reason) */
    char **inf_detail;  /* the kept infeasible rows' detail texts */
    size_t nf, ni, capf, capi;
    int variables; /* 1: the kept rows hold their design vectors */
    int cut;       /* evaluations.csv: line of a last row cut short */
} ko_cloud;

/* An empty cloud of d's shape, in pass 1. */
void ko_cloud_init(ko_cloud *c, const ko_design_def *d);
void ko_cloud_free(ko_cloud *c);
/* Ends pass 1: strides from the counts, room for the sample; pass 2
 * next.  KO_OK or KO_ERR_NOMEM. */
int ko_cloud_plan(ko_cloud *c);
/*
 * One row of the run, in order (reason a ko_dreason, or KO_DREASON_COUNT
 * for a token not known; finite: every objective is a number; v NULL when
 * the source has no design vector).  Pass 1 counts it and returns NULL;
 * pass 2 returns the kept row (its values filled from v and obj, v's NaN
 * when NULL, for the caller to fill) or NULL.  *st: KO_OK, or
 * KO_ERR_NOMEM.
 */
double *ko_cloud_row(ko_cloud *c, int feasible, int reason, int finite,
                     const double *v, const double *obj, const char *detail,
                     int *st);

/* Progress of a long read: pass (1 or 2) of 2, bytes read of total. */
typedef struct ko_cloud_progress {
    void (*fn)(void *ctx, int pass, long long done, long long total,
               uint64_t rows);
    void *ctx;
} ko_cloud_progress;

/* What run.json says of the run, to check the store against. */
typedef struct ko_cloud_run {
    const char *hash;      /* problem_hash, or NULL */
    const char *algorithm; /* algorithm, or NULL */
    int have_seed;
    unsigned long long seed;
    unsigned long long budget; /* 0 if not known */
    /* designs the run evaluated, as pareto.csv gives them (their index,
     * and nvars values each in check_v): a sampler's designs made again
     * are checked against them */
    size_t ncheck;
    const long long *check_index;
    const double *check_v;
} ko_cloud_run;

/*
 * The cloud of the store at path (evaluations.bin) for problem p (loaded,
 * prepared).  Reads it twice (see above), each block checked by the
 * store's reader: a block cut short at the file's end (a run killed
 * while writing) is the end, and says so in note; a damaged block
 * elsewhere, a row that does not decode, or a store of another problem or
 * run than run.json's (its problem hash, algorithm, seed or budget) is
 * KO_ERR_INPUT with a message naming the file, the
 * block and its byte offset.  Rows that keep no design vector (a
 * sampler's: grid, lhs, sobol) get theirs made again from their index as
 * --resume makes them (the sampler of the fingerprint's algorithm, seed
 * and budget), and checked against run->check_v: where that cannot be
 * done, or the designs made again are not those (the problem's bounds
 * have changed since the run), or there is nothing to check them against
 * and the problem's hash is not the store's, c->variables is 0 and note
 * says so.  KO_OK, KO_ERR_INPUT, KO_ERR_IO, KO_ERR_NOMEM.
 */
int ko_cloud_from_store(const char *path, const ko_problem *p,
                        const ko_cloud_run *run, ko_cloud *c,
                        const ko_cloud_progress *prog, char *note,
                        size_t notelen, char *err, size_t errlen);

#endif
