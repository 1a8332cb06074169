/*
 * natural.c - the natural knee model of thesis sec. 3.1 (Yamaguchi &
 * Zajac 1989).
 *
 * The residual is the appendix function YZ_resid, term by term and in its
 * order, without weights (the solver applies them).  The appendix code, not
 * the text, is the authority where they differ (docs/thesis-notes.md):
 * the text orders the PF equations before the TF ones,
 * flips signs, normalises eq. 13 with alpha where phi2 is meant, and its
 * eq. 16 has + where the code has - in the y of the TF contact point.  The
 * Jacobian is derived by hand below; tests compare it with central
 * differences.
 *
 * Notation (2-D vectors, tibial frame unless said otherwise; angles in
 * degrees, k = pi/180 so that d sin(a)/da = k cos(a)):
 *   R(a) p = (c p0 + s p1, -s p0 + c p1), c = cos a, s = sin a (the
 *     appendix's Ttf rotation)
 *   ko_cross(a, b) = a0 b1 - a1 b0 (z of the 3-D cross product)
 *   d unit(g) = (dg . q) / |g| q, q = perp(unit(g)) = (-u1, u0)
 */
#include "kneeopt/natural.h"
#include "kneeopt/spline1d.h"
#include "kneeopt/status.h"
#include "geom/vec2.h"
#include "model/registry.h"
#include "model/scratch.h"

#include <math.h>
#include <stddef.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#define DEG (3.14159265358979323846 / 180.0)

typedef struct natural {
    ko_natural_params p;
    ko_spline1d *contact; /* P(theta) in percent */
    double cs, ss;        /* cos, sin of the tibial slope */
} natural;

static const char *const x_names[KO_NATURAL_NX] = {
    "Fr", "Fpl", "h", "tx", "ty", "phi1", "phi2", "alpha", "beta"};
static const char *const x_units[KO_NATURAL_NX] = {
    "N", "N", "cm", "cm", "cm", "deg", "deg", "deg", "deg"};
static const char *const out_names[KO_NATURAL_NOUT] = {
    "ma_act",        "ma_eff",     "ma_eff_thesis", "Fq",
    "ma_act_thesis", "Fr_over_Fq", "tf_percent",    "tf_x",
    "tf_y",          "pf_x",       "pf_y"};
static const char *const out_units[KO_NATURAL_NOUT] = {
    "cm", "cm", "cm", "N", "cm", "", "%", "cm", "cm", "cm", "cm"};

/* A solution pinned at h = 0 or h = Lp has its PF contact at the end of
 * the patella (the patella would have to be longer); one pinned at a
 * bound of phi1 or phi2 has left the modelled part of an ellipse (see
 * bounds()). */
static const int bound_reason[KO_NATURAL_NX] = {
    KO_REASON_OK,        KO_REASON_OK, KO_REASON_PATELLA_OFF,
    KO_REASON_OK,        KO_REASON_OK, KO_REASON_FEMUR_OFF,
    KO_REASON_FEMUR_OFF, KO_REASON_OK, KO_REASON_OK};

/* Built-in copy of problems/data/tf_contact_default.csv (a test checks
 * that the two agree).  A constructed STAND-IN for the thesis's table
 * digitised from Yamaguchi & Zajac 1989 fig. 2 (after Nisell 1986), which
 * is not available: P(theta) = 30 + 42 exp(-theta / 55 deg) percent of the
 * plateau from its posterior end, rounded to 0.01 %, a smooth monotone
 * posterior roll-back of the contact point with flexion, fastest early in
 * flexion: 72 % at full extension to 38 % at 90 deg (1.9 cm on the
 * 5.57 cm plateau).  72 % at extension keeps the patella pressed on the
 * femur (Fr > 0) at 0 deg over the whole Osgood-Schlatter grid; the CSV's
 * comment says more.  Non-uniform rows, as digitised points would be. */
static const double default_contact[][2] = {
    {0, 72.00},  {5, 68.35},  {10, 65.02},  {15, 61.97},  {20, 59.20},
    {30, 54.34}, {40, 50.30}, {50, 46.92},  {60, 44.11},  {70, 41.76},
    {80, 39.81}, {90, 38.18}, {100, 36.82}, {110, 35.68}, {120, 34.74},
};

