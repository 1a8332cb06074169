/*
 * kneeopt/solver.h - the inner equilibrium solver and the flexion sweep.
 *
 * ko_newton_solve: a bounded damped Newton method on the weighted residual
 * w .* F(x) with the model's analytic Jacobian, for a warm-started frame.
 * Backtracking line search on 0.5 |w.*F|^2, steps projected onto the box
 * bounds, and a Levenberg-Marquardt step when the Newton step fails.
 * ko_lm_solve: Levenberg-Marquardt for the first assembly of a sweep, from a
 * rough initial guess.  ko_sweep_run: the flexion sweep, frame by frame,
 * each warm-started from the frames before with a secant predictor, halving
 * the flexion step when a frame fails, and where that does not reach it
 * following the branch by arclength: past a detour, or to a fold (a limit
 * point), which is named with its angle.
 *
 * Nothing here allocates: all work arrays are on the stack (nx <= KO_MAX_X)
 * and the caller supplies the frame slots.
 */
#ifndef KNEEOPT_SOLVER_H
#define KNEEOPT_SOLVER_H

#include <stddef.h>

#include "kneeopt/model.h"

#ifdef __cplusplus
extern "C" {
#endif

/* Solver options.  NULL means all defaults; a zero field means its default
 * (as KINSOL's KINSetFuncNormTol(0)). */
typedef struct ko_solver_opts {
    double ftol;         /* converged when max |w_i F_i| <= ftol (1e-9) */
    double xtol;         /* stalled when a step is below
                            xtol * (|x| + xtol) and F is not small (1e-14) */
    int max_iter;        /* Newton iterations per frame (40) */
    int assembly_iter;   /* LM iterations for the first assembly (1000) */
    int max_halvings;    /* flexion-step halvings before a frame fails (10) */
    int stop_on_failure; /* 1: a sweep stops at its first failed frame and
                            marks the rest not_reached (design searches:
                            one failure makes a design infeasible) */
    int allow_jumps;     /* with stop_on_failure: 1 lets a sweep jump to
                            another branch at a fold and go on (the frame
                            is then converged with reason branch_jump);
                            0 stops it there with reason fold.  Sweeps
                            that do not stop on failure always jump. */
} ko_solver_opts;

/* Fills in the defaults for zero fields and checks the values.
 * Returns KO_OK or KO_ERR_ARG (a negative or NaN field). */
int ko_solver_opts_resolve(const ko_solver_opts *in, ko_solver_opts *out);

/* Result of one solve. */
typedef struct ko_solve_info {
    int converged;   /* 1 if the frame is a valid solution */
    int reason;      /* ko_reason: KO_REASON_OK or why not */
    int iterations;  /* Newton (or LM) iterations taken */
    int nfev;        /* residual+Jacobian evaluations */
    double residual; /* max |w_i F_i| at x: what the tolerance tests */
} ko_solve_info;

/*
 * Solves the weighted system w .* F(x; theta, fq) = 0 by damped Newton.
 *   w:      nx weights (> 0).
 *   lb, ub: nx box bounds; x is projected into the box first.
 *   x:      nx, in: the starting guess, out: the last iterate.
 *   opts:   resolved options (ko_solver_opts_resolve), not NULL.
 * On return info->converged says whether max|w.*F| <= ftol was reached and
 * the model's physical check passed.  A solution pinned at a bound with
 * a non-zero residual reports the model's bound reason (e.g.
 * patella_off_surface).  Returns KO_OK, or < 0 if the model failed fatally.
 */
int ko_newton_solve(const ko_model *m, double theta, double fq, const double *w,
                    const double *lb, const double *ub, double *x,
                    const ko_solver_opts *opts, ko_solve_info *info);

/* ko_newton_solve for a frame context already built with ko_model_frame
 * (the sweep builds it once a frame and reuses it for the outputs). */
int ko_newton_solve_frame(const ko_model *m, const ko_frame_ctx *ctx,
                          const double *w, const double *lb, const double *ub,
                          double *x, const ko_solver_opts *opts,
                          ko_solve_info *info);

/* Levenberg-Marquardt (Nielsen's damping update, Marquardt scaling) on the
 * same weighted system, for a first assembly from a rough guess; up to
 * opts->assembly_iter iterations.  Same conventions as ko_newton_solve. */
int ko_lm_solve(const ko_model *m, double theta, double fq, const double *w,
                const double *lb, const double *ub, double *x,
                const ko_solver_opts *opts, ko_solve_info *info);

/* One frame of a sweep: inputs, solution, outputs and solver report. */
typedef struct ko_frame {
    double theta;           /* knee flexion (deg) */
    double fq;              /* quadriceps force (N) */
    double x[KO_MAX_X];     /* unknowns, model order */
    double out[KO_MAX_OUT]; /* model outputs, model order */
    double residual;        /* max |w_i F_i|: what the tolerance tests */
    int iterations;         /* Newton iterations for this frame */
    int converged;          /* 1 or 0 */
    int reason;             /* ko_reason */
    double fold_theta;      /* reasons fold and branch_jump: the flexion
                               angle (deg) of the limit point where the
                               branch before folds; NaN otherwise */
} ko_frame;

/* Writes an unsolved frame: no state, no outputs (NaN), converged 0 and
 * the reason. */
void ko_frame_unsolved(ko_frame *fr, double theta, double fq, int reason,
                       double residual, int iterations);

/* Totals over a sweep. */
typedef struct ko_sweep_stats {
    size_t nframes;
    size_t nconverged;
    size_t first_failed; /* index of the first failed frame, or nframes */
    long iterations;     /* Newton + LM iterations in all */
    long nfev;           /* residual+Jacobian evaluations in all */
    int halvings;        /* flexion-step halvings used */
    int assembly_lm;     /* 1 if the first frame needed LM */
    int folds;           /* folds met (each named in a frame's reason) */
    double first_fold;   /* flexion angle of the first (deg), or NaN */
    int alarms;          /* converged frames the off-branch check doubted */
    int confirmed;       /* ... of them confirmed by one Newton solve at
                            the step's midpoint, without a branch follow */
    int follows;         /* arclength branch follows run (for the other
                            alarms, and where shorter steps failed) */
} ko_sweep_stats;

/*
 * Runs a flexion sweep.
 *   theta:  n flexion angles (deg), in order of solution.
 *   fq:     n quadriceps forces (N), or NULL to use fq0 at every frame.
 *   x0:     nx initial guess for the first frame.
 *   w:      nx residual weights.
 *   frames: n caller-owned slots, all written (failed frames flagged).
 *   stats:  may be NULL.
 * Returns KO_OK when the sweep ran (frames may still have failed: see
 * converged/reason and stats), KO_ERR_ARG, or < 0 on a fatal model error.
 */
int ko_sweep_run(const ko_model *m, const double *theta, const double *fq,
                 double fq0, size_t n, const double *x0, const double *w,
                 const ko_solver_opts *opts, ko_frame *frames,
                 ko_sweep_stats *stats);

#ifdef __cplusplus
}
#endif
#endif /* KNEEOPT_SOLVER_H */
