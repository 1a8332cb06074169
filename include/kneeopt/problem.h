/*
 * kneeopt/problem.h - problem files: a model, its parameters, the flexion
 * range and load, solver settings and an optional sensitivity study.
 *
 * Problem files are YAML (see docs/problem-file.md, or `kneeopt help
 * problem`).  Every key is checked: a missing, unknown, malformed or
 * out-of-range key gives an error that names the file, the line and the key
 * path and says what was expected.
 */
#ifndef KNEEOPT_PROBLEM_H
#define KNEEOPT_PROBLEM_H

#include <stddef.h>
#include <stdio.h>

#include "kneeopt/load.h"
#include "kneeopt/model.h"
#include "kneeopt/solver.h"

#ifdef __cplusplus
extern "C" {
#endif

#define KO_STUDY_MAX_KEYS 2
#define KO_STUDY_MAX_ANGLES 16
#define KO_KEY_MAX 128
/* Largest problem file (each base file too) and CSV table read, in bytes:
 * far above any real one (the shipped problems are a few kB), low enough
 * that a wrong file name is refused at once instead of read into memory. */
#define KO_MAX_PROBLEM_FILE_BYTES (16u << 20)
#define KO_MAX_TABLE_FILE_BYTES (1u << 20)

/* One varied key of a study. */
typedef struct ko_study_axis {
    char key[KO_KEY_MAX]; /* scalar key path, e.g. "hinge.x" */
    size_t n;             /* number of values */
    double *values;       /* absolute values (offsets already added) */
    double *offsets;      /* value - base value, for the summary */
} ko_study_axis;

/* A sensitivity study: one or two keys varied, every combination run. */
typedef struct ko_study_def {
    char name[64];
    int naxes; /* 0 (no study), 1 or 2 */
    ko_study_axis axes[KO_STUDY_MAX_KEYS];
    size_t nangles;                          /* study.summary_angles */
    double angles[KO_STUDY_MAX_ANGLES];      /* flexion angles (deg) */
    size_t angle_frame[KO_STUDY_MAX_ANGLES]; /* their frame indices */
    char where[256]; /* "FILE:LINE" of study.vary, for messages */
} ko_study_def;

typedef struct ko_problem {
    char *path;                /* the file it was read from */
    char **sets;               /* the nsets --set strings applied to it,
                                  "KEY=VALUE", in order (run.json keeps
                                  them, so a report loads the same) */
    size_t nsets;
    char name[64];             /* `name:`, or the file's base name */
    const ko_model_class *cls; /* `model:` */
    void *params;              /* cls->params_size bytes, all filled */
    double fq;                 /* quadriceps.force (N); under the load
                                  modes measured and rig the model's
                                  reference load, at which sweeps are
                                  solved before ko_load_apply */
    ko_load load;              /* `load:` (mode constant without one) */
    double flex_start, flex_stop, flex_step; /* flexion.* (deg) */
    size_t nframes;
    double *theta;            /* nframes angles (deg) */
    double weights[KO_MAX_X]; /* solver.weights, model order */
    double x0[KO_MAX_X];      /* solver.initial_guess, model order */
    ko_solver_opts solver;    /* resolved solver options */
    ko_study_def study;
    struct ko_design_def *design; /* the `design:` section, or NULL */
    struct ko_sim_def *sim;       /* the `simulate:` section (trials read
                                     and processed), or NULL */
    unsigned long long hash;      /* ko_problem_fingerprint, for run
                                     records and --resume */
} ko_problem;

/* The loads kneeopt solves (N): every force scales with the quadriceps
 * force, so any positive normal number would do for the equations; below
 * 1e-30 N or above 1e12 N a load is a typing error, not a knee. */
#define KO_FQ_MIN 1e-30
#define KO_FQ_MAX 1e12

/*
 * Reads a problem file and applies command-line overrides.
 *   sets:  nsets strings "KEY=VALUE" (from --set), applied to the file's
 *          tree before it is checked, so a VALUE is validated like the file's
 *          own; an unknown KEY is an error naming "--set".
 * Returns KO_OK, or KO_ERR_IO / KO_ERR_PARSE / KO_ERR_INPUT / KO_ERR_RANGE /
 * KO_ERR_NONFINITE with "FILE:LINE: KEY: what was expected" in err.
 */
int ko_problem_load(const char *path, const char *const *sets, size_t nsets,
                    ko_problem **out, char *err, size_t errlen);

/* Frees a problem; NULL is a no-op. */
void ko_problem_destroy(ko_problem *p);

/*
 * Sets the scalar named by a key path in a copy of the problem's params:
 * a model parameter ("hinge.x", "femur.points[3][1]") or
 * "quadriceps.force" (written to *fq).  The value is checked first
 * (ko_problem_check_scalar).  Returns KO_OK, KO_ERR_INPUT if the path
 * names no scalar, or the check's status (nothing is set then).
 */
int ko_problem_set_scalar(const ko_problem *p, void *params, double *fq,
                          const char *path, double value);

/* Checks a value for a scalar key path as the problem file's own would be
 * checked (finite, within the key's range; quadriceps.force > 0).
 * Returns KO_OK, or KO_ERR_NONFINITE / KO_ERR_RANGE / KO_ERR_INPUT with a
 * message naming the key in msg. */
int ko_problem_check_scalar(const ko_problem *p, const char *path, double value,
                            char *msg, size_t len);

/* Reads the scalar a key path names, as ko_problem_set_scalar sets it. */
int ko_problem_get_scalar(const ko_problem *p, const void *params, double fq,
                          const char *path, double *value);

/* Builds the model of a problem's own parameters. */
int ko_problem_model(const ko_problem *p, ko_model **out, char *err,
                     size_t errlen);

/*
 * Writes what the problem means as text, one "key: value" line per
 * resolved value in a fixed order and spelling: the model and each of its
 * parameters (a table by its rows), quadriceps.force, the load mode
 * when it is not constant (a measured table by its rows, the rig's
 * values; a problem without `load:` keeps its text), the flexion angles
 * (start, step, frames), the solver settings, the study and the design
 * section.  Numbers are the shortest text that reads back exactly.  Left
 * out, as they change no result: comments and formatting, which file
 * (problem or base) gave a value, how it was spelt (1e3 or 1000), table
 * file names, `name`, `description`, `study.name`, and design.optimizer
 * (a search fingerprints the algorithm and options it runs with itself).
 * Returns KO_OK, KO_ERR_ARG, or KO_ERR_IO if writing failed.
 */
int ko_problem_write_canonical(FILE *out, const ko_problem *p);

/* FNV-1a (64-bit) of the canonical text: p->hash, which a search's log
 * records so that --resume continues only the same problem however its
 * files are written.  0 if out of memory. */
unsigned long long ko_problem_fingerprint(const ko_problem *p);

/* Writes the problem-file reference (every key, its unit and meaning) as
 * Markdown; the same text is docs/problem-file.md. */
void ko_problem_reference(FILE *out);

#ifdef __cplusplus
}
#endif
#endif /* KNEEOPT_PROBLEM_H */