void ko_natural_params_thesis(ko_natural_params *p)
{
    memset(p, 0, sizeof *p);
    /* Thesis Table 1 and the appendix driver (they agree). */
    p->tib_slope = 8.0;
    p->tib_attach = 5.26;
    p->plateau_length = 5.57;
    p->tubercle_length = 0.0;
    p->lig_length = 6.52;
    p->pat_thickness = 1.63;
    p->pat_length = 3.94;
    p->condyle_a = 3.54;
    p->condyle_b = 2.18;
    p->groove_a = 2.86;
    p->groove_b = 1.90;
    p->groove_centre[0] = 0.25;
    p->groove_centre[1] = 0.79;
    p->n_contact = sizeof default_contact / sizeof default_contact[0];
    memcpy(p->contact, default_contact, sizeof default_contact);
    snprintf(p->contact_path, sizeof p->contact_path,
             "(built in: problems/data/tf_contact_default.csv)");
}

static void params_default(void *params)
{
    ko_natural_params_thesis(params);
}

#define OFF(f) offsetof(ko_natural_params, f)
#define OFF1(f) (offsetof(ko_natural_params, f) + sizeof(double))
/* A length: > 0 (lo_excl) or >= 0. */
#define LENGTH(p, off, excl, doc_)                                             \
    {                                                                          \
        .path = p, .kind = KO_PARAM_REAL, .offset = off, .min = 0.0,           \
        .max = HUGE_VAL, .min_exclusive = excl, .unit = "cm", .doc = doc_      \
    }
#define COORD(p, off, doc_)                                                    \
    {                                                                          \
        .path = p, .kind = KO_PARAM_REAL, .offset = off, .min = -HUGE_VAL,     \
        .max = HUGE_VAL, .unit = "cm", .doc = doc_                             \
    }
static const ko_param_desc param_table[] = {
    {.path = "tibia.slope",
     .kind = KO_PARAM_REAL,
     .offset = OFF(tib_slope),
     .min = -45.0,
     .max = 45.0,
     .unit = "deg",
     .doc = "phi: posterior-inferior slope of the tibial plateau (-45..45; "
            "Table 1: 8)"},
    LENGTH("tibia.attachment_distance", OFF(tib_attach), 1,
           "D: tibial tuberosity (the origin) to the anterior corner of the "
           "plateau (> 0; Table 1: 5.26)"),
    LENGTH("tibia.plateau_length", OFF(plateau_length), 1,
           "Ltp: length of the tibial plateau (> 0; Table 1: 5.57)"),
    LENGTH("tubercle.length", OFF(tubercle_length), 0,
           "Ltub: tibial tubercle length, moves the ligament's tibial end "
           "anteriorly to (-Ltub, 0) (>= 0; Table 1: 0; Osgood-Schlatter "
           "study 0..1).  With Ltub > 0 the outputs part: ma_eff takes the "
           "moment arm about the ligament's own line (through the "
           "tubercle), ma_eff_thesis about the thesis driver's line through "
           "the origin"),
    LENGTH("ligament.length", OFF(lig_length), 1,
           "Lpl: patellar-ligament length (> 0; Table 1: 6.52)"),
    LENGTH("patella.thickness", OFF(pat_thickness), 1,
           "t: patellar thickness (> 0; Table 1: 1.63)"),
    LENGTH("patella.length", OFF(pat_length), 1,
           "Lp: patellar length; the PF contact must lie on it, 0 <= h <= Lp "
           "(> 0; Table 1: 3.94)"),
    LENGTH("femur.condyle.a", OFF(condyle_a), 1,
           "A1: ellipse 1 (femoral condyle, centred on the femoral origin) "
           "semi-axis along x (> 0; Table 1: 3.54)"),
    LENGTH("femur.condyle.b", OFF(condyle_b), 1,
           "B1: ellipse 1 semi-axis along y (> 0; Table 1: 2.18)"),
    LENGTH("femur.groove.a", OFF(groove_a), 1,
           "A2: ellipse 2 (anterior femoral groove) semi-axis along x (> 0; "
           "Table 1: 2.86)"),
    LENGTH("femur.groove.b", OFF(groove_b), 1,
           "B2: ellipse 2 semi-axis along y (> 0; Table 1: 1.90)"),
    COORD("femur.groove.centre.x", OFF(groove_centre),
          "Cx: centre of ellipse 2, femoral frame (Table 1: 0.25)"),
    COORD("femur.groove.centre.y", OFF1(groove_centre),
          "Cy: centre of ellipse 2, femoral frame (Table 1: 0.79)"),
    {.path = "tibiofemoral_contact.table",
     .kind = KO_PARAM_TABLE,
     .offset = OFF(contact),
     .count_offset = OFF(n_contact),
     .path_offset = OFF(contact_path),
     .columns = "theta_deg,percent",
     .min = 0.0,
     .max = 100.0,
     .min_count = KO_SPLINE1D_MIN_POINTS,
     .unit = "deg, %",
     .doc = "P(theta): TF contact point along the plateau, percent of its "
            "length from the posterior end (100 = anterior border), by "
            "flexion angle; interpolated by a not-a-knot spline (MATLAB "
            "spline), never extrapolated: flexion outside the table's range "
            "is undefined.  data/tf_contact_default.csv is a constructed "
            "stand-in (smooth posterior roll-back), not the thesis's "
            "digitised Nisell data, which is not available"},
};
#undef OFF
#undef OFF1
#undef LENGTH
#undef COORD

