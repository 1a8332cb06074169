/*
 * kneeopt/study.h - sensitivity studies: one or two keys of a problem
 * varied over lists of values, a full flexion sweep per combination.
 *
 * Cases run in parallel (OpenMP, one case per task); each case writes only
 * its own slot and the summaries are computed afterwards in case order, so
 * the results are bit-for-bit the same for any number of threads.
 */
#ifndef KNEEOPT_STUDY_H
#define KNEEOPT_STUDY_H

#include <stddef.h>

#include "kneeopt/problem.h"
#include "kneeopt/solver.h"

#ifdef __cplusplus
extern "C" {
#endif

/* Summary figures of one case, over its converged frames (NaN if none). */
typedef struct ko_case_summary {
    size_t nconverged;          /* frames that converged */
    double first_failed_theta;  /* flexion of the first failed frame, NaN */
    double fr_start;            /* Fr at the first frame (N) */
    double fr_start_change_pct; /* vs the nominal case (%), NaN if none */
    double fr_max, fr_mean;     /* N */
    double ma_eff_mean, ma_eff_max, ma_eff_peak_theta; /* cm, cm, deg */
    double ma_thesis_max, ma_thesis_peak_theta;        /* cm, deg */
    /* Fr, ma_eff and ma_eff_thesis at each of the study's summary angles
     * (NaN where that frame did not converge) */
    double at[KO_STUDY_MAX_ANGLES][3];
} ko_case_summary;

typedef struct ko_study_case {
    double values[KO_STUDY_MAX_KEYS];  /* the varied keys' values */
    double offsets[KO_STUDY_MAX_KEYS]; /* value - nominal */
    ko_frame *frames;                  /* problem->nframes frames */
    ko_sweep_stats stats;
    int status;    /* KO_OK, or why it did not run */
    char err[256]; /* message when status != KO_OK */
    ko_case_summary summary;
} ko_study_case;

typedef struct ko_study_result {
    size_t ncases;
    ko_study_case *cases; /* axis 0 varies slowest */
    size_t nframes;
    long nominal; /* index of the case with every offset 0, or -1 */
} ko_study_result;

/* Called after each finished case with the number done so far (from
 * inside a critical section; keep it short). */
typedef void (*ko_progress_fn)(void *ctx, size_t done, size_t total);

/* Most memory a study's result may take: it keeps every frame of every
 * case (case_NNN.csv and curves.svg are written from them), about 300
 * bytes a frame, so 2 GiB is some 7 million frames, e.g. 16,000 cases of
 * the thesis's 451-frame sweep. */
#define KO_STUDY_MAX_BYTES ((size_t)2 << 30)

/* Bytes the result of p's study would take (cases and their frames),
 * SIZE_MAX if that overflows; 0 without a study. */
size_t ko_study_bytes(const ko_problem *p);

/*
 * Runs the problem's study (p->study.naxes >= 1).
 *   nthreads: OpenMP threads, 0 = the OpenMP default.
 * Returns KO_OK (cases may have failed frames or not run: see each case's
 * status and stats), KO_ERR_ARG if the problem has no study, KO_ERR_RANGE
 * if its result would take more than KO_STUDY_MAX_BYTES (nothing is
 * allocated then: see ko_study_bytes), KO_ERR_NOMEM.
 */
int ko_study_run(const ko_problem *p, int nthreads, ko_progress_fn progress,
                 void *ctx, ko_study_result **out);

/*
 * A study spread over other processes (the MPI build's ranks: docs/mpi.md).
 * The cases are cut into tasks of consecutive cases, handed to whichever
 * process is free by tasks() (the signature of ko_eval_backend.tasks in
 * kneeopt/search.h): task k is in[k] (in_len[k] bytes), run there by
 * ko_study_task and here by local(self, ...); its output comes back in
 * out[k] (malloc'd, out_len[k] bytes, freed by the caller).  Every case is
 * computed by one process alone and the summaries here afterwards, so the
 * result equals ko_study_run's byte for byte.
 */
typedef struct ko_study_spread {
    int (*tasks)(void *ctx, size_t n, const void *const *in,
                 const size_t *in_len, void **out, size_t *out_len,
                 int (*local)(void *self, const void *in, size_t in_len,
                              void **out, size_t *out_len),
                 void *self);
    void *ctx;
    int procs; /* processes taking tasks (sizes the tasks) */
} ko_study_spread;

/* ko_study_run with the cases spread by sp (NULL, or procs < 2:
 * ko_study_run).  Spread, the progress function is called once, when
 * every case is back (tasks() reports nothing in between). */
int ko_study_run_spread(const ko_problem *p, int nthreads,
                        const ko_study_spread *sp, ko_progress_fn progress,
                        void *ctx, ko_study_result **out);

/* What runs a task of a spread study: p's cases on nthreads threads
 * (0: the OpenMP default). */
typedef struct ko_study_worker {
    const ko_problem *p;
    int nthreads;
} ko_study_worker;

/* Runs one task message of ko_study_run_spread (self: a ko_study_worker)
 * and gives its output (malloc'd).  KO_OK, KO_ERR_ARG for a message that
 * does not fit the problem's study, KO_ERR_NOMEM. */
int ko_study_task(void *self, const void *in, size_t in_len, void **out,
                  size_t *out_len);

/* Frees a study result; NULL is a no-op. */
void ko_study_result_destroy(ko_study_result *r);

/* Summary figures of one sweep (used by studies, and by `sweep`). */
void ko_summarize(const ko_model_class *cls, const ko_frame *frames, size_t n,
                  ko_case_summary *s);

#ifdef __cplusplus
}
#endif
#endif /* KNEEOPT_STUDY_H */
