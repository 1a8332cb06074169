/* cli.h - the kneeopt command-line tool, callable in-process for tests. */
#ifndef KO_CLI_H
#define KO_CLI_H

#include <stddef.h>
#include <stdio.h>

#include "kneeopt/design.h"

/* Exit statuses. */
enum {
    KO_EXIT_OK = 0,      /* success */
    KO_EXIT_FAILURE = 1, /* ran, but frames or cases failed, or an I/O or
                            internal failure */
    KO_EXIT_USAGE = 2    /* bad command line or bad input file */
};

/* Runs `kneeopt ARGS...` with output to out and messages to err; returns
 * the exit status.  Keeps no state between calls. */
int ko_cli_main(int argc, char *const *argv, FILE *out, FILE *err);

/* ---- shared by the commands (cli.c) ---- */

/* A small option parser: no global state (unlike getopt), so the CLI can
 * be called repeatedly in one process. */
typedef struct ko_args {
    int argc;
    char *const *argv;
    int i;             /* next argument */
    const char *value; /* value of the last option that takes one */
    const char *opt;   /* the option as written without any "=value"
                          ("--threads", "-j"): a message naming it and
                          its value ("%s %s", opt, value) names it once */
    int only_positional;
    char name[64];     /* the option's name, returned by ko_args_next */
    const char *arg;   /* the argument as written, "--name=value" whole
                          ("unknown option '--quiet=1'") */
    char opt_text[68]; /* what opt points to for an option */
} ko_args;

/* Returns the next option's name without dashes ("set", "o", "help"), ""
 * for a positional argument (its text in a->value), or NULL at the end.
 * Options that take a value are listed in `with_value` (names separated by
 * '|'); their value is in a->value, or NULL if missing. */
const char *ko_args_next(ko_args *a, const char *with_value);

/* "kneeopt: error: ..." on err; returns KO_EXIT_USAGE. */
int ko_cli_usage_error(FILE *err, const char *cmd, const char *fmt, ...);
/* The usage error for a bad value of option opt (ko_args.opt, without
 * "=value"): "kneeopt: error: OPT VALUE: ...", VALUE shown as '' when
 * empty ("--threads=") and the prefix "OPT (no value): ..." when value is
 * NULL, so that the option is named once however it was written. */
int ko_cli_value_error(FILE *err, const char *cmd, const char *opt,
                       const char *value, const char *fmt, ...);

/* Whether progress should be shown: --progress forces it, --quiet stops
 * it, otherwise only when the stream is a terminal. */
int ko_cli_show_progress(FILE *err, int forced, int quiet);

/* KO_EXIT_USAGE with a message when file `path` (given with option
 * `what`) is the problem file being read, which it would overwrite, or an
 * existing directory (which would fail only after the work); else
 * KO_EXIT_OK.  NULL path or "-": KO_EXIT_OK. */
int ko_cli_refuse_problem_output(FILE *err, const char *cmd,
                                 const char *problem, const char *what,
                                 const char *path);

/* KO_EXIT_FAILURE (an output that cannot be written, README's exit
 * statuses) with "kneeopt: error: cannot create 'PATH': ..." on err when
 * file `path` cannot be created: its directory is missing, is a file, or
 * is not writable.  It creates and removes the temporary that writing
 * it will make (ko_afile_open), so that a command checks every output
 * before its work rather than fail only after it.  A device or FIFO,
 * which is written in place, is only checked for write access (opening
 * a FIFO would give its reader an end of file).  NULL path or "-":
 * KO_EXIT_OK. */
int ko_cli_probe_output(FILE *err, const char *path);

/* KO_EXIT_USAGE with a message when two output files of one command
 * (options what_a and what_b) are the same file, which would leave only
 * the one written last: the same name (after any leading "./") or, if
 * both exist, the same inode.  Either path NULL or "-": KO_EXIT_OK. */
int ko_cli_refuse_same_output(FILE *err, const char *cmd, const char *what_a,
                              const char *a, const char *what_b,
                              const char *b);

/* A note on err (unless quiet) when threads (0 = the default) is more
 * than the processors this process may use: the extra threads only share
 * them. */
void ko_cli_note_threads(FILE *err, int threads, int quiet);
/* -j/--threads N of command cmd: N a whole number 1..4096 into *threads
 * and KO_EXIT_OK, else the usage error (naming option opt, the value and
 * both limits: 4097 is refused too, not only 0). */
int ko_cli_threads_value(FILE *err, const char *cmd, const char *opt,
                         const char *value, int *threads);

/* The options every command shares: the PROBLEM argument, --set,
 * -o/--output, -q/--quiet and -h/--help. */
#define KO_CLI_MAX_SETS 256
#define KO_CLI_COMMON_VALUES "set|o|output"
typedef struct ko_cli_common {
    const char *cmd;                   /* the command, for messages and help */
    const char *problem;               /* the PROBLEM argument */
    const char *output;                /* -o/--output */
    const char *sets[KO_CLI_MAX_SETS]; /* --set KEY=VALUE, in order */
    size_t nsets;
    int quiet; /* -q/--quiet */
    int exit;  /* the exit status when parsing must stop */
} ko_cli_common;

/* Handles option o (from ko_args_next) if it is a shared one.  Returns 1
 * if handled, 0 if the command must handle it, -1 if parsing must stop
 * with exit status c->exit (help printed, or a usage error reported). */
int ko_cli_common_opt(const ko_args *a, const char *o, ko_cli_common *c,
                      FILE *out, FILE *err);

/* After the options: checks that PROBLEM (and, if required, -o) were
 * given.  Returns KO_EXIT_OK or the usage error's status. */
int ko_cli_common_check(const ko_cli_common *c, int need_output,
                        const char *output_what, FILE *err);