static void destroy(void *self)
{
    natural *n = self;
    if (!n)
        return;
    ko_spline1d_destroy(n->contact);
    free(n);
}

static int create(const void *params, void **self, char *err, size_t errlen)
{
    const ko_natural_params *p = params;
    natural *n = NULL;
    int st;

    *self = NULL;
    n = calloc(1, sizeof *n);
    if (!n)
        return KO_ERR_NOMEM;
    n->p = *p;
    n->cs = cos(p->tib_slope * DEG);
    n->ss = sin(p->tib_slope * DEG);
    st = ko_spline1d_create(p->contact, p->n_contact, &n->contact);
    if (st != KO_OK) {
        snprintf(err, errlen,
                 "tibiofemoral_contact.table: cannot fit a "
                 "spline through %s (%s)",
                 p->contact_path, ko_status_str(st));
        goto fail;
    }
    *self = n;
    return KO_OK;
fail:
    destroy(n);
    return st;
}

static void defaults(const void *self, double *w, double *x0)
{
    (void)self;
    /* Each equation divided by a characteristic size of its terms, so that
     * the nine weighted residuals are comparable (in the spirit of the
     * driver's error check, which scales the force rows by 0.1/Fq and
     * leaves the geometry rows alone): forces by the nominal Fq = 250 N,
     * the moment by Fq Lp ~ 1000 N cm, contact positions by 1 cm, the
     * tangencies are already dimensionless (the sine of the angle between
     * the two tangents).  For a square system the weights do not change
     * the Newton step, only the convergence test max |w_i F_i| <= tol and
     * the Levenberg-Marquardt assembly. */
    static const double wt[KO_NATURAL_NX] = {
        1.0 / 250.0, 1.0 / 250.0, 1.0 / 1000.0, 1.0, 1.0, 1.0, 1.0, 1.0, 1.0};
    memcpy(w, wt, sizeof wt);
    /* docs/thesis-notes.md gives x0 = [100 250 2 0 0 270 0 0 0]
     * (the driver's line is illegible); from it the solver converges at
     * theta = 0 to the root with the patella behind the femur (phi2 =
     * -18 deg, Fr = -148 N), which bounds() now excludes.  phi2 = 180 deg,
     * the anterior end of the groove ellipse, starts on the anatomical
     * branch; the rest is the reference's guess. */
    static const double g[KO_NATURAL_NX] = {100.0, 250.0, 2.0, 0.0, 0.0,
                                            270.0, 180.0, 0.0, 0.0};
    memcpy(x0, g, sizeof g);
}

