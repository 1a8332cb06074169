/*
 * kneeopt/design.h - design problems: which quantities of a model problem
 * may change and within what bounds, what is optimised and what must hold.
 *
 * A design problem is a model problem file with a `design:` section (see
 * docs/problem-file.md).  A design is a vector of values, one per design
 * variable: a scalar key path of the problem ("hinge.x") or the amplitude
 * of a spline shape mode ("shape.NAME"), which moves chosen control points
 * of a surface along their local normals.  Evaluating a design runs one
 * warm-started flexion sweep and reduces it to objectives and constraint
 * margins; a design that fails any constraint is infeasible, with its
 * reason, and never enters a Pareto front.
 */
#ifndef KNEEOPT_DESIGN_H
#define KNEEOPT_DESIGN_H

#include <stddef.h>

#include "kneeopt/model.h"
#include "kneeopt/problem.h"
#include "kneeopt/solver.h"

#ifdef __cplusplus
extern "C" {
#endif

#define KO_MAX_DVARS 32
#define KO_MAX_MODES 16
#define KO_MAX_OBJ 4
#define KO_MAX_CONS 24
#define KO_MAX_DOPTS 16 /* design.optimizer.options entries */

typedef enum ko_dvar_kind { KO_DVAR_SCALAR, KO_DVAR_MODE } ko_dvar_kind;

typedef struct ko_design_var {
    char key[KO_KEY_MAX]; /* "hinge.x", or "shape.NAME" for a mode */
    ko_dvar_kind kind;
    int mode;            /* KO_DVAR_MODE: index into modes[] */
    double lower, upper; /* bounds (unit of the key; modes in cm) */
    double nominal;      /* the problem's value (0 for a mode) */
} ko_design_var;

typedef struct ko_shape_mode {
    char name[64];
    const ko_param_desc *surface; /* a KO_PARAM_POINTS entry */
    size_t npts;                  /* control points moved */
    size_t idx[KO_MAX_SPLINE_POINTS];
    double weight[KO_MAX_SPLINE_POINTS];
    /* unit normals of the nominal surface at those points, pointing
     * towards the opposing surface (for the femur away from the bone,
     * for the patella away from the patella) */
    double normal[2 * KO_MAX_SPLINE_POINTS];
} ko_shape_mode;

typedef enum ko_aggregate {
    KO_AGG_MEAN,
    KO_AGG_MAX,
    KO_AGG_MIN,
    KO_AGG_AT
} ko_aggregate;

typedef struct ko_objective {
    char name[64];     /* column name in the outputs */
    char quantity[32]; /* a frame column: "ma_eff", "Fr", ... */
    int column;        /* ko_frames_column of quantity */
    ko_aggregate agg;
    double angle; /* KO_AGG_AT: flexion angle (deg) */
    size_t frame; /* KO_AGG_AT: its frame index */
    int maximize; /* 1: maximise, 0: minimise */
    int per_fq;   /* 1: divide by the quadriceps force */
    int sim;      /* 0: a frame quantity (column); 1 + q: the RMSE of
                     compared quantity q (0 Fr, 1 alpha, 2 ma_pl) against
                     the problem's simulator trials, mean over trials
                     (rmse_Fr, rmse_alpha, rmse_ma_pl); KO_SIM_NQ + 1:
                     rmse_total, the sum of the three means divided by
                     KO_RMSE_SCALE_* (column -1) */
} ko_objective;

/* The scales of rmse_total: RMSE_Fr / 10 N + RMSE_alpha / 1 deg +
 * RMSE_ma_pl / 0.1 cm, each a mean over the trials: one unit is about
 * the thesis's own RMSE (Table 5: 10.78 N, 1.88 deg, 0.049 cm). */
#define KO_RMSE_SCALE_FR 10.0
#define KO_RMSE_SCALE_ALPHA 1.0
#define KO_RMSE_SCALE_MAPL 0.1

/* 1 if any objective of d is an RMSE against simulator trials: such a
 * problem has no exact gradient (ko_design_gradient refuses it). */
int ko_design_uses_trials(const struct ko_design_def *d);

/* Why a design is infeasible.  X(name, token, message) */
#define KO_DREASON_LIST(X)                                                     \
    X(KO_DREASON_OK, "ok", "feasible: every frame converged, every "          \
      "constraint holds")                                                      \
    X(KO_DREASON_GEOMETRY, "invalid_geometry",                                 \
      "the design's parameters do not make a valid model (detail: which)")     \
    X(KO_DREASON_FRAMES, "frames_failed",                                      \
      "a frame of the sweep failed (detail: the angle and the frame's "       \
      "reason); the sweep stops there")                                        \
    X(KO_DREASON_CONTACT, "contact_margin",                                    \
      "a contact point comes closer to the end of its surface than "          \
      "design.constraints.contact_margin")                                     \
    X(KO_DREASON_ALPHA, "patellar_angle",                                      \
      "the patellar angle leaves design.constraints.patellar_angle")           \
    X(KO_DREASON_CURVATURE, "curvature_sign_change",                           \
      "a shape mode adds a curvature sign change (an inflection) to a "       \
      "surface")                                                               \
    X(KO_DREASON_NONFINITE, "nonfinite_objective",                             \
      "an objective is not finite")                                            \
    X(KO_DREASON_OVERLAP, "surfaces_overlap",                                  \
      "the patellar surface passes into the femoral one somewhere (detail: "  \
      "how deep and at what angle) by more than "                             \
      "design.constraints.overlap")                                            \
    X(KO_DREASON_BRANCH_JUMP, "branch_jump",                                   \
      "the equilibrium branch folds within the flexion range (detail: the "   \
      "angle): the patella would jump to another branch; allowed with "       \
      "design.constraints.branch_jump: allowed")

#define KO_DREASON_ENUM_(name, tok, msg) name,
typedef enum ko_dreason {
    KO_DREASON_LIST(KO_DREASON_ENUM_) KO_DREASON_COUNT
} ko_dreason;
#undef KO_DREASON_ENUM_

const char *ko_dreason_token(int r);
/* One-sentence explanation of a design reason. */
const char *ko_dreason_message(int r);

/* How a design's first frame was assembled.  X(name, token) */
#define KO_ASSEMBLY_LIST(X)                                                    \
    X(KO_ASSEMBLY_NONE, "none")       /* not assembled (or no sweep) */      \
    X(KO_ASSEMBLY_WARM, "warm_start") /* from the nominal's first frame */   \
    X(KO_ASSEMBLY_GUESS, "initial_guess") /* from solver.initial_guess */    \
    X(KO_ASSEMBLY_HOMOTOPY, "homotopy")   /* nominal -> candidate path */    \
    X(KO_ASSEMBLY_MULTISTART, "multistart")

#define KO_ASSEMBLY_ENUM_(name, tok) name,
typedef enum ko_assembly {
    KO_ASSEMBLY_LIST(KO_ASSEMBLY_ENUM_) KO_ASSEMBLY_COUNT
} ko_assembly;
#undef KO_ASSEMBLY_ENUM_

const char *ko_assembly_token(int a);

typedef struct ko_design_def {
    int nvars;
    ko_design_var vars[KO_MAX_DVARS];
    int nmodes;
    ko_shape_mode modes[KO_MAX_MODES];
    int nobj;
    ko_objective obj[KO_MAX_OBJ];
    /* constraints */
    double contact_margin;       /* spline-parameter distance kept from
                                    each end of a contact surface */
    int alpha_limits;            /* 1 if the patellar angle is limited */
    double alpha_min, alpha_max; /* deg */
    int alpha_column;
    int curvature_check; /* 1: shape modes may not add curvature
                            sign changes */
    int overlap_check;   /* 1: the surfaces may not pass into each other
                            by more than overlap_tol (cm) anywhere */
    double overlap_tol;
    int allow_jumps;     /* 1: a fold of the equilibrium branch is
                            jumped across (design.constraints.branch_jump:
                            allowed); 0: it makes the design infeasible */
    int ncons;           /* constraint margins reported */
    char cons_names[KO_MAX_CONS][48];
    /* hypervolume reference point in the objectives' own sense (the
     * worst values that still count); has_ref 0 = derived from nominal */
        int has_ref;
    double ref[KO_MAX_OBJ];
    /* design.optimizer: the search's defaults (the command line's
     * --algorithm and --opt override them); "" / 0 = none */
    char opt_algorithm[32];
    int nopts;
    char opt_kv[KO_MAX_DOPTS][128];    /* "KEY=VALUE" */
    char opt_where[KO_MAX_DOPTS][256]; /* "FILE:LINE: design.optimizer..." */
    /* filled by ko_design_prepare */
    int prepared;
    double x0_warm[KO_MAX_X];          /* the nominal design's first frame */
    int nominal_changes[KO_MAX_MODES]; /* curvature sign changes of each
                                          mode's nominal surface */
} ko_design_def;

/* One evaluated design. */
typedef struct ko_design_eval {
    double obj[KO_MAX_OBJ];   /* objectives, in their own sense */
    double cons[KO_MAX_CONS]; /* constraint margins: >= 0 holds */
    int feasible;             /* 1 or 0 */
    int reason;               /* ko_dreason */
    char detail[256];         /* human explanation when infeasible */
    size_t nconverged;        /* frames converged */
    size_t nfailed;           /* frames tried that failed (the frames
                                 after a sweep's stop were not reached:
                                 nframes - nconverged - nfailed) */
    int assembly;             /* ko_assembly: how frame 0 was found */
} ko_design_eval;

/*
 * Completes a design problem: evaluates the nominal design once (its first
 * frame becomes every candidate's warm start) and counts the nominal
 * surfaces' curvature sign changes.  Must be called once, before any
 * evaluation, from one thread.  nominal (may be NULL) receives the
 * nominal design's evaluation.  Returns KO_OK, or KO_ERR_INPUT with a
 * message when the nominal design itself cannot be solved at its first
 * frame.
 */
int ko_design_prepare(ko_problem *p, ko_design_eval *nominal, char *err,
                      size_t errlen);

/* The nominal design vector (nvars values). */
void ko_design_nominal(const ko_problem *p, double *v);

/* The model of design v (its parameters as an evaluation sets them) in
 * *out, and its quadriceps force in *fq: for tools and tests that solve
 * a design's frames themselves.  Returns KO_OK, or an error with a
 * message in err; free the model with ko_model_destroy. */
int ko_design_model(const ko_problem *p, const double *v, ko_model **out,
                    double *fq, char *err, size_t errlen);

/* A per-thread workspace for evaluations (params buffer and frames). */
typedef struct ko_design_ws ko_design_ws;
int ko_design_ws_create(const ko_problem *p, ko_design_ws **out);
void ko_design_ws_destroy(ko_design_ws *ws);
/* The frames of the last design evaluated with ws (p->nframes). */
const ko_frame *ko_design_ws_frames(const ko_design_ws *ws);

/*
 * Evaluates design v (nvars values; they need not lie within the bounds:
 * evaluate --set may go outside them) into *out.  Deterministic: the same
 * v gives the same bits on any thread.  Returns KO_OK (infeasible designs
 * included) or KO_ERR_NOMEM / a fatal model status.
 */
int ko_design_evaluate(const ko_problem *p, const double *v, ko_design_ws *ws,
                       ko_design_eval *out);

/*
 * Smooth values of an evaluated design, for gradient-based optimizers.
 *
 * An aggregate such as max_k Fr(theta_k) has kinks where the worst frame
 * moves; the per-frame values behind it do not.  The smooth vector holds,
 * in this order (all in MINIMISATION space, so "smaller is better" and
 * "g <= 0 holds"):
 *   - for each objective i, obj_n[i] values starting at obj_off[i]: one per
 *     frame when the objective is a worst case over the frames (a `max`
 *     that is minimised, a `min` that is maximised: the objective is then
 *     the largest of those values), else the single aggregate;
 *   - cons_n constraint values g <= 0 starting at cons_off: the failed-
 *     frame row (-1 when every frame converges and the surfaces do not
 *     overlap, 1 when they overlap, else 1 + failed frames / frames: a
 *     violation no margin can outweigh),
 *     then per frame and per contact unknown the two margins to its surface
 *     ends (lb + margin - x, x - ub + margin, spline parameter), then per
 *     frame the two patellar-angle margins (alpha_min - alpha,
 *     alpha - alpha_max, deg), then the curvature sign changes gained
 *     less a half (changes - nominal changes - 0.5: an integer that holds
 *     at <= 0, kept off 0 so that no row without a gradient sits exactly
 *     on its bound).
 * Frames that did not converge repeat the values of the last converged
 * frame (finite, so an optimizer can step back; the failed-frame share
 * says the design is infeasible); with no converged frame at all every
 * per-frame value is 0 and the failed-frame row is 2.
 */
typedef struct ko_smooth_layout {
    int n;                   /* values in all */
    int obj_off[KO_MAX_OBJ]; /* first value of objective i */
    int obj_n[KO_MAX_OBJ];   /* its values: 1 or nframes */
    int cons_off, cons_n;    /* the constraint values */
} ko_smooth_layout;

/* Fills *lay for problem p (prepared or not).  Returns lay->n. */
int ko_design_smooth_layout(const ko_problem *p, ko_smooth_layout *lay);

/*
 * Writes the smooth vector (lay->n values, see above) of the design last
 * evaluated with ws, whose evaluation is e.  Every value is finite.
 */
void ko_design_smooth_values(const ko_problem *p, const ko_design_ws *ws,
                             const ko_design_eval *e, double *val);

/*
 * Derivatives of the smooth vector with respect to the design variables,
 * for the design last evaluated with ws: v its design, e its evaluation
 * and val its smooth vector (ko_design_smooth_values).  dval (nvars x
 * lay->n, row j = d val / d v_j) is written.  Every converged frame obeys
 * R(x_k, p) = 0, so dx_k/dp = -J_x^-1 dR/dp (implicit function theorem)
 * with the model's analytic J_x; dR/dp and the outputs' dependence on p
 * come from the model's closed-form residual and outputs for the design
 * with v_j moved by 1e-7 (1 + |v_j|) (the shape modes through the spline
 * construction), about 1e-7 relative.  Rows that are piecewise constant
 * (failed frames, curvature sign changes) get 0.
 * Returns KO_OK; 1 with dval all 0 when there is no derivative (a failed
 * design, a singular Jacobian at a solution: a fold); KO_ERR_NOMEM.
 */
int ko_design_gradient(const ko_problem *p, ko_design_ws *ws,
                       const double *v, const ko_design_eval *e,
                       const double *val, double *dval);

/* Objective i as a value to minimise (negated when maximised). */
double ko_design_min_value(const ko_design_def *d, int i, double v);

/* The hypervolume reference point in minimisation space. */
void ko_design_ref_min(const ko_problem *p, const ko_design_eval *nominal,
                       double *ref);

#ifdef __cplusplus
}
#endif
#endif /* KNEEOPT_DESIGN_H */
