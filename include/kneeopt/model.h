/*
 * kneeopt/model.h - the planar knee model interface.
 *
 * Every model (the hinged TKR of thesis sec. 3.2, the natural knee of
 * sec. 3.1) is a square nonlinear system F(x; theta, Fq) = 0 of nx unknowns,
 * described by a ko_model_class: names and units of the unknowns and of the
 * per-frame outputs, the parameter table that problem files, --set and the
 * design optimizer may change, the residual with its analytic Jacobian, and
 * the checks that make a solved frame physically meaningful.  Sweeps,
 * studies, CSV output, the optimizer and the benchmarks are written once
 * against this interface.
 *
 * Parameters are a plain struct per model (no pointers inside, so it can be
 * copied with memcpy and varied per design candidate); ko_model_create()
 * validates it and builds the derived geometry (splines).  A created model
 * is immutable and may be shared by threads.  What a model may remember
 * between calls (the cos and sin of its last patellar angles, a
 * contact-table segment) is in a caller's ko_model_scratch, never in the
 * model or in static state: no value depends on it.
 */
#ifndef KNEEOPT_MODEL_H
#define KNEEOPT_MODEL_H

#include <stddef.h>
#include <stdint.h>

#ifdef __cplusplus
extern "C" {
#endif

#define KO_MAX_X 16   /* most unknowns a model may have */
#define KO_MAX_OUT 16 /* most per-frame outputs a model may have */
#define KO_MAX_SPLINE_POINTS 128
#define KO_MAX_TABLE_ROWS 256 /* most rows of a KO_PARAM_TABLE */
#define KO_PATH_MAX 512       /* longest file name kept in params */
#define KO_MAX_CTX 16         /* per-frame constants a model may keep */

/* The cosine and sine of one angle a in degrees, cos(a * pi/180) and
 * sin(a * pi/180), remembered for the next call with the same a (the key
 * is a's bit pattern: -0.0 and +0.0 have different sines), so a recalled
 * value is the very one the libm call gives.  Part of ko_model_scratch;
 * only the models read it. */
typedef struct ko_cossin_memo {
    uint64_t bits; /* a's bit pattern */
    int valid;
    double c, s;
} ko_cossin_memo;

/* A cache a model may use between calls for one sweep; no result depends
 * on it.  The hinged and natural models keep the cos and sin of their
 * patellar angles of the last residual there, for the outputs at the
 * solved state (the sweep's last residual is at that state), and the
 * natural model the contact table's segment of the last frame (a hint:
 * the same value for any).  Zero it before first use (= {0} or memset);
 * then it may be used for any models in any order, but by one thread at a
 * time (one per thread or per sweep). */
typedef struct ko_model_scratch {
    ko_cossin_memo angle[2]; /* the model's patellar angles */
    size_t segment;          /* contact-table segment of the last frame */
} ko_model_scratch;

/* The inputs of one frame and the model's constants for it (anything
 * that depends on theta and fq only: trigonometry of the flexion angle,
 * points of the femur in the tibial frame, a contact-table lookup), so
 * that the residual, evaluated several times a frame, does not redo them. */
typedef struct ko_frame_ctx {
    double theta;         /* knee flexion (deg) */
    double fq;            /* quadriceps force (N) */
    double c[KO_MAX_CTX]; /* model-private constants */
    /* The caller's cache (see ko_model_scratch), or NULL: without one the
     * model computes everything afresh.  A const context still lets the
     * model write through it. */
    ko_model_scratch *scratch;
} ko_frame_ctx;

/*
 * Why a frame is not (or is) a valid solution.  One X-macro list gives the
 * enum and the stable tokens written in the `reason` CSV column.
 * X(name, token, message)
 */
#define KO_REASON_LIST(X)                                                      \
    X(KO_REASON_OK, "ok", "converged")                                         \
    X(KO_REASON_MAX_ITER, "max_iterations",                                    \
      "iteration limit reached before the residual tolerance")                 \
    X(KO_REASON_STALLED, "stalled",                                            \
      "no step reduces the residual any more (no solution nearby)")            \
    X(KO_REASON_SINGULAR, "singular_jacobian",                                 \
      "the Jacobian is singular and no damped step helps")                     \
    X(KO_REASON_NONFINITE, "nonfinite",                                        \
      "the residual or the state became NaN or infinite")                      \
    X(KO_REASON_GEOMETRY, "geometry_undefined",                                \
      "the model geometry is undefined at this state")                         \
    X(KO_REASON_PATELLA_OFF, "patella_off_surface",                            \
      "the contact point ran off the end of the patellar surface")             \
    X(KO_REASON_FEMUR_OFF, "femur_off_surface",                                \
      "the contact point ran off the end of the femoral surface")              \
    X(KO_REASON_NEG_CONTACT, "negative_contact_force",                         \
      "the solution needs a pulling contact force (surfaces would separate)")  \
    X(KO_REASON_NEG_LIGAMENT, "negative_ligament_force",                       \
      "the solution needs a compressed patellar ligament")                     \
    X(KO_REASON_NOT_REACHED, "not_reached",                                    \
      "the sweep could not continue to this frame")                            \
    X(KO_REASON_FOLD, "fold",                                                  \
      "the equilibrium branch the sweep followed folds back (a limit "         \
      "point) before this frame: no equilibrium continues it, "                \
      "the patella would jump to another branch (fold_theta: where)")          \
    X(KO_REASON_BRANCH_JUMP, "branch_jump",                                    \
      "converged, on another equilibrium branch than the frame before: the "  \
      "branch before folded at fold_theta and the patella jumped here")      \
    X(KO_REASON_NO_LEVER, "no_extension_moment",                               \
      "converged, but under load.mode rig no quadriceps force balances the "  \
      "rig: the effective moment arm ma_eff is not > 0")

#define KO_REASON_ENUM_(name, tok, msg) name,
typedef enum ko_reason {
    KO_REASON_LIST(KO_REASON_ENUM_) KO_REASON_COUNT
} ko_reason;
#undef KO_REASON_ENUM_

/* Stable lower-case token of a reason ("ok", "patella_off_surface", ...). */
const char *ko_reason_token(int reason);
/* One-sentence explanation of a reason. */
const char *ko_reason_message(int reason);

/* Kinds of entries in a model's parameter table. */
typedef enum ko_param_kind {
    KO_PARAM_REAL,   /* one double at `offset` */
    KO_PARAM_POINTS, /* double[2*KO_MAX_SPLINE_POINTS] at `offset`, count
                        (size_t) at `count_offset`: a list of [x, y] */
    KO_PARAM_TABLE   /* a two-column CSV file named by the key (a path
                        relative to the problem file): rows (a, b) as
                        double[2*KO_MAX_TABLE_ROWS] at `offset`, count at
                        `count_offset`, the resolved file name as
                        char[KO_PATH_MAX] at `path_offset`; a strictly
                        increasing, b within [min, max] */
} ko_param_kind;

/* One entry of a model's parameter table: a key path of the problem file
 * and where its value lives in the model's parameter struct. */
typedef struct ko_param_desc {
    const char *path; /* key path, e.g. "hinge.x" */
    ko_param_kind kind;
    size_t offset;       /* offsetof() the value in the params struct */
    size_t count_offset; /* KO_PARAM_POINTS: offsetof() the size_t count */
    double min, max;     /* valid closed range (REAL); -HUGE_VAL/HUGE_VAL */
    int min_exclusive;   /* 1: value must be > min (e.g. a length) */
    size_t min_count;    /* POINTS, TABLE: fewest points / rows */
    const char *unit;    /* "cm", "N", "deg", "" */
    const char *doc;     /* one line for `kneeopt help problem` */
    size_t path_offset;  /* KO_PARAM_TABLE: offsetof() the file name */
    const char *columns; /* KO_PARAM_TABLE: the two column names, e.g.
                            "theta_deg,percent" (a header line with
                            these names is allowed in the file) */
    int normal_side;     /* KO_PARAM_POINTS: +1 if the left normal
                            (-y', x') of the curve points towards the
                            opposing surface, -1 if the right one does;
                            0 if shape modes may not move it */
} ko_param_desc;

typedef struct ko_model_class ko_model_class;

struct ko_model_class {
    const char *name;           /* problem-file `model:` value, e.g. "hinged" */
    const char *title;          /* human name */
    int nx;                     /* unknowns = residuals, <= KO_MAX_X */
    const char *const *x_names; /* CSV names of the unknowns */
    const char *const *x_units;
    int nout;      /* outputs per frame, <= KO_MAX_OUT */
    int nout_lead; /* the first nout_lead outputs are written before the
                      solver columns, the rest after them */
    const char *const *out_names;
    const char *const *out_units;

    size_t params_size;          /* sizeof the params struct */
    const ko_param_desc *params; /* parameter table */
    size_t nparams;
    /* Fills a params struct with the model's nominal (thesis) values. */
    void (*params_default)(void *params);
    /* Validates params beyond the table's ranges and builds the instance.
     * Writes a message naming the key into err on failure. */
    int (*create)(const void *params, void **self, char *err, size_t errlen);
    void (*destroy)(void *self);

    /* Default residual weights and initial guess for the first frame. */
    void (*defaults)(const void *self, double *weights, double *x0);
    /* Box bounds on the unknowns (+-HUGE_VAL where unbounded); the residual
     * is defined everywhere inside the box.  bound_reason[i] is the reason
     * reported when a solution is pinned at a bound of unknown i. */
    void (*bounds)(const void *self, double *lb, double *ub);
    const int *bound_reason;
    /* The load (N) at which every frame is solved, for a model whose
     * residual is linear in its forces (the unknowns and outputs in N)
     * and fq together, its other rows free of forces: the sweep solves at
     * fq_ref and scales the forces by fq / fq_ref, so that the tolerance
     * means the same at any load and every geometric output (moment arms,
     * positions, angles) is the same for any fq > 0.  The default weights
     * and initial guess are meant for this load.  0: solved at fq. */
    double fq_ref;

    /* Fills ctx->c for the frame (ctx->theta and ctx->fq are set); NULL
     * if the model keeps no per-frame constants.  Returns 0, or > 0 if the
     * model is undefined at this flexion angle. */
    int (*frame)(const void *self, ko_frame_ctx *ctx);
    /* Unweighted residual f (nx) at state x for the frame ctx; if J is not
     * NULL also the Jacobian, row-major, J[i*nx + j] = df_i/dx_j.  Returns
     * 0, > 0 if the geometry is undefined at x (recoverable: shorten the
     * step), < 0 if fatal.  Must not allocate. */
    int (*residual)(const void *self, const ko_frame_ctx *ctx, const double *x,
                    double *f, double *J);
    /* Physical validity of a converged state: KO_REASON_OK or the reason. */
    int (*check)(const void *self, const ko_frame_ctx *ctx, const double *x);
    /* Per-frame outputs (nout values) of a solved state. */
    int (*outputs)(const void *self, const ko_frame_ctx *ctx, const double *x,
                   double *out);
    /* How deep (cm, >= 0) one surface passes into the other anywhere in
     * a solved state; NULL if the model has no such check. */
    double (*penetration)(const void *self, const ko_frame_ctx *ctx,
                          const double *x);
};

/* A model instance: its class and its built geometry. */
typedef struct ko_model {
    const ko_model_class *cls;
    void *self;
} ko_model;

/* The registered model classes, NULL-terminated (static, read-only). */
const ko_model_class *const *ko_model_classes(void);
/* Finds a class by name; NULL if unknown. */
const ko_model_class *ko_model_class_find(const char *name);

/*
 * Creates a model instance from a params struct (copied as needed).
 * Checks every REAL entry of the table against its range first.
 * Returns KO_OK, KO_ERR_INPUT / KO_ERR_RANGE / KO_ERR_NONFINITE with a
 * message naming the key in err, or KO_ERR_NOMEM.
 */
int ko_model_create(const ko_model_class *cls, const void *params,
                    ko_model **out, char *err, size_t errlen);
/* Frees a model; NULL is a no-op. */
void ko_model_destroy(ko_model *m);

/* Prepares the frame context for flexion theta (deg) and force fq (N),
 * without a scratch (ctx->scratch = NULL).  Returns 0, or > 0 if the model
 * is undefined at theta. */
int ko_model_frame(const ko_model *m, double theta, double fq,
                   ko_frame_ctx *ctx);
/* As ko_model_frame, the context using the caller's scratch (zeroed
 * before its first use; NULL is none): the same values, fewer operations
 * along a sweep. */
int ko_model_frame_scratch(const ko_model *m, double theta, double fq,
                           ko_model_scratch *scratch, ko_frame_ctx *ctx);

/* Convenience for tests and tools: the residual (and Jacobian, if J is not
 * NULL) at x for one frame, with the context built on the fly. */
int ko_model_residual(const ko_model *m, double theta, double fq,
                      const double *x, double *f, double *J);

/* Is a quantity in this unit a force ("N"), one that scales with the load
 * (see ko_model_class.fq_ref)?  NULL is not. */
int ko_unit_is_force(const char *unit);

/* Is r the reason a model reports for a contact parameter pinned at the
 * end of its surface (KO_REASON_PATELLA_OFF, ...)? */
int ko_model_is_bound_reason(const ko_model_class *cls, int r);

/* Looks up a parameter by key path; NULL if the class has none such. */
const ko_param_desc *ko_param_find(const ko_model_class *cls, const char *path);
/* Address of a REAL parameter's double (or the first double of a POINTS
 * array) inside params. */
double *ko_param_real(const ko_param_desc *d, void *params);
/* Address of a POINTS parameter's count inside params. */
size_t *ko_param_count(const ko_param_desc *d, void *params);
/* Address of the double that a scalar key path names inside params: a REAL
 * entry ("hinge.x") or one coordinate of a point ("femur.points[3][1]").
 * NULL when the class has no such scalar (or the index is out of range). */
double *ko_param_address(const ko_model_class *cls, void *params,
                         const char *path);

#ifdef __cplusplus
}
#endif
#endif /* KNEEOPT_MODEL_H */
