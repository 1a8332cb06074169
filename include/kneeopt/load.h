/*
 * kneeopt/load.h - load modes: the quadriceps force of each frame.
 *
 *   constant  the problem's quadriceps.force at every frame (the thesis's
 *             sweeps and studies);
 *   measured  Fq as a function of flexion, from a table of (theta, Fq)
 *             pairs, linearly interpolated (ko_fq_table);
 *   rig       a virtual Oxford rig (docs/loads.md): a vertical load
 *             through hip and ankle, and at each frame the quadriceps
 *             force that balances the rig's flexion moment about the
 *             knee, Fq = M_rig(theta) / ma_eff(theta).
 *
 * A model with a reference load (ko_model_class.fq_ref > 0) is linear in
 * its forces and Fq together, and a sweep solves every frame at that load
 * and scales: its geometry (ma_eff, angles, positions) does not depend on
 * Fq.  So a sweep solved at one constant load gives the frames under any
 * other load by scaling each frame's forces: ko_load_apply does that,
 * with no new solve.  The modes other than constant need such a model.
 *
 * Everything here is const after setup and may be shared by threads.
 */
#ifndef KNEEOPT_LOAD_H
#define KNEEOPT_LOAD_H

#include <stddef.h>

#include "kneeopt/model.h"
#include "kneeopt/solver.h"

#ifdef __cplusplus
extern "C" {
#endif

typedef enum ko_load_mode {
    KO_LOAD_CONSTANT = 0, /* quadriceps.force (the default) */
    KO_LOAD_MEASURED,     /* Fq(theta) from a table */
    KO_LOAD_RIG           /* the Fq that balances an Oxford rig */
} ko_load_mode;

/* Token of a mode in problem files ("constant", "measured", "rig"). */
const char *ko_load_mode_token(int mode);

/* Quadriceps force against flexion: n >= 2 rows, theta strictly
 * increasing, every value finite, fq >= 0.  The arrays are owned by the
 * table (ko_fq_table_set copies; ko_fq_table_clear frees). */
typedef struct ko_fq_table {
    size_t n;
    double *theta; /* n knee flexion angles (deg) */
    double *fq;    /* n quadriceps forces (N) */
} ko_fq_table;

/*
 * Fills t with copies of theta[n] (deg) and fq[n] (N), whatever a reader
 * took them from (a CSV table, a trial of a knee simulator).  Checks the
 * contract above; on failure t is left empty and err says which row
 * (from 0) breaks it.  Returns KO_OK, KO_ERR_INPUT (fewer than 2 rows,
 * theta not increasing, fq < 0), KO_ERR_NONFINITE or KO_ERR_NOMEM.
 */
int ko_fq_table_set(ko_fq_table *t, const double *theta, const double *fq,
                    size_t n, char *err, size_t errlen);

/* Frees the table's arrays and empties it; an empty table is a no-op. */
void ko_fq_table_clear(ko_fq_table *t);

/* Fq (N) at flexion theta (deg), linear between the rows.  Returns
 * KO_OK, or KO_ERR_RANGE when theta lies outside [theta[0],
 * theta[n-1]] (no extrapolation) or the table is empty. */
int ko_fq_table_eval(const ko_fq_table *t, double theta, double *fq);

/*
 * A virtual Oxford rig (Zavatsky 1997; docs/loads.md): the hip centre H
 * slides on a vertical guide, the ankle centre A is fixed, thigh H-K and
 * shank K-A are rigid and meet at the knee centre K with flexion theta
 * (0 = straight leg), and a vertical load pushes the hip down towards
 * the ankle.  Pins at hip and ankle and a frictionless guide make the
 * leg a two-force member: the load passes along H-A.
 */
typedef struct ko_rig {
    double load;       /* vertical load at the hip (N), > 0 */
    double thigh;      /* hip centre to knee centre (cm), > 0 */
    double shank;      /* knee centre to ankle centre (cm), > 0 */
    double hip_offset; /* horizontal distance of the hip's guide from the
                          ankle centre (cm); 0 = hip above the ankle */
} ko_rig;

/*
 * The rig's flexion moment about the knee (N cm) at flexion theta (deg):
 *   |HA|^2 = thigh^2 + shank^2 + 2 thigh shank cos(theta),
 *   y_H = sqrt(|HA|^2 - hip_offset^2)        (the hip's height),
 *   M = load * thigh * shank * sin(theta) / y_H.
 * Returns KO_OK, or KO_ERR_RANGE when the hip cannot reach its guide at
 * theta (|HA| <= |hip_offset|) or the result is not finite.
 */
int ko_rig_moment(const ko_rig *r, double theta, double *moment);

/* A problem's load (ko_problem.load). */
typedef struct ko_load {
    int mode;               /* ko_load_mode */
    ko_fq_table table;      /* KO_LOAD_MEASURED */
    char path[KO_PATH_MAX]; /* its file, for messages and run records */
    ko_rig rig;             /* KO_LOAD_RIG */
} ko_load;

/*
 * The quadriceps force (N) of a frame at flexion theta (deg) whose
 * effective quadriceps moment arm is ma_eff (cm; used by the rig only).
 * Returns KO_OK; KO_ERR_RANGE outside a table or the rig's reach, or
 * when the rig's moment is negative (theta < 0: the load extends the
 * knee, which no pulling quadriceps balances); 1 when the rig cannot be
 * balanced: ma_eff is not finite, or not > 0 (the quadriceps would not
 * extend the knee) at a frame with a moment to hold.  At theta = 0 the
 * rig's moment is 0 and so is Fq, whatever ma_eff.
 */
int ko_load_fq(const ko_load *ld, double theta, double ma_eff, double *fq);

/*
 * Rescales frames[n], solved at constant loads (each frame's fq), to the
 * load mode's force at each frame: every force of the state and the
 * outputs times Fq_k / fq (the model's unknowns and outputs in N), the
 * output `Fq` and the frame's fq set to Fq_k.  A frame whose load is not
 * defined (ko_load_fq) is marked not converged with reason
 * no_extension_moment; with stop_on_failure the frames after it are
 * then marked not_reached.  stats (may be NULL) is updated: nconverged,
 * first_failed.  A constant load changes nothing.
 * Returns KO_OK, or KO_ERR_ARG (a model without a reference load or an
 * `ma_eff` output for the rig).
 */
int ko_load_apply(const ko_load *ld, const ko_model_class *cls,
                  ko_frame *frames, size_t n, int stop_on_failure,
                  ko_sweep_stats *stats);

#ifdef __cplusplus
}
#endif
#endif /* KNEEOPT_LOAD_H */
