/*
 * loader.h - private: the problem-file reader's helpers, shared by the
 * sections that live in other files (the design section).  Every helper
 * marks what it reads as used and writes "FILE:LINE: KEY: message" into
 * the loader's error buffer.
 */
#ifndef KO_IO_LOADER_H
#define KO_IO_LOADER_H

#include <stddef.h>

#include "io/ydoc.h"
#include "kneeopt/problem.h"

typedef struct loader {
    ko_ydoc *doc;
    ko_ynode *root;
    const char *file; /* top-level file, for errors without a node */
    char *err;
    size_t errlen;
    const ko_problem *prob; /* being read: its class once `model` is */
} loader;

/* Is path (indices as [0], [12]) a key a problem of class cls may have, or
 * a mapping or list on the way to one?  cls NULL: the keys every problem
 * may have; p (may be NULL) gives the objectives' names. */
int ko_ld_key_known(const ko_problem *p, const ko_model_class *cls,
                    const char *path);

/* The nearest known key to an unknown path, by edit distance of its last
 * step among the keys of the same parent: writes "`hinge.x`" (or "`a` or
 * `b`" for a tie) to out and returns 1, or returns 0 if none is close. */
int ko_ld_key_nearest(const ko_problem *p, const ko_model_class *cls,
                      const char *path, char *out, size_t len);

const char *ko_ld_kind_name(const ko_ynode *n);
int ko_ld_fail_at(loader *L, const ko_ynode *n, const char *key, int status,
                  const char *fmt, ...);
int ko_ld_fail_missing(loader *L, const char *key, const char *what);
int ko_ld_number_at(loader *L, const ko_ynode *n, const char *key,
                    const char *unit, double lo, int lo_excl, double hi,
                    double *out);
/* A number at a key path; optional when dflt is not NULL. */
int ko_ld_number(loader *L, const char *key, const char *unit, double lo,
                 int lo_excl, double hi, const double *dflt, double *out);
int ko_ld_integer(loader *L, const char *key, int lo, int hi, int dflt,
                  int *out);
/* A scalar string; *out NULL when absent and not required. */
int ko_ld_string(loader *L, const char *key, int required, const char **out);
int ko_ld_mapping_or_absent(loader *L, const char *key, ko_ynode **out);
int ko_ld_value_list(loader *L, const char *key, double **out, size_t *nout);
/* An optional true/false at a key path; *out keeps its value if absent. */
int ko_ld_bool(loader *L, const char *key, int *out);
/* The frame index of flexion angle v (deg) read at node n: v must be one
 * of the sweep's angles, flexion.start + i * flexion.step. */
int ko_ld_frame_index(loader *L, const ko_problem *p, const ko_ynode *n,
                      const char *key, double v, size_t *frame);

/* The design section (io/design_load.c); p->design stays NULL without a
 * `design:` key. */
int ko_ld_design(loader *L, ko_problem *p);

/* The load section (io/load_read.c): the mode, its table or rig; p->load
 * stays constant without a `load:` key.  ko_ld_load_check, once the
 * flexion range, study and design are read, checks that the load is
 * defined at every frame and that nothing varies quadriceps.force when
 * it is not the load. */
int ko_ld_load(loader *L, ko_problem *p);
int ko_ld_load_check(loader *L, ko_problem *p);

/* The simulate section (io/sim_load.c): reads and processes the trials;
 * p->sim stays NULL without a `simulate:` key. */
int ko_ld_simulate(loader *L, ko_problem *p);

#endif