static void bounds(const void *self, double *lb, double *ub)
{
    const natural *n = self;
    /* Appendix ub = [500 500 Lp 10 15 400 300 90 90]; its lb is illegible.
     * The forces are not bounded (a negative force is reported by check(),
     * not hidden at a bound); h is bounded to the patella (a contact off
     * its end is the bound reason); tx, ty, alpha and beta get symmetric
     * boxes from the appendix's ub.  The ellipse parameters keep the
     * contacts on the surfaces that face each other: phi1 on the distal
     * half of the condyle, from 180 deg (anterior) past 270 (distal) to
     * the appendix's 400 (phi1 grows with flexion, about 255..355 over
     * 0..90 deg); phi2 on the groove's anterior half and round its distal
     * end, from 90 deg (proximal) past 180 (anterior) to the appendix's
     * 300.  The box matters: the system has a second root with the
     * patella BEHIND the femur (phi2 near -20 deg, beta near +35 deg, a
     * pulling Fr), and the appendix's x0 with phi2 = 0 runs into it. */
    static const double l[KO_NATURAL_NX] = {
        -HUGE_VAL, -HUGE_VAL, 0.0, -10.0, -15.0, 180.0, 90.0, -90.0, -90.0};
    static const double u[KO_NATURAL_NX] = {
        HUGE_VAL, HUGE_VAL, 0.0, 10.0, 15.0, 400.0, 300.0, 90.0, 90.0};
    memcpy(lb, l, sizeof l);
    memcpy(ub, u, sizeof u);
    ub[KO_NX_H] = n->p.pat_length;
}

/* Frame constants: c[0..1] = cos, sin theta; c[2] = P(theta) as a
 * fraction (the driver's pct_tib_plat); c[3..4] = the TF contact point on
 * the plateau, tibial frame. */
enum { C_COS, C_SIN, C_P, C_TX, C_TY };

static int frame(const void *self, ko_frame_ctx *ctx)
{
    const natural *n = self;
    const ko_natural_params *p = &n->p;
    double pct;
    /* A sweep's next frame is in the last frame's contact-table segment or
     * the next (ctx->scratch->segment; the value is the same for any). */
    const int rc =
        ctx->scratch
            ? ko_spline1d_eval_from(n->contact, ctx->theta,
                                    &ctx->scratch->segment, &pct, NULL)
            : ko_spline1d_eval(n->contact, ctx->theta, &pct, NULL);
    if (rc != KO_OK)
        return 1; /* outside the table: never extrapolated */
    if (!(pct >= 0.0 && pct <= 100.0))
        return 1; /* the spline overshoots off the plateau here */
    const double P = pct / 100.0;
    ctx->c[C_COS] = cos(ctx->theta * DEG);
    ctx->c[C_SIN] = sin(ctx->theta * DEG);
    ctx->c[C_P] = P;
    /* Appendix f(4), f(5) (text eq. 16 has + in y: a typo): the anterior
     * corner D (sin phi, cos phi), then (1 - P) Ltp down the slope. */
    const double back = (1.0 - P) * p->plateau_length;
    ctx->c[C_TX] = p->tib_attach * n->ss + back * n->cs;
    ctx->c[C_TY] = p->tib_attach * n->cs - back * n->ss;
    return 0;
}

