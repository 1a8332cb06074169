/* fold.h - private: following an equilibrium branch through the frames
 * where natural continuation in the flexion angle fails, to tell a fold
 * (a limit point, where the branch turns back and the patella must jump
 * to another branch) from a frame the Newton steps merely missed. */
#ifndef KO_SOLVE_FOLD_H
#define KO_SOLVE_FOLD_H

#include "kneeopt/solver.h"

enum {
    KO_FOLLOW_LOST = 0,    /* the branch could not be followed (it left the
                              box, or the work bound was reached) */
    KO_FOLLOW_REACHED = 1, /* the branch reaches the target frame */
    KO_FOLLOW_FOLD = 2,    /* the branch turns back before it */
    KO_FOLLOW_CONFIRMED = 3 /* not followed: the sweep's midpoint check
                               (sweep.c) confirmed the root as it stands */
};

/*
 * Follows the solution branch through the solved state x0 at (th0, fq0)
 * towards (th1, fq1) by pseudo-arclength continuation in
 * lambda = (theta - th0) / (th1 - th0) (fq moving in proportion), so that
 * it passes a limit point where continuation in theta cannot.
 * On KO_FOLLOW_REACHED x is the solution at th1 and *info its report
 * (converged, the model's check passed); on KO_FOLLOW_FOLD *theta_fold is the angle (deg) at which
 * the branch turns back.  Returns < 0 on a fatal model error.
 */
int ko_branch_follow(const ko_model *m, double th0, double fq0, double th1,
                     double fq1, const double *x0, const double *w,
                     const double *lb, const double *ub,
                     const ko_solver_opts *opts, double *x,
                     ko_solve_info *info, double *theta_fold);

/* The branch's slope at its point x at (th, fq): dx = dx/dlambda with
 * theta = th + lambda dth and fq = fq + lambda dfq, from
 * J_x dx = -G_lambda (G_lambda by a central difference, 1e-6 in lambda;
 * the weights w cancel).  Returns the residual evaluations it made (3),
 * or -1 where the model is undefined or J_x singular. */
int ko_branch_slope(const ko_model *m, double th, double fq, double dth,
                    double dfq, const double *x, const double *w, double *dx);

/* Guess j (0, 1, ...) of a deterministic multistart: base with each
 * contact unknown (one bounded by the ends of a surface) moved to a point
 * of a Kronecker lattice over the inner 80 % of its range.  Returns 0, or
 * 1 when the model has no such unknown (x is then base). */
int ko_lattice_guess(const ko_model *m, int j, const double *base,
                     const double *lb, const double *ub, double *x);

#endif