struct ko_problem;
/* Reads a problem file for a command, printing any error; with
 * need_design the file must have a `design:` section.  Returns KO_EXIT_OK
 * with *out set, or the exit status to return. */
int ko_cli_load(FILE *err, const char *path, const char *const *sets,
                size_t nsets, int need_design, struct ko_problem **out);

/* "NAME (key=value, ...)" into buf (cap bytes): the title of a plot of a
 * run with those --set values; numbers shortened to 6 significant digits
 * (the CSVs have them exactly). */
void ko_cli_title(const char *name, const char *const *sets, size_t nsets,
                  char *buf, size_t cap);

/* ---- the one design a command looks at (point.c) ---- */

/*
 * sweep, evaluate and animate show one point of a problem.  On a problem
 * with a `design:` section, a --set KEY=VALUE whose KEY is a design
 * variable (shape.NAME, or a key listed in design.variables) sets the
 * design vector, exactly as `kneeopt evaluate` does; the other --set
 * values override the problem file.  The point is then that design, swept
 * as a search evaluates it (ko_design_evaluate: its warm-started first
 * assembly, the design's branch-jump rule, the sweep stopping at its first
 * failed frame), so that a row of pareto.csv given as --set values gives
 * the same frames, and so the same objectives, as curves/ of the search.
 * Without a design variable set (and need_design 0) the point is the
 * problem file's own sweep, as before design problems existed.
 */
typedef struct ko_cli_point {
    struct ko_problem *p; /* owned: the problem with the plain overrides */
    int is_design;        /* 1: the point is design v of p->design */
    int ndesign;          /* --set values that named design variables */
    double v[KO_MAX_DVARS]; /* the design (p->design's order): the
                               nominal values but for those set */
    char title[512];        /* "NAME (key=value, ...)": plot titles */
} ko_cli_point;

/* Reads c->problem with c->sets split as above (need_design: the file
 * must have a `design:` section, and the point is always a design).
 * Prints errors (a shape.NAME the problem has no design variable for, a
 * value that is no finite number or outside the key's range) and notes
 * (a design value outside its bounds, unless c->quiet).  Returns
 * KO_EXIT_OK with *pt filled (free with ko_cli_point_free), or the exit
 * status to return. */
int ko_cli_point_load(FILE *err, const ko_cli_common *c, int need_design,
                      ko_cli_point *pt);
void ko_cli_point_free(ko_cli_point *pt); /* NULL or freed: no-op */

/* The point's model (a design's parameters with its shape modes applied)
 * in *out (free with ko_model_destroy): for drawing its geometry.
 * Returns KO_EXIT_OK or the exit status, the error printed. */
int ko_cli_point_model(FILE *err, const ko_cli_point *pt,
                       struct ko_model **out);

/* The point's sweep into frames (pt->p->nframes, caller-owned) and
 * stats (may be NULL); for a design also its evaluation in *e (may be
 * NULL; a design whose parameters make no model has e->reason
 * KO_DREASON_GEOMETRY and every frame not_reached).  Prepares the design
 * on first use.  Returns KO_EXIT_OK or the exit status, the error
 * printed. */
int ko_cli_point_sweep(FILE *err, ko_cli_point *pt, struct ko_frame *frames,
                       struct ko_sweep_stats *stats, struct ko_design_eval *e);

int ko_cmd_sweep(int argc, char *const *argv, FILE *out, FILE *err);
int ko_cmd_study(int argc, char *const *argv, FILE *out, FILE *err);
int ko_cmd_evaluate(int argc, char *const *argv, FILE *out, FILE *err);
int ko_cmd_optimize(int argc, char *const *argv, FILE *out, FILE *err);
int ko_cmd_simulate(int argc, char *const *argv, FILE *out, FILE *err);
int ko_cmd_report(int argc, char *const *argv, FILE *out, FILE *err);
int ko_cmd_animate(int argc, char *const *argv, FILE *out, FILE *err);

struct ko_eval_backend;
struct ko_search_opts;
/*
 * The MPI build's seam (cli_mpi.c; docs/mpi.md), called by a command that
 * spreads its work just before the work.  In a job of one process (or
 * without MPI) it returns KO_EXIT_OK and leaves *backend NULL.  On rank
 * 0 it prepares p (ko_design_prepare), meets the workers and returns
 * KO_EXIT_OK with *backend set, or prints the first failure of any rank
 * and returns its exit status.  On a worker it prepares p, meets, then
 * evaluates what rank 0 sends (with so's threads, and so's algorithm
 * for an optimizer's subproblems) until it is done: returns rank 0's exit
 * status with *served = 1 (the command must then return it at once).
 */
int ko_cli_distribute(FILE *err, struct ko_problem *p,
                      const struct ko_search_opts *so,
                      const struct ko_eval_backend **backend, int *served);

struct ko_study_spread;
/*
 * The same for `study`: in a job of one process it leaves sp spreading
 * nothing (procs 1).  On rank 0 it meets the workers and sets sp to hand
 * the cases out over the ranks, or prints the first failure of any rank
 * and returns its exit status.  On a worker it meets, then runs the
 * cases rank 0 sends (with `threads` threads) until it is done: returns
 * rank 0's exit status with *served = 1.
 */
int ko_cli_distribute_study(FILE *err, struct ko_problem *p, int threads,
                            struct ko_study_spread *sp, int *served);
/* After a distributed study on rank 0 (unless quiet): the tasks of cases
 * each rank ran. */
void ko_cli_distribute_study_note(FILE *err, int quiet);

/* After a distributed command on rank 0 (unless quiet): the designs each
 * rank evaluated. */
void ko_cli_distribute_note(FILE *err, int quiet);

/* The usage text of a command (or the tool's). */
const char *ko_cli_usage(const char *cmd);

#endif