static int residual(const void *self, const ko_frame_ctx *ctx, const double *x,
                    double *f, double *J)
{
    const natural *n = self;
    const ko_natural_params *p = &n->p;
    const double fq = ctx->fq;
    const double Fr = x[0], Fpl = x[1], h = x[2], tx = x[3], ty = x[4];
    const double ct = ctx->c[C_COS], st = ctx->c[C_SIN];
    const double c1 = cos(x[5] * DEG), s1 = sin(x[5] * DEG);
    const double c2 = cos(x[6] * DEG), s2 = sin(x[6] * DEG);
    double ca, sa, cb, sb; /* kept in the scratch for the outputs */
    ko_ctx_cossin(ctx, 0, x[7], &ca, &sa);
    ko_ctx_cossin(ctx, 1, x[8], &cb, &sb);
    const double t = p->pat_thickness, Lp = p->pat_length;
    const double Lpl = p->lig_length;
    /* theta_q = theta (Table 1; YZ_resid sets params.theta_q = theta):
     * cos(theta - alpha) etc. by the difference formulas. */
    const double cqa = ct * ca + st * sa, sqa = st * ca - ct * sa;
    const double cab = ca * cb + sa * sb, sab = sa * cb - ca * sb;

    /* Ellipse points relative to their centres and tangents (d/dphi
     * without the factor k), femoral frame, then turned by R(theta). */
    const double e1f[2] = {p->condyle_a * c1, p->condyle_b * s1};
    const double g1f[2] = {-p->condyle_a * s1, p->condyle_b * c1};
    const double e2f[2] = {p->groove_a * c2, p->groove_b * s2};
    const double g2f[2] = {-p->groove_a * s2, p->groove_b * c2};
    double e1[2], g1[2], e2[2], g2[2], C[2];
    ko_rot(ct, st, e1f, e1);
    ko_rot(ct, st, g1f, g1);
    ko_rot(ct, st, e2f, e2);
    ko_rot(ct, st, g2f, g2);
    ko_rot(ct, st, p->groove_centre, C);
    const double n1 = sqrt(g1[0] * g1[0] + g1[1] * g1[1]);
    const double n2 = sqrt(g2[0] * g2[0] + g2[1] * g2[1]);
    /* Semi-axes are > 0, so the tangents never vanish; kept as a guard. */
    if (!(n1 > 0.0) || !(n2 > 0.0))
        return 1;
    const double u1[2] = {g1[0] / n1, g1[1] / n1};
    const double u2[2] = {g2[0] / n2, g2[1] / n2};
    const double vt[2] = {n->cs, -n->ss}; /* along the plateau */
    const double vp[2] = {sa, ca};        /* along the patella */

    /* Patellar equilibrium, appendix f(1)..f(3) (text eqs. 3, 4, 7 with
     * the signs flipped): the quadriceps Fq (sin theta, cos theta), the
     * ligament -Fpl (sin beta, cos beta) and the contact force
     * -Fr (cos alpha, -sin alpha) on the patella; moments about the PF
     * contact point in the patellar (normal, axial) frame, arms [-t, -h]
     * to the ligament corner and [-t, Lp - h] to the quadriceps corner. */
    f[0] = -ca * Fr - sb * Fpl + st * fq;
    f[1] = sa * Fr - cb * Fpl + ct * fq;
    f[2] = t * Fpl * cab + h * Fpl * sab - t * fq * cqa - (Lp - h) * fq * sqa;
    /* TF contact, appendix f(4)..f(6): plateau point minus the ellipse 1
     * point Ttf [A1 cos phi1; B1 sin phi1], and the tangency
     * ko_cross(unit ellipse tangent, plateau direction). */
    f[3] = ctx->c[C_TX] - (e1[0] + tx);
    f[4] = ctx->c[C_TY] - (e1[1] + ty);
    f[5] = ko_cross(u1, vt);
    /* PF contact, appendix f(7)..f(9): the patella's contact point
     * A + t (cos alpha, -sin alpha) + h (sin alpha, cos alpha), A the
     * ligament's patellar end, minus the ellipse 2 point
     * Ttf [Cx + A2 cos phi2; Cy + B2 sin phi2], and the tangency
     * ko_cross(unit ellipse tangent, patellar axis). */
    f[6] =
        -p->tubercle_length + Lpl * sb + t * ca + h * sa - (C[0] + e2[0] + tx);
    f[7] = Lpl * cb - t * sa + h * ca - (C[1] + e2[1] + ty);
    f[8] = ko_cross(u2, vp);

    if (!J)
        return 0;

    enum { N = KO_NATURAL_NX };
    /* The 52 structural zeros, one store each (cheaper than a memset of
     * all 81); every other entry is written below. */
    J[0 * N + 2] = J[0 * N + 3] = J[0 * N + 4] = J[0 * N + 5] = 0.0;
    J[0 * N + 6] = 0.0;
    J[1 * N + 2] = J[1 * N + 3] = J[1 * N + 4] = J[1 * N + 5] = 0.0;
    J[1 * N + 6] = 0.0;
    J[2 * N + 0] = J[2 * N + 3] = J[2 * N + 4] = J[2 * N + 5] = 0.0;
    J[2 * N + 6] = 0.0;
    J[3 * N + 0] = J[3 * N + 1] = J[3 * N + 2] = J[3 * N + 4] = 0.0;
    J[3 * N + 6] = J[3 * N + 7] = J[3 * N + 8] = 0.0;
    J[4 * N + 0] = J[4 * N + 1] = J[4 * N + 2] = J[4 * N + 3] = 0.0;
    J[4 * N + 6] = J[4 * N + 7] = J[4 * N + 8] = 0.0;
    J[5 * N + 0] = J[5 * N + 1] = J[5 * N + 2] = J[5 * N + 3] = 0.0;
    J[5 * N + 4] = J[5 * N + 6] = J[5 * N + 7] = J[5 * N + 8] = 0.0;
    J[6 * N + 0] = J[6 * N + 1] = J[6 * N + 4] = J[6 * N + 5] = 0.0;
    J[7 * N + 0] = J[7 * N + 1] = J[7 * N + 3] = J[7 * N + 5] = 0.0;
    J[8 * N + 0] = J[8 * N + 1] = J[8 * N + 2] = J[8 * N + 3] = 0.0;
    J[8 * N + 4] = J[8 * N + 5] = J[8 * N + 8] = 0.0;
    const double k = DEG;

    /* Forces: d/dFr, d/dFpl, d/dalpha, d/dbeta. */
    J[0 * N + 0] = -ca;
    J[0 * N + 1] = -sb;
    J[0 * N + 7] = k * sa * Fr;
    J[0 * N + 8] = -k * cb * Fpl;
    J[1 * N + 0] = sa;
    J[1 * N + 1] = -cb;
    J[1 * N + 7] = k * ca * Fr;
    J[1 * N + 8] = k * sb * Fpl;
    /* Moment: d cos(a-b)/da = -sin(a-b), d cos(q-a)/da = sin(q-a), ... */
    J[2 * N + 1] = t * cab + h * sab;
    J[2 * N + 2] = Fpl * sab + fq * sqa;
    J[2 * N + 7] = k * (-t * Fpl * sab + h * Fpl * cab - t * fq * sqa +
                        (Lp - h) * fq * cqa);
    J[2 * N + 8] = k * (t * Fpl * sab - h * Fpl * cab);

    /* TF contact: the ellipse point moves along k g1 with phi1; the unit
     * tangent turns by k (dg1 . q1)/|g1| q1 with dg1/dphi1 = -e1. */
    J[3 * N + 3] = -1.0;
    J[3 * N + 5] = -k * g1[0];
    J[4 * N + 4] = -1.0;
    J[4 * N + 5] = -k * g1[1];
    {
        const double q[2] = {-u1[1], u1[0]};
        const double a = -k * (e1[0] * q[0] + e1[1] * q[1]) / n1;
        const double du[2] = {a * q[0], a * q[1]};
        J[5 * N + 5] = ko_cross(du, vt);
    }

    /* PF contact: the patellar point moves with h, alpha and beta, the
     * ellipse 2 point with tx, ty and phi2. */
    J[6 * N + 2] = sa;
    J[6 * N + 3] = -1.0;
    J[6 * N + 6] = -k * g2[0];
    J[6 * N + 7] = k * (-t * sa + h * ca);
    J[6 * N + 8] = k * Lpl * cb;
    J[7 * N + 2] = ca;
    J[7 * N + 4] = -1.0;
    J[7 * N + 6] = -k * g2[1];
    J[7 * N + 7] = k * (-t * ca - h * sa);
    J[7 * N + 8] = -k * Lpl * sb;
    {
        const double q[2] = {-u2[1], u2[0]};
        const double a = -k * (e2[0] * q[0] + e2[1] * q[1]) / n2;
        const double du[2] = {a * q[0], a * q[1]};
        const double dvp[2] = {k * ca, -k * sa};
        J[8 * N + 6] = ko_cross(du, vp);
        J[8 * N + 7] = ko_cross(u2, dvp);
    }
    return 0;
}

