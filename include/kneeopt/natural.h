/*
 * kneeopt/natural.h - the natural knee model (thesis sec. 3.1, after
 * Yamaguchi & Zajac 1989; appendix YZ_resid).
 *
 * Unknowns, in the appendix order: x = [Fr, Fpl, h, tx, ty, phi1, phi2,
 * alpha, beta]: PF contact force (N), patellar-ligament force (N), distance
 * along the patella from its inferior posterior corner to the PF contact
 * point (cm), the femoral frame origin in the tibial frame (cm), the
 * parameters of the TF contact on ellipse 1 and of the PF contact on
 * ellipse 2 (deg), the patellar axis angle and the patellar-ligament angle,
 * both from the tibial axis (deg).
 *
 * Frames: the tibial (global) frame is fixed, origin at the tibial
 * tuberosity, x posterior, y proximal.  In this model the FEMUR moves:
 * femoral -> tibial is the appendix's Ttf, rotation R(theta) =
 * [cos, sin; -sin, cos] and translation (tx, ty).  Ellipse 1 (femoral
 * condyle, semi-axes A1 along x, B1 along y) is centred on the femoral
 * origin, ellipse 2 (anterior groove, A2, B2) on C = (Cx, Cy) in the femoral
 * frame.  The tibial plateau is a straight line sloped down posteriorly by
 * phi from its anterior corner D (sin phi, cos phi); the TF contact point
 * sits at the fraction P(theta) of its length Ltp from the posterior end
 * (100 % = anterior border), P from the tibiofemoral contact table.  The
 * patellar ligament runs from the tubercle (-Ltub, 0) to the patella's
 * inferior anterior corner A = (-Ltub + Lpl sin beta, Lpl cos beta); the
 * patella is a rectangle of thickness t and length Lp; the quadriceps pulls
 * along the femoral axis (theta_q = theta).
 *
 * Residual: the appendix's nine equations in its order, unweighted: forces
 * x, y; moment about the PF contact point; TF contact x, y, tangency; PF
 * contact x, y, tangency.  Where the text (eqs. 3-20) and the code differ,
 * the code is followed (docs/thesis-notes.md).
 *
 * Moment arms (outputs):
 *   ma_act        perpendicular distance from the TF contact point to the
 *                 patellar-ligament line through its two true ends, the
 *                 tubercle (-Ltub, 0) and A: the ligament's moment arm.
 *   ma_eff        Fpl * ma_act / Fq (thesis eq. 22).
 *   ma_act_thesis the thesis driver's MA_act1: the distance from the TF
 *                 contact point to the line through the tibial ORIGIN and
 *                 A (its BA vector starts at the origin, not at the
 *                 tubercle).
 *   ma_eff_thesis Fpl * ma_act_thesis / Fq: what thesis fig. 11 and sec.
 *                 4.1 report.
 * The two definitions agree only when Ltub = 0; with an Osgood-Schlatter
 * tubercle (Ltub > 0) the thesis's line is not the ligament.
 *
 * Tibiofemoral contact table: P(theta) in percent, interpolated by a
 * not-a-knot cubic spline (MATLAB spline(), as the driver's
 * pct_tib_plat_vect) and never extrapolated: a flexion angle outside the
 * table's range, or where the spline leaves 0..100 %, is undefined for the
 * model.  The thesis's digitised table (Yamaguchi & Zajac 1989 fig. 2,
 * after Nisell 1986) is not available; the shipped default
 * problems/data/tf_contact_default.csv (also built in, see
 * ko_natural_params_thesis) is a constructed STAND-IN, a smooth monotone
 * posterior roll-back typical of the natural knee, not Nisell's data.
 */
#ifndef KNEEOPT_NATURAL_H
#define KNEEOPT_NATURAL_H

#include "kneeopt/model.h"

