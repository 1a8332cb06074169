/*
 * proposer.h - private: where a search's designs come from.
 *
 * A search is one loop (search.c):
 *
 *   propose (sampler | NLopt subproblems | Ipopt chain) -> evaluate batch
 *     -> archive -> log
 *
 * and a proposer is the part that differs, behind this table, as NLopt's
 * algorithms sit behind one nlopt_optimize.  A sampler proposes designs
 * and the loop evaluates them with the batch evaluator; an optimizer is
 * driven by its own callbacks, so it evaluates its designs itself (with
 * the services of ko_prop_env) and hands back a batch already evaluated.
 *
 * Determinism: a proposer's batches depend only on the problem, its
 * options and what earlier batches returned (the archive, the marker lines
 * it wrote), never on threads or timing.  So a run resumed from its log
 * proposes exactly what an uninterrupted run would have.
 *
 * Rounds: an optimizer's batch is a round of subproblems, valid only as a
 * whole.  It ends with a marker (lines starting with '#') that the loop
 * writes after the round's rows; --resume drops the rows after the last
 * marker (an interrupted round restarts from its own start) and gives
 * each marker line back to restore().
 */
#ifndef KO_SEARCH_PROPOSER_H
#define KO_SEARCH_PROPOSER_H

#include <signal.h>
#include <stdint.h>
#include <stdio.h>

#include "kneeopt/archive.h"
#include "kneeopt/design.h"
#include "kneeopt/search.h"

/* A batch of designs, row-major n x nvars, with their evaluations. */
typedef struct ko_prop_batch {
    size_t n, cap;
    int nvars;
    double *designs;       /* cap * nvars */
    ko_design_eval *evals; /* cap */
    int evaluated;         /* 1: the proposer filled evals */
    char *marker;          /* malloc'd marker lines for the log, or NULL */
} ko_prop_batch;

/* Appends one design (and its evaluation, if e is not NULL).  Returns
 * KO_OK or KO_ERR_NOMEM. */
int ko_prop_batch_push(ko_prop_batch *b, const double *v,
                       const ko_design_eval *e);
void ko_prop_batch_clear(ko_prop_batch *b);
void ko_prop_batch_free(ko_prop_batch *b);

/* What the loop gives a proposer: all borrowed, valid for the run. */
typedef struct ko_prop_env {
    const ko_problem *p; /* prepared */
    const ko_search_opts *o;
    ko_evaluator *ev;          /* the batch evaluator (opts->threads) */
    const ko_archive *archive; /* the front so far, minimisation space,
                                  ids = log indices */
    const double *ref_min;     /* hypervolume reference (min space) */
    const ko_design_eval *nominal;
    /* design of log index id (nvars values); KO_OK or KO_ERR_ARG */
    int (*design_of)(void *core, uint64_t id, double *v);
    void *core;
} ko_prop_env;

typedef struct ko_proposer_class {
    const char *family; /* "sampler", "nlopt", "ipopt" */
    int rounds;         /* 1: batches are rounds with markers (above) */
    /* Makes a proposer for algorithm name (after the family's "nlopt:"
     * prefix, if any); options are opts->options. */
    int (*create)(const ko_prop_env *env, const char *name, void **self,
                  char *err, size_t errlen);
    /* Designs planned, for progress (an upper bound for optimizers). */
    uint64_t (*planned)(void *self);
    /* Fills the next batch (b is cleared by the loop); done designs are
     * in the log already.  b->n == 0 on return: the search is finished.
     * Returns KO_OK, or a status with a message in err. */
    int (*next_batch)(void *self, uint64_t done, ko_prop_batch *b, char *err,
                      size_t errlen);
    /* Optional: the design of log index id, when the proposer can make it
     * again (a sampler); else the loop keeps every design in memory. */
    int (*design_at)(void *self, uint64_t id, double *v);
    /* Optional (rounds): a marker line read back by --resume; *rows grows
     * by the designs the line says its round logged (the loop checks the
     * sum against the round's rows).  Returns KO_OK or KO_ERR_INPUT (a
     * marker this proposer did not write). */
    int (*restore)(void *self, const char *line, uint64_t *rows);
    /* Optional: extra run.json members, each line "  \"key\": value,\n" */
    void (*write_json)(void *self, FILE *f);
    /* Optional: 1 when design i does not depend on the budget (a Sobol
     * sequence), so that the budget is left out of the run's fingerprint
     * and --resume --budget N may extend a finished or interrupted run. */
    int (*extendable)(void *self);
    /* Optional: runs one task that next_batch handed to
     * ko_evaluator_tasks (an MPI worker calls it on its own proposer,
     * made with this class's create from the same problem and options).
     * Returns KO_OK with *out malloc'd, or a status. */
    int (*run_task)(void *self, const void *in, size_t in_len, void **out,
                    size_t *out_len);
    /* The algorithm's name as run.json and the fingerprint give it. */
    const char *(*name)(void *self);
    void (*destroy)(void *self);
} ko_proposer_class;

extern const ko_proposer_class ko_proposer_sampler;

struct ko_sampler;
/* Design i of a sampler's run (the sampler made with the run's kind,
 * dimension, budget and seed), mapped onto d's bounds exactly as the
 * sampler proposer proposes it: for a reader of a store whose rows keep
 * no design vector (kneeopt report).  KO_OK or KO_ERR_ARG (i beyond the
 * sampler). */
int ko_prop_sampler_design(const struct ko_sampler *s, const ko_design_def *d,
                           uint64_t i, double *v);
extern const ko_proposer_class ko_proposer_nlopt;
extern const ko_proposer_class ko_proposer_ipopt;

/* The class of an --algorithm name ("sobol", "nlopt:slsqp", "ipopt"), and
 * the name after the family prefix; NULL if unknown. */
const ko_proposer_class *ko_proposer_find(const char *algorithm,
                                          const char **name);

/* Looks up "key=value" in opts->options: the value, or NULL. */
const char *ko_prop_option(const ko_search_opts *o, const char *key);

/* Where the option that sets key was given, for messages: "--opt
 * KEY=VALUE", or "FILE:LINE: design.optimizer.options.KEY = VALUE". */
const char *ko_prop_where(const ko_search_opts *o, const char *key, char *buf,
                          size_t len);

/* KO_ERR_INPUT with a message naming the valid ones when an option is
 * not among names[0..n-1]; alg names the algorithm. */
int ko_prop_check_names(const ko_search_opts *o, const char *const *names,
                        size_t n, const char *alg, char *err, size_t errlen);

/* The number of option key into *out (untouched when absent); a value
 * that is not a number in [lo, hi] gives KO_ERR_INPUT and a message. */
int ko_prop_num(const ko_search_opts *o, const char *key, double lo, double hi,
                double *out, char *err, size_t errlen);
/* The same for a whole number. */
int ko_prop_int(const ko_search_opts *o, const char *key, double lo, double hi,
                double *out, char *err, size_t errlen);

/* A two-way option: *out = 1 for value a, 0 for b, untouched when
 * absent; anything else gives KO_ERR_INPUT and a message. */
int ko_prop_choice(const ko_search_opts *o, const char *key, const char *a,
                   const char *b, int *out, char *err, size_t errlen);

/* scalarization=chebyshev|epsilon into *chebyshev (epsilon needs two
 * objectives). */
int ko_prop_scalarization(const ko_search_opts *o, int nobj, int *chebyshev,
                          char *err, size_t errlen);

#endif