static int check(const void *self, const ko_frame_ctx *ctx, const double *x)
{
    const double fq = ctx->fq;
    (void)self;
    /* A pulling contact force means the patella would leave the femur; a
     * pushing ligament is not a ligament (as the hinged model). */
    if (x[KO_NX_FR] * (fq >= 0.0 ? 1.0 : -1.0) < 0.0)
        return KO_REASON_NEG_CONTACT;
    if (x[KO_NX_FPL] * (fq >= 0.0 ? 1.0 : -1.0) < 0.0)
        return KO_REASON_NEG_LIGAMENT;
    return KO_REASON_OK;
}

/* Distance from point c to the line through a with direction d. */
static double line_distance(const double *a, const double *d, const double *c)
{
    const double ld = sqrt(d[0] * d[0] + d[1] * d[1]);
    const double v[2] = {c[0] - a[0], c[1] - a[1]};
    return ld > 0.0 ? fabs(ko_cross(d, v)) / ld : (double)NAN;
}

static int outputs(const void *self, const ko_frame_ctx *ctx, const double *x,
                   double *out)
{
    const natural *n = self;
    const ko_natural_params *p = &n->p;
    const double fq = ctx->fq;
    double ca, sa, cb, sb;
    ko_ctx_cossin_recall(ctx, 0, x[KO_NX_ALPHA], &ca, &sa);
    ko_ctx_cossin_recall(ctx, 1, x[KO_NX_BETA], &cb, &sb);
    const double Fpl = x[KO_NX_FPL], h = x[KO_NX_H], t = p->pat_thickness;

    /* The TF contact point (thesis eq. 21: moments about it) and the
     * ligament's two ends: the tubercle T and the patellar corner A. */
    const double Ctf[2] = {ctx->c[C_TX], ctx->c[C_TY]};
    const double T[2] = {-p->tubercle_length, 0.0};
    const double d[2] = {p->lig_length * sb, p->lig_length * cb}; /* A - T */
    const double A[2] = {T[0] + d[0], T[1] + d[1]};
    const double O[2] = {0.0, 0.0};

    out[KO_NO_MA_ACT] = line_distance(T, d, Ctf);
    out[KO_NO_MA_EFF] = Fpl * out[KO_NO_MA_ACT] / fq;
    /* The driver's MA_act1: BA = A - origin, BC = C - origin,
     * |BC| sin(angle(BA, BC)), i.e. the distance from C to the line
     * through the origin and A (not through the tubercle). */
    out[KO_NO_MA_ACT_THESIS] = line_distance(O, A, Ctf);
    out[KO_NO_MA_EFF_THESIS] = Fpl * out[KO_NO_MA_ACT_THESIS] / fq;
    out[KO_NO_FQ] = fq;
    out[KO_NO_FR_FQ] = x[KO_NX_FR] / fq;
    out[KO_NO_TF_PERCENT] = 100.0 * ctx->c[C_P];
    out[KO_NO_TF_X] = Ctf[0];
    out[KO_NO_TF_Y] = Ctf[1];
    out[KO_NO_PF_X] = A[0] + t * ca + h * sa;
    out[KO_NO_PF_Y] = A[1] - t * sa + h * ca;
    return 0;
}