#ifdef __cplusplus
extern "C" {
#endif

enum { KO_NATURAL_NX = 9 };
enum {
    KO_NX_FR,
    KO_NX_FPL,
    KO_NX_H,
    KO_NX_TX,
    KO_NX_TY,
    KO_NX_PHI1,
    KO_NX_PHI2,
    KO_NX_ALPHA,
    KO_NX_BETA
};

/* Per-frame outputs of the natural model, in CSV order. */
enum {
    KO_NO_MA_ACT,
    KO_NO_MA_EFF,
    KO_NO_MA_EFF_THESIS, /* lead columns */
    KO_NO_FQ,
    KO_NO_MA_ACT_THESIS,
    KO_NO_FR_FQ,
    KO_NO_TF_PERCENT,
    KO_NO_TF_X,
    KO_NO_TF_Y,
    KO_NO_PF_X,
    KO_NO_PF_Y,
    KO_NATURAL_NOUT
};

typedef struct ko_natural_params {
    double tib_slope;        /* phi: posterior slope of the plateau (deg) */
    double tib_attach;       /* D: tuberosity to the plateau's anterior
                                corner (cm) */
    double plateau_length;   /* Ltp: tibial plateau length (cm) */
    double tubercle_length;  /* Ltub: tibial tubercle length (cm) */
    double lig_length;       /* Lpl: patellar-ligament length (cm) */
    double pat_thickness;    /* t: patellar thickness (cm) */
    double pat_length;       /* Lp: patellar length (cm) */
    double condyle_a;        /* A1: ellipse 1 semi-axis along x (cm) */
    double condyle_b;        /* B1: ellipse 1 semi-axis along y (cm) */
    double groove_a;         /* A2: ellipse 2 semi-axis along x (cm) */
    double groove_b;         /* B2: ellipse 2 semi-axis along y (cm) */
    double groove_centre[2]; /* C: ellipse 2 centre, femoral frame (cm) */
    size_t n_contact;        /* rows of the contact table */
    double contact[2 * KO_MAX_TABLE_ROWS]; /* (theta (deg), P (%)) rows,
                                              theta strictly increasing */
    char contact_path[KO_PATH_MAX];        /* where the table came from */
} ko_natural_params;

/* The natural model's class (static, read-only). */
const ko_model_class *ko_natural_class(void);

/* Fills p with the nominal knee of thesis Table 1 (Ltub = 0, Lpl = 6.52)
 * and the built-in copy of the stand-in contact table
 * problems/data/tf_contact_default.csv. */
void ko_natural_params_thesis(ko_natural_params *p);

/*
 * What to draw of one solved frame of a natural-knee model, in the tibial
 * frame (cm), as ko_hinged_pose: the femur as a rigid body (a point q of
 * the femoral frame is drawn at R(femur_angle) q + femur_origin), the
 * patella (a point q of its own frame, origin at the ligament's corner A,
 * x along the thickness, y along the length, at R(alpha) q + A), the
 * quadriceps line (a point 10 cm up the femoral axis -> the patella's
 * superior anterior corner), the ligament (A -> the tubercle), the PF
 * contact point on the patella and on the groove, the TF contact point,
 * the tibial plateau (anterior corner, posterior end) and the three
 * forces on the patella (N).  They sum to the residual's force rows.
 */
typedef struct ko_natural_pose {
    double femur_angle;        /* theta (deg) */
    double femur_origin[2];    /* (tx, ty) */
    double patella_angle;      /* alpha (deg) */
    double patella_origin[2];  /* A */
    double quad[2][2];         /* a point on the line, insertion */
    double lig[2][2];          /* A, tubercle */
    double contact[2];         /* PF contact, patella */
    double contact_femur[2];   /* PF contact, groove ellipse */
    double tf_contact[2];      /* TF contact, ellipse 1 */
    double plateau[2][2];      /* anterior corner, posterior end */
    double Fq[2], Fpl[2], Fr[2]; /* forces on the patella (N) */
} ko_natural_pose;

/* The pose of state x (KO_NATURAL_NX unknowns) at flexion theta, load
 * fq; KO_OK, or KO_ERR_ARG (not a natural model, x not finite). */
int ko_natural_pose_of(const ko_model *m, double theta, double fq,
                       const double *x, ko_natural_pose *pose);

/* n >= 2 points of an outline in its body's frame: which 0 the condyle
 * (ellipse 1), 1 the groove (ellipse 2), both femoral frame, whole
 * ellipses; 2 the patella's rectangle (its own frame, closed).  xy: 2 n
 * values.  Returns KO_OK or KO_ERR_ARG. */
int ko_natural_outline(const ko_model *m, int which, size_t n, double *xy);

#ifdef __cplusplus
}
#endif
#endif /* KNEEOPT_NATURAL_H */
