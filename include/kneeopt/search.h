/*
 * kneeopt/search.h - evaluating batches of candidate designs in parallel,
 * and design-space searches that keep a Pareto archive.
 *
 * The batch evaluator is deliberately narrow - designs in, evaluations
 * out, one slot each - so that a distributed (MPI) backend can later send
 * the same batches to other machines.  Inside one process the designs of
 * a batch run in parallel with OpenMP, one workspace per thread; each
 * design writes only its own slot, so results do not depend on the
 * number of threads.
 */
#ifndef KNEEOPT_SEARCH_H
#define KNEEOPT_SEARCH_H

#include <signal.h>
#include <stddef.h>
#include <stdint.h>

#include "kneeopt/design.h"
#include "kneeopt/problem.h"
#include "kneeopt/sampler.h"

#ifdef __cplusplus
extern "C" {
#endif

typedef struct ko_evaluator ko_evaluator;

/* Creates an evaluator for a prepared design problem (ko_design_prepare)
 * with nthreads workspaces (0 = the OpenMP default).  The problem must
 * outlive the evaluator.  Returns KO_OK, KO_ERR_ARG, KO_ERR_NOMEM. */
int ko_evaluator_create(const ko_problem *p, int nthreads, ko_evaluator **out);
void ko_evaluator_destroy(ko_evaluator *e);
int ko_evaluator_nthreads(const ko_evaluator *e);

/* Evaluates n designs, row-major n x nvars, into results[0..n-1]. */
int ko_evaluator_run(ko_evaluator *e, const double *designs, size_t n,
                     ko_design_eval *results);

/* As ko_evaluator_run, and also writes each design's smooth vector
 * (ko_design_smooth_values, nval = ko_design_smooth_layout values) into
 * vals[i * nval]. */
int ko_evaluator_run_smooth(ko_evaluator *e, const double *designs, size_t n,
                            ko_design_eval *results, double *vals,
                            size_t nval);

/* As ko_evaluator_run_smooth, always in this process (what a backend
 * uses for its own share of a batch). */
int ko_evaluator_run_local(ko_evaluator *e, const double *designs, size_t n,
                           ko_design_eval *results, double *vals,
                           size_t nval);

/*
 * A backend that spreads an evaluator's batches over more processes (the
 * MPI build's, src/search/mpi_batch.c).  run() must give what
 * ko_evaluator_run_local would, slot for slot; local is the evaluator
 * itself, for the backend's own share.  width() is the threads the
 * backend evaluates with in all (a sampler sizes its batches by it).
 */
typedef struct ko_eval_backend {
    int (*run)(void *ctx, ko_evaluator *local, const double *designs,
               size_t n, ko_design_eval *results, double *vals, size_t nval);
    int (*width)(void *ctx);
    /* Optional: runs n independent tasks of the search's proposer (an
     * optimizer's subproblems), task k given by in[k] (in_len[k] bytes),
     * on whichever rank is free; each rank runs a task with its copy of
     * the proposer (local(self, ...) on this one).  out[k] receives the
     * task's output (malloc'd, out_len[k] bytes; the caller frees it).
     * Returns KO_OK or the first failing task's status. */
    int (*tasks)(void *ctx, size_t n, const void *const *in,
                 const size_t *in_len, void **out, size_t *out_len,
                 int (*local)(void *self, const void *in, size_t in_len,
                              void **out, size_t *out_len),
                 void *self);
    void *ctx;
} ko_eval_backend;

/* Routes e's batches through backend b (copied; NULL: this process). */
void ko_evaluator_set_backend(ko_evaluator *e, const ko_eval_backend *b);

/* Runs tasks through e's backend (see ko_eval_backend.tasks); KO_ERR_ARG
 * when e has no backend that runs tasks (the caller runs them itself). */
int ko_evaluator_tasks(ko_evaluator *e, size_t n, const void *const *in,
                       const size_t *in_len, void **out, size_t *out_len,
                       int (*local)(void *self, const void *in, size_t in_len,
                                    void **out, size_t *out_len),
                       void *self);

/* Threads evaluating a batch in all: the backend's width, else
 * ko_evaluator_nthreads. */
int ko_evaluator_width(const ko_evaluator *e);

/* Progress of a search, reported after each batch. */
typedef struct ko_search_progress {
        uint64_t done, total; /* designs evaluated (incl. resumed), planned */
    int ceiling;          /* 1: total is a ceiling (an optimizer may finish
                             sooner), 0: the sample's size */
    uint64_t feasible;    /* of them feasible */
    double rate;          /* designs per second in this process */
    double elapsed;       /* seconds in this process */
    size_t front;         /* Pareto front size */
    double hypervolume;   /* of the front (2 objectives), else NaN */
} ko_search_progress;

typedef void (*ko_search_progress_fn)(void *ctx, const ko_search_progress *pr);

/* Options of a search (`kneeopt optimize`). */
/* Up to this budget a search keeps evaluations.csv unless told not to
 * (about 230 bytes a design on disk, against about 38 in the store). */
#define KO_SEARCH_CSV_AUTO 1000000

/* What front.svg shows, handed to ko_search_opts.plot_front at each write
 * of the front: every array borrowed for the call. */
typedef struct ko_search_front {
    const ko_problem *p;    /* the design problem (objectives, units) */
    size_t n;               /* Pareto designs */
    const double *obj;      /* n x nobj objectives, in their own sense */
    size_t nsample;         /* feasible designs of the sample */
    const double *sample;   /* nsample pairs of the first two objectives */
    const double *nominal;  /* nobj objectives of the nominal design */
    uint64_t evaluated;     /* designs evaluated so far */
} ko_search_front;

/* Draws front.svg into path (atomically); KO_OK or a status with err
 * naming path.  The drawing lives above the search (plot/), which calls
 * back through this. */
typedef int (*ko_search_plot_fn)(void *ctx, const char *path,
                                 const ko_search_front *front, char *err,
                                 size_t errlen);

typedef struct ko_search_opts {
    const char *algorithm;       /* a name of ko_search_algorithms();
                                    NULL = "sobol" */
        const char *const *options;  /* "KEY=VALUE" options of the algorithm;
                                    the last of a key wins */
    const char *const *option_where; /* per option, where it was given for
                                    messages ("FILE:LINE: KEY"), NULL for
                                    the command line; may be NULL */
    int noptions;
    uint64_t budget;             /* designs to evaluate (at most, for an
                                    optimizer) */
    int threads;                 /* 0 = OpenMP default */
    uint64_t seed;               /* sampler seed (LHS, Sobol shift) */
    int resume;                  /* continue the run found in dir */
    int force;                   /* replace the outputs of an earlier run
                                    in dir (else such a dir is refused) */
    int truncate_damaged;        /* with resume: a damaged store block
                                    ends the store there (the designs
                                    after it are evaluated again) instead
                                    of failing */
    int csv;                     /* evaluations.csv: 1 kept, -1 not, 0
                                    when budget <= KO_SEARCH_CSV_AUTO */
    const char *dir;             /* output directory */
    int curves;                  /* write the Pareto designs' curves */
    const char *command;         /* the command line, for run.json */
    volatile sig_atomic_t *stop; /* set asynchronously to stop cleanly */
    double refresh_seconds;      /* pareto.csv, front.svg, curves/ and
                                    run.json rewritten about this often
                                    while running (0 = 60 s) */
    ko_search_progress_fn progress;
    void *progress_ctx;
    ko_search_plot_fn plot_front; /* draws front.svg (two or more
                                     objectives); NULL = no front.svg */
    void *plot_ctx;
    const ko_eval_backend *backend; /* NULL: evaluate in this process;
                                       else every batch goes through it
                                       (the MPI build's ranks) */
} ko_search_opts;

typedef struct ko_search_result {
    uint64_t evaluated; /* designs evaluated in all */
    uint64_t feasible;
    size_t front;           /* Pareto designs */
    double hypervolume;     /* NaN if not 2 objectives */
    double ref[KO_MAX_OBJ]; /* hypervolume reference, objectives' sense */
    double seconds;         /* wall time of this process */
    int interrupted;        /* 1 if stopped before the budget */
    uint64_t resumed_from;  /* designs found in the store on --resume */
    uint64_t infeasible[KO_DREASON_COUNT]; /* infeasible designs by
                                              reason (ko_dreason_token) */
    int csv;                /* 1 if evaluations.csv was kept */
    int repaired;           /* 1 if --truncate-damaged cut the store at a
                               damaged block (resumed_from designs kept) */
    int csv_rewritten;      /* 1 if --resume found evaluations.csv changed
                               since the run wrote it (its header, or its
                               last row not the store's last design) and
                               wrote it again from the store */
} ko_search_result;

/* The valid --algorithm names, comma-separated, for messages and help. */
const char *ko_search_algorithms(void);

/* KO_OK if name is a valid algorithm, else KO_ERR_ARG. */
int ko_search_algorithm_check(const char *name);

/*
 * Runs a design-space search and writes into opts->dir (atomically):
 * pareto.csv, run.json, curves/ and, when opts->plot_front draws it,
 * front.svg (see `kneeopt optimize --help`), with evaluations.bin as the record that --resume continues
 * from and evaluations.csv (opts->csv) growing with it batch by batch.
 * While it runs the other outputs are rewritten about every
 * opts->refresh_seconds, between batches.
 *
 * One run per directory: the run holds an exclusive lock on
 * DIR/.kneeopt.lock (flock) from start to end; another process holding it
 * gives KO_ERR_INPUT naming its process id.  A directory holding any
 * output of an earlier run is refused (KO_ERR_INPUT) unless opts->resume
 * continues it or opts->force replaces it; temporary files a killed run
 * left are removed; the problem file is never one of the outputs.
 *
 * Returns KO_OK (also when stopped), or a status with a message in err.
 *
 * Threads: a search uses opts->threads OpenMP threads of its own.  Never
 * run two searches with algorithm "ipopt" at once in one process:
 * Debian's Ipopt 3.11 with MUMPS crashes when two threads call IpoptSolve
 * at the same time.
 */
int ko_search_run(ko_problem *p, const ko_search_opts *opts,
                  ko_search_result *res, char *err, size_t errlen);

#ifdef __cplusplus
}
#endif
#endif /* KNEEOPT_SEARCH_H */