const ko_model_class ko_model_class_natural = {
    .name = "natural",
    .title = "natural knee (thesis sec. 3.1, Yamaguchi & Zajac 1989)",
    .nx = KO_NATURAL_NX,
    .x_names = x_names,
    .x_units = x_units,
    .nout = KO_NATURAL_NOUT,
    .nout_lead = 3,
    .out_names = out_names,
    .out_units = out_units,
    .params_size = sizeof(ko_natural_params),
    .params = param_table,
    .nparams = sizeof param_table / sizeof param_table[0],
    .params_default = params_default,
    .create = create,
    .destroy = destroy,
    .defaults = defaults,
    .bounds = bounds,
    .bound_reason = bound_reason,
    .fq_ref = 250.0, /* the thesis's load, for which the weights are set */
    .frame = frame,
    .residual = residual,
    .check = check,
    .outputs = outputs,
};

const ko_model_class *ko_natural_class(void)
{
    return &ko_model_class_natural;
}

/* ------------------------------------------------------------ drawing */

int ko_natural_pose_of(const ko_model *m, double theta, double fq,
                       const double *x, ko_natural_pose *pose)
{
    if (!m || m->cls != &ko_model_class_natural || !x || !pose ||
        !isfinite(theta) || !isfinite(fq))
        return KO_ERR_ARG;
    for (int i = 0; i < KO_NATURAL_NX; i++)
        if (!isfinite(x[i]))
            return KO_ERR_ARG;
    const natural *n = m->self;
    const ko_natural_params *p = &n->p;
    const double ct = cos(theta * DEG), st = sin(theta * DEG);
    const double c1 = cos(x[KO_NX_PHI1] * DEG), s1 = sin(x[KO_NX_PHI1] * DEG);
    const double c2 = cos(x[KO_NX_PHI2] * DEG), s2 = sin(x[KO_NX_PHI2] * DEG);
    const double ca = cos(x[KO_NX_ALPHA] * DEG), sa = sin(x[KO_NX_ALPHA] * DEG);
    const double cb = cos(x[KO_NX_BETA] * DEG), sb = sin(x[KO_NX_BETA] * DEG);
    const double T[2] = {x[KO_NX_TX], x[KO_NX_TY]};
    const double t = p->pat_thickness, Lp = p->pat_length, h = x[KO_NX_H];
    memset(pose, 0, sizeof *pose);
    pose->femur_angle = theta;
    pose->femur_origin[0] = T[0];
    pose->femur_origin[1] = T[1];
    pose->patella_angle = x[KO_NX_ALPHA];
    /* A: the ligament's patellar end, from the tubercle (-Ltub, 0) */
    const double A[2] = {-p->tubercle_length + p->lig_length * sb,
                         p->lig_length * cb};
    pose->patella_origin[0] = A[0];
    pose->patella_origin[1] = A[1];
    const double nrm[2] = {ca, -sa}, ax[2] = {sa, ca}; /* R(alpha) x, y */
    pose->quad[1][0] = A[0] + Lp * ax[0];
    pose->quad[1][1] = A[1] + Lp * ax[1];
    pose->quad[0][0] = pose->quad[1][0] + 10.0 * st;
    pose->quad[0][1] = pose->quad[1][1] + 10.0 * ct;
    pose->lig[0][0] = A[0];
    pose->lig[0][1] = A[1];
    pose->lig[1][0] = -p->tubercle_length;
    pose->lig[1][1] = 0.0;
    pose->contact[0] = A[0] + t * nrm[0] + h * ax[0];
    pose->contact[1] = A[1] + t * nrm[1] + h * ax[1];
    double q[2], v[2];
    q[0] = p->groove_centre[0] + p->groove_a * c2;
    q[1] = p->groove_centre[1] + p->groove_b * s2;
    ko_rot(ct, st, q, v);
    pose->contact_femur[0] = v[0] + T[0];
    pose->contact_femur[1] = v[1] + T[1];
    q[0] = p->condyle_a * c1;
    q[1] = p->condyle_b * s1;
    ko_rot(ct, st, q, v);
    pose->tf_contact[0] = v[0] + T[0];
    pose->tf_contact[1] = v[1] + T[1];
    pose->plateau[0][0] = p->tib_attach * n->ss;
    pose->plateau[0][1] = p->tib_attach * n->cs;
    pose->plateau[1][0] = pose->plateau[0][0] + p->plateau_length * n->cs;
    pose->plateau[1][1] = pose->plateau[0][1] - p->plateau_length * n->ss;
    /* the residual's force rows: Fq (sin theta, cos theta), -Fpl (sin
     * beta, cos beta), -Fr (cos alpha, -sin alpha) */
    pose->Fq[0] = fq * st;
    pose->Fq[1] = fq * ct;
    pose->Fpl[0] = -x[KO_NX_FPL] * sb;
    pose->Fpl[1] = -x[KO_NX_FPL] * cb;
    pose->Fr[0] = -x[KO_NX_FR] * ca;
    pose->Fr[1] = x[KO_NX_FR] * sa;
    return KO_OK;
}

