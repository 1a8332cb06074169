/*
 * kneeopt/hinged.h - the hinged total knee replacement model (thesis
 * sec. 3.2, appendix HingeResid_LSQ).
 *
 * Unknowns, in the appendix order: x = [Fr, Fpl, tp, tf, tx, ty, alpha]:
 * PF contact force (N), patellar-ligament force (N), patellar and femoral
 * spline parameters at the contact point, the patellar frame origin in the
 * tibial frame (cm) and the patellar frame angle (deg).
 *
 * Frames: the tibial (global) frame has its origin at the patellar-ligament
 * insertion.  Femoral -> tibial: rotation R(theta), translation = hinge.
 * Patellar -> tibial: rotation R(alpha), translation (tx, ty).  The rotation
 * is the appendix's R(a) = [cos a, sin a; -sin a, cos a].
 */
#ifndef KNEEOPT_HINGED_H
#define KNEEOPT_HINGED_H

#include "kneeopt/model.h"

#ifdef __cplusplus
extern "C" {
#endif

enum { KO_HINGED_NX = 7 };
enum {
    KO_HX_FR,
    KO_HX_FPL,
    KO_HX_TP,
    KO_HX_TF,
    KO_HX_TX,
    KO_HX_TY,
    KO_HX_ALPHA
};

/* Per-frame outputs of the hinged model, in CSV order. */
enum {
    KO_HO_MA_PL,
    KO_HO_MA_EFF,
    KO_HO_MA_EFF_THESIS, /* lead columns */
    KO_HO_FQ,
    KO_HO_MA_ACT_THESIS,
    KO_HO_FR_FQ,
    KO_HO_CP_X,
    KO_HO_CP_Y,
    KO_HINGED_NOUT
};

typedef struct ko_hinged_params {
    double hinge[2];          /* hinge centre, tibial frame (cm) */
    double quad_origin[2];    /* quadriceps origin, femoral frame (cm) */
    double quad_insertion[2]; /* quadriceps insertion, patellar frame (cm) */
    double lig_origin[2];     /* patellar-ligament origin on the patella,
                                 patellar frame (cm) */
    double lig_insertion[2];  /* patellar-ligament insertion on the tibia,
                                 tibial frame (cm) */
    double lig_length;        /* patellar-ligament length (cm) */
    size_t n_patella;         /* patellar spline points */
    double patella[2 * KO_MAX_SPLINE_POINTS]; /* patellar frame (cm) */
    size_t n_femur;                           /* femoral spline points */
    double femur[2 * KO_MAX_SPLINE_POINTS];   /* femoral frame (cm) */
} ko_hinged_params;

/* The hinged model's class (static, read-only). */
const ko_model_class *ko_hinged_class(void);

/* Fills p with the sensitivity-study ("10/15 tests") geometry of the thesis
 * appendix: the nominal of thesis sec. 4.2. */
void ko_hinged_params_thesis(ko_hinged_params *p);

/* Fills p with the simulator study's "Nominal" geometry (thesis sec. 3.3). */
void ko_hinged_params_simulator(ko_hinged_params *p);

/*
 * What to draw of one solved frame of a hinged model, in the tibial
 * (global) frame, cm: the femoral and patellar surfaces as rigid bodies
 * (their poses: a point q of the body's own frame is drawn at
 * R(angle) q + origin, the rotation of the header above), the hinge, the
 * quadriceps line (origin on the femur -> insertion on the patella), the
 * patellar ligament (origin on the patella -> insertion on the tibia),
 * the contact point and the three forces on the patella (N, as vectors:
 * Fq along the quadriceps, Fpl along the ligament, Fr along the patella's
 * inward normal at the contact point).  The forces sum to the residual's
 * force rows (zero at equilibrium).
 */
typedef struct ko_hinged_pose {
    double femur_angle;      /* theta (deg) */
    double femur_origin[2];  /* the hinge */
    double patella_angle;    /* alpha (deg) */
    double patella_origin[2];/* (tx, ty) */
    double quad[2][2];       /* quadriceps origin, insertion */
    double lig[2][2];        /* ligament origin (patella), insertion */
    double contact[2];       /* femoral contact point */
    double contact_patella[2]; /* patellar contact point (equals contact
                                  at a solution) */
    double Fq[2], Fpl[2], Fr[2]; /* force vectors on the patella (N) */
} ko_hinged_pose;

/* The pose of frame state x (KO_HINGED_NX unknowns) at flexion theta and
 * quadriceps force fq.  m must be a hinged model.  Returns KO_OK, or
 * KO_ERR_ARG when m is not hinged or a unknown is outside its range
 * (x not finite, tp or tf off their splines). */
int ko_hinged_pose_of(const ko_model *m, double theta, double fq,
                      const double *x, ko_hinged_pose *pose);

/* Samples the femoral (which 0) or patellar (1) surface in its own frame:
 * n >= 2 points evenly in the spline parameter, xy (2 n values).
 * Returns KO_OK or KO_ERR_ARG. */
int ko_hinged_surface(const ko_model *m, int which, size_t n, double *xy);

#ifdef __cplusplus
}
#endif
#endif /* KNEEOPT_HINGED_H */