int ko_natural_outline(const ko_model *m, int which, size_t n, double *xy)
{
    if (!m || m->cls != &ko_model_class_natural || n < 2 || !xy ||
        which < 0 || which > 2)
        return KO_ERR_ARG;
    const ko_natural_params *p = &((const natural *)m->self)->p;
    if (which == 2) {
        const double t = p->pat_thickness, Lp = p->pat_length;
        const double c[5][2] = {{0, 0}, {t, 0}, {t, Lp}, {0, Lp}, {0, 0}};
        for (size_t k = 0; k < n; k++) {
            /* the closed rectangle, walked at even steps of its corners */
            double s = 4.0 * (double)k / (double)(n - 1);
            size_t i = (size_t)s < 4 ? (size_t)s : 3;
            double f = s - (double)i;
            xy[2 * k] = c[i][0] + f * (c[i + 1][0] - c[i][0]);
            xy[2 * k + 1] = c[i][1] + f * (c[i + 1][1] - c[i][1]);
        }
        return KO_OK;
    }
    const double a = which ? p->groove_a : p->condyle_a;
    const double b = which ? p->groove_b : p->condyle_b;
    const double cx = which ? p->groove_centre[0] : 0.0;
    const double cy = which ? p->groove_centre[1] : 0.0;
    for (size_t k = 0; k < n; k++) {
        double u = 2.0 * 3.14159265358979323846 * (double)k / (double)(n - 1);
        xy[2 * k] = cx + a * cos(u);
        xy[2 * k + 1] = cy + b * sin(u);
    }
    return KO_OK;
}
