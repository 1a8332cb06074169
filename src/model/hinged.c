/*
 * hinged.c - the hinged TKR model of thesis sec. 3.2.
 *
 * The residual is the appendix function HingeResid_LSQ, term by term, without
 * its weights (the solver applies them); the appendix code, not the text, is
 * the authority where they differ (see docs/thesis-notes.md: the
 * text's eq. 25 points the quadriceps at the ligament insertion, the code at
 * the quadriceps insertion).  The Jacobian is derived by hand below; tests
 * compare it with central differences.
 *
 * Notation (all vectors 2-D, tibial frame unless said otherwise):
 *   R(a) p = (c p0 + s p1, -s p0 + c p1), c = cos a, s = sin a, a in degrees
 *   dR(a)p/da = k cw(R(a) p), k = pi/180, cw(v) = (v1, -v0)
 *   ko_cross(a, b) = a0 b1 - a1 b0 (z of the 3-D cross product)
 *   d unit(v) = (dv . perp(e)) / |v| perp(e), e = unit(v), perp(e) = (-e1, e0)
 */
#include "kneeopt/hinged.h"
#include "kneeopt/spline.h"
#include "kneeopt/status.h"
#include "geom/nearest.h"
#include "geom/spline_impl.h"
#include "geom/vec2.h"
#include "model/registry.h"
#include "model/scratch.h"

#include <math.h>
#include <stddef.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#define DEG (3.14159265358979323846 / 180.0)

enum { PEN_PER_F = 8, PEN_PER_P = 4 }; /* samples per control interval */

typedef struct hinged {
    ko_hinged_params p;
    ko_spline *pat; /* patellar surface, patellar frame */
    ko_spline *fem; /* femoral surface, femoral frame */
    /* for the overlap check: both surfaces sampled once */
    int nfs, nps;
    double *fs; /* femoral samples (x, y), femoral frame */
    double *fn; /* their unit normals, towards the patella */
    double *fb; /* their bounding boxes (ko_nearest_boxes) */
    double *ps; /* patellar samples (x, y), patellar frame */
} hinged;

static const char *const x_names[KO_HINGED_NX] = {"Fr", "Fpl", "tp",   "tf",
                                                  "tx", "ty",  "alpha"};
static const char *const x_units[KO_HINGED_NX] = {"N",  "N",  "",   "",
                                                  "cm", "cm", "deg"};
static const char *const out_names[KO_HINGED_NOUT] = {
    "ma_pl",         "ma_eff",     "ma_eff_thesis", "Fq",
    "ma_act_thesis", "Fr_over_Fq", "cp_x",          "cp_y"};
static const char *const out_units[KO_HINGED_NOUT] = {"cm", "cm", "cm", "N",
                                                      "cm", "",   "cm", "cm"};

static const int bound_reason[KO_HINGED_NX] = {
    KO_REASON_OK, KO_REASON_OK, KO_REASON_PATELLA_OFF, KO_REASON_FEMUR_OFF,
    KO_REASON_OK, KO_REASON_OK, KO_REASON_OK};

/* Thesis appendix, "Hinged TKR Sensitivity Analysis Driver": spline points
 * from the implant CAD (patellar frame and femoral frame, cm). */
static const double thesis_patella[11][2] = {
    {0.2878328, -1.51866092},  {0.53875686, -1.16105178},
    {0.69176138, -0.86296246}, {0.78161642, -0.60709048},
    {0.84768944, -0.28579318}, {0.86614, 0.0},
    {0.83076796, 0.3949446},   {0.74197972, 0.7324471},
    {0.63265812, 0.99162362},  {0.4649216, 1.27374904},
    {0.2878328, 1.51866092}};
static const double thesis_femur[16][2] = {
    {-1.31203954, -0.64701674}, {-1.81688232, -0.64701674},
    {-2.30312468, -0.52940204}, {-2.8309316, -0.33295844},
    {-3.2822388, -0.09787128},  {-3.6622736, 0.178838098},
    {-3.9760144, 0.51293776},   {-4.1839134, 0.86360254},
    {-4.3224704, 1.31477258},   {-4.356735, 1.68402254},
    {-4.349115, 2.14546434},    {-4.3411902, 2.5994868},
    {-4.3331384, 3.0612842},    {-4.3266614, 3.43154},
    {-4.3205146, 3.7842698},    {-4.3147996, 4.111371}};

static void set_surfaces(ko_hinged_params *p)
{
    p->n_patella = 11;
    memcpy(p->patella, thesis_patella, sizeof thesis_patella);
    p->n_femur = 16;
    memcpy(p->femur, thesis_femur, sizeof thesis_femur);
}

void ko_hinged_params_thesis(ko_hinged_params *p)
{
    memset(p, 0, sizeof *p);
    set_surfaces(p);
    /* Appendix sensitivity driver ("10/15 tests"); Table 3 of the text
     * prints other, rounded values: the code's are the ones used. */
    p->hinge[0] = 3.44853;
    p->hinge[1] = 5.99815;
    p->quad_origin[0] = -4.09633;
    p->quad_origin[1] = 58.22908;
    p->quad_insertion[0] = -0.36120;
    p->quad_insertion[1] = 3.30501;
    p->lig_origin[0] = -0.40121;
    p->lig_origin[1] = -3.03964;
    p->lig_insertion[0] = 0.0;
    p->lig_insertion[1] = 0.0;
    p->lig_length = 6.93214;
}

void ko_hinged_params_simulator(ko_hinged_params *p)
{
    memset(p, 0, sizeof *p);
    set_surfaces(p);
    /* Appendix simulator driver, "VMs for Nominal". */
    p->hinge[0] = 3.73210;
    p->hinge[1] = 5.65487;
    p->quad_origin[0] = -4.35656;
    p->quad_origin[1] = 58.06256;
    p->quad_insertion[0] = -0.48164;
    p->quad_insertion[1] = 3.44336;
    p->lig_origin[0] = -0.78044;
    p->lig_origin[1] = -3.08527;
    p->lig_insertion[0] = 0.0;
    p->lig_insertion[1] = 0.0;
    p->lig_length = 7.03092;
}

static void params_default(void *params)
{
    ko_hinged_params_thesis(params);
}

#define OFF(f) offsetof(ko_hinged_params, f)
#define OFF1(f) (offsetof(ko_hinged_params, f) + sizeof(double))
/* A real parameter: any finite value, or (lo_excl) one above lo. */
#define REAL(p, off, doc_)                                                     \
    {                                                                          \
        .path = p, .kind = KO_PARAM_REAL, .offset = off, .min = -HUGE_VAL,     \
        .max = HUGE_VAL, .unit = "cm", .doc = doc_                             \
    }
#define POINTS(p, f, nf, side, doc_)                                           \
    {                                                                          \
        .path = p, .kind = KO_PARAM_POINTS, .offset = OFF(f),                  \
        .count_offset = OFF(nf), .min_count = KO_SPLINE_MIN_POINTS,            \
        .unit = "cm", .doc = doc_, .normal_side = side                         \
    }
static const ko_param_desc param_table[] = {
    REAL("hinge.x", OFF(hinge),
         "hinge centre x (anterior-posterior; larger is more posterior), "
         "tibial frame"),
    REAL("hinge.y", OFF1(hinge), "hinge centre y (proximal), tibial frame"),
    REAL("quadriceps.origin.x", OFF(quad_origin),
         "quadriceps origin x, femoral frame"),
    REAL("quadriceps.origin.y", OFF1(quad_origin),
         "quadriceps origin y, femoral frame"),
    REAL("quadriceps.insertion.x", OFF(quad_insertion),
         "quadriceps insertion x, patellar frame"),
    REAL("quadriceps.insertion.y", OFF1(quad_insertion),
         "quadriceps insertion y, patellar frame"),
    REAL("ligament.origin.x", OFF(lig_origin),
         "patellar-ligament origin x (on the patella), patellar frame"),
    REAL("ligament.origin.y", OFF1(lig_origin),
         "patellar-ligament origin y (on the patella), patellar frame"),
    REAL("ligament.insertion.x", OFF(lig_insertion),
         "patellar-ligament insertion x (on the tibia), tibial frame"),
    REAL("ligament.insertion.y", OFF1(lig_insertion),
         "patellar-ligament insertion y (on the tibia), tibial frame"),
    {.path = "ligament.length",
     .kind = KO_PARAM_REAL,
     .offset = OFF(lig_length),
     .min = 0.0,
     .max = HUGE_VAL,
     .min_exclusive = 1,
     .unit = "cm",
     .doc = "patellar-ligament length (> 0)"},
    /* The patella's left normal is the thesis's inward normal (the
     * direction of Fr on the patella): its right normal faces the femur.
     * The femur's left normal points away from the bone, at the patella. */
    POINTS("patella.points", patella, n_patella, -1,
           "patellar surface, [x, y] pairs in the patellar frame, inferior "
           "to superior"),
    POINTS("femur.points", femur, n_femur, +1,
           "femoral surface, [x, y] pairs in the femoral frame (origin at "
           "the hinge), inferior to superior"),
};
#undef OFF
#undef OFF1
#undef REAL
#undef POINTS

static void destroy(void *self)
{
    hinged *h = self;
    if (!h)
        return;
    ko_spline_destroy(h->pat);
    ko_spline_destroy(h->fem);
    free(h->fs);
    free(h->fn);
    free(h->fb);
    free(h->ps);
    free(h);
}

static int create(const void *params, void **self, char *err, size_t errlen)
{
    const ko_hinged_params *p = params;
    hinged *h = NULL;
    int st;

    *self = NULL;
    h = calloc(1, sizeof *h);
    if (!h)
        return KO_ERR_NOMEM;
    h->p = *p;
    st = ko_spline_create(p->patella, p->n_patella, &h->pat);
    if (st != KO_OK) {
        snprintf(err, errlen, "patella.points: cannot fit a spline (%s)",
                 ko_status_str(st));
        goto fail;
    }
    st = ko_spline_create(p->femur, p->n_femur, &h->fem);
    if (st != KO_OK) {
        snprintf(err, errlen, "femur.points: cannot fit a spline (%s)",
                 ko_status_str(st));
        goto fail;
    }
    h->nfs = (int)(p->n_femur - 1) * PEN_PER_F + 1;
    h->nps = (int)(p->n_patella - 1) * PEN_PER_P + 1;
    h->fs = malloc((size_t)h->nfs * 2 * sizeof *h->fs);
    h->fn = malloc((size_t)h->nfs * 2 * sizeof *h->fn);
    h->fb = malloc(ko_nearest_boxes_len(h->nfs) * sizeof *h->fb);
    h->ps = malloc((size_t)h->nps * 2 * sizeof *h->ps);
    if (!h->fs || !h->fn || !h->fb || !h->ps) {
        st = KO_ERR_NOMEM;
        goto fail;
    }
    for (int k = 0; k < h->nfs; k++) {
        double F1[2] = {0.0, 0.0}; /* k / PEN_PER_F is in range */
        ko_spline_eval_inline(h->fem, (double)k / PEN_PER_F, h->fs + 2 * k,
                              F1, NULL);
        double g = ko_norm2(F1);
        h->fn[2 * k] = g > 0.0 ? -F1[1] / g : 0.0;
        h->fn[2 * k + 1] = g > 0.0 ? F1[0] / g : 0.0;
    }
    ko_nearest_boxes(h->fs, h->nfs, h->fb);
    for (int k = 0; k < h->nps; k++)
        ko_spline_eval_inline(h->pat, (double)k / PEN_PER_P, h->ps + 2 * k,
                              NULL, NULL);
    *self = h;
    return KO_OK;
fail:
    destroy(h);
    return st;
}

static void defaults(const void *self, double *w, double *x0)
{
    const hinged *h = self;
    /* Sensitivity-study weights, appendix: wt = 100*[.01 .01 .05 6 6 50 6]. */
    static const double wt[KO_HINGED_NX] = {1.0,   1.0,    5.0,  600.0,
                                            600.0, 5000.0, 600.0};
    memcpy(w, wt, sizeof wt);
    /* Appendix x01 = [50 1000 mean(pat_param) tf_start -1.2 10 ...] with
     * tf_start the middle of the femoral range; alpha = 1 deg (see
     * thesis_data.md: the tail of that line is illegible). */
    x0[KO_HX_FR] = 50.0;
    x0[KO_HX_FPL] = 1000.0;
    x0[KO_HX_TP] = 0.5 * ko_spline_tmax(h->pat);
    x0[KO_HX_TF] = 0.5 * ko_spline_tmax(h->fem);
    x0[KO_HX_TX] = -1.2;
    x0[KO_HX_TY] = 10.0;
    x0[KO_HX_ALPHA] = 1.0;
}

static void bounds(const void *self, double *lb, double *ub)
{
    const hinged *h = self;
    for (int i = 0; i < KO_HINGED_NX; i++) {
        lb[i] = -HUGE_VAL;
        ub[i] = HUGE_VAL;
    }
    /* The splines are defined on [0, n-1] only: never extrapolated. */
    lb[KO_HX_TP] = 0.0;
    ub[KO_HX_TP] = ko_spline_tmax(h->pat);
    lb[KO_HX_TF] = 0.0;
    ub[KO_HX_TF] = ko_spline_tmax(h->fem);
}

/* Frame constants: c[0..1] = cos, sin theta; c[2..3] = the quadriceps
 * origin in the tibial frame (it turns with the femur only). */
enum { C_COS, C_SIN, C_QOX, C_QOY };

static int frame(const void *self, ko_frame_ctx *ctx)
{
    const hinged *h = self;
    const double ct = cos(ctx->theta * DEG), st = sin(ctx->theta * DEG);
    double Qo[2];
    ko_rot(ct, st, h->p.quad_origin, Qo);
    ctx->c[C_COS] = ct;
    ctx->c[C_SIN] = st;
    ctx->c[C_QOX] = Qo[0] + h->p.hinge[0];
    ctx->c[C_QOY] = Qo[1] + h->p.hinge[1];
    return 0;
}

static int residual(const void *self, const ko_frame_ctx *ctx, const double *x,
                    double *f, double *J)
{
    const hinged *h = self;
    const ko_hinged_params *p = &h->p;
    const double fq = ctx->fq;
    const double Fr = x[0], Fpl = x[1], tp = x[2], tf = x[3];
    const double T[2] = {x[4], x[5]};
    const double ct = ctx->c[C_COS], st = ctx->c[C_SIN];
    double ca, sa; /* kept in the scratch for the outputs */
    ko_ctx_cossin(ctx, 0, x[6], &ca, &sa);
    double P[2], P1[2], P2[2], F[2], F1[2], F2[2];

    /* second derivatives only for the Jacobian */
    if (ko_spline_eval_inline(h->pat, tp, P, P1, J ? P2 : NULL) != KO_OK ||
        ko_spline_eval_inline(h->fem, tf, F, F1, J ? F2 : NULL) != KO_OK)
        return 1; /* outside a spline: recoverable, never extrapolated */

    /* Attachment points and arms (appendix: r_* are the patellar-frame
     * points rotated by Ttp, not translated). */
    const double Qo[2] = {ctx->c[C_QOX], ctx->c[C_QOY]};
    double rq[2], rpl[2], rr[2], dp[2], femcp[2], df[2];
    ko_rot(ca, sa, p->quad_insertion, rq);
    ko_rot(ca, sa, p->lig_origin, rpl);
    ko_rot(ca, sa, P, rr);
    ko_rot(ca, sa, P1, dp);
    ko_rot(ct, st, F, femcp);
    femcp[0] += p->hinge[0];
    femcp[1] += p->hinge[1];
    ko_rot(ct, st, F1, df);

    /* Unit tangents; the inward patellar normal is n = (-u1, u0). */
    const double gp = ko_norm2(P1), gf = ko_norm2(F1);
    if (!(gp > 0.0) || !(gf > 0.0))
        return 1; /* a cusp: tangent undefined */
    const double up[2] = {dp[0] / gp, dp[1] / gp};
    const double uf[2] = {df[0] / gf, df[1] / gf};
    const double n[2] = {-up[1], up[0]};

    /* Quadriceps: Fq along Q_orig - Q_ins (appendix; eq. 25 is a typo). */
    const double vq[2] = {Qo[0] - (rq[0] + T[0]), Qo[1] - (rq[1] + T[1])};
    const double Lq = ko_norm2(vq);
    /* Ligament: Fpl along PL_ins - PL_orig. */
    const double vl[2] = {p->lig_insertion[0] - (rpl[0] + T[0]),
                          p->lig_insertion[1] - (rpl[1] + T[1])};
    const double Ll = ko_norm2(vl);
    if (!(Lq > 0.0) || !(Ll > 0.0))
        return 1;
    const double eq[2] = {vq[0] / Lq, vq[1] / Lq};
    const double el[2] = {vl[0] / Ll, vl[1] / Ll};
    const double Fqv[2] = {fq * eq[0], fq * eq[1]};
    const double Flv[2] = {Fpl * el[0], Fpl * el[1]};
    const double Frv[2] = {Fr * n[0], Fr * n[1]};

    /* Thesis eq. 28 (forces), eq. 30 (moments about the patellar origin),
     * eq. 32 (contact), eq. 33 (tangency), eq. 34 (ligament length). */
    f[0] = Fqv[0] + Flv[0] + Frv[0];
    f[1] = Fqv[1] + Flv[1] + Frv[1];
    f[2] = ko_cross(rq, Fqv) + ko_cross(rpl, Flv) + ko_cross(rr, Frv);
    f[3] = femcp[0] - (rr[0] + T[0]);
    f[4] = femcp[1] - (rr[1] + T[1]);
    f[5] = ko_cross(uf, up);
    f[6] = Ll - p->lig_length;

    if (!J)
        return 0;

    enum { N = KO_HINGED_NX };
    const double eqp[2] = {-eq[1], eq[0]}, elp[2] = {-el[1], el[0]};
    /* The 17 structural zeros, one store each (a memset of all 49 cost
     * 56 instructions); every other entry is written below. */
    J[3 * N + 0] = J[4 * N + 0] = J[5 * N + 0] = J[6 * N + 0] = 0.0;
    J[3 * N + 1] = J[4 * N + 1] = J[5 * N + 1] = J[6 * N + 1] = 0.0;
    J[6 * N + 2] = 0.0;
    J[0 * N + 3] = J[1 * N + 3] = J[2 * N + 3] = J[6 * N + 3] = 0.0;
    J[4 * N + 4] = J[5 * N + 4] = 0.0;
    J[3 * N + 5] = J[5 * N + 5] = 0.0;

    /* d/dFr: the contact force along n. */
    J[0 * N + 0] = n[0];
    J[1 * N + 0] = n[1];
    J[2 * N + 0] = ko_cross(rr, n);
    /* d/dFpl: the ligament force along el. */
    J[0 * N + 1] = el[0];
    J[1 * N + 1] = el[1];
    J[2 * N + 1] = ko_cross(rpl, el);

    /* d/dtp: the contact point moves along dp, the normal turns with the
     * tangent, du = (P'' - u (u.P''))/|P'| in the patellar frame. */
    {
        double u0[2] = {P1[0] / gp, P1[1] / gp}, du0[2], dup[2], dn[2];
        double a = u0[0] * P2[0] + u0[1] * P2[1];
        du0[0] = (P2[0] - a * u0[0]) / gp;
        du0[1] = (P2[1] - a * u0[1]) / gp;
        ko_rot(ca, sa, du0, dup);
        dn[0] = -dup[1];
        dn[1] = dup[0];
        J[0 * N + 2] = Fr * dn[0];
        J[1 * N + 2] = Fr * dn[1];
        J[2 * N + 2] = ko_cross(dp, Frv) + Fr * ko_cross(rr, dn);
        J[3 * N + 2] = -dp[0];
        J[4 * N + 2] = -dp[1];
        J[5 * N + 2] = ko_cross(uf, dup);
    }
    /* d/dtf: the femoral contact point moves along df; its tangent turns. */
    {
        double u0[2] = {F1[0] / gf, F1[1] / gf}, du0[2], duf[2];
        double a = u0[0] * F2[0] + u0[1] * F2[1];
        du0[0] = (F2[0] - a * u0[0]) / gf;
        du0[1] = (F2[1] - a * u0[1]) / gf;
        ko_rot(ct, st, du0, duf);
        J[3 * N + 3] = df[0];
        J[4 * N + 3] = df[1];
        J[5 * N + 3] = ko_cross(duf, up);
    }
    /* d/dtx, d/dty: translating the patella moves Q_ins and PL_orig by e_j,
     * i.e. dv = -e_j for both line vectors; the arms do not change. */
    for (int j = 0; j < 2; j++) {
        double dFq[2], dFl[2];
        double sq = -eqp[j] * fq / Lq, sl = -elp[j] * Fpl / Ll;
        dFq[0] = sq * eqp[0];
        dFq[1] = sq * eqp[1];
        dFl[0] = sl * elp[0];
        dFl[1] = sl * elp[1];
        J[0 * N + 4 + j] = dFq[0] + dFl[0];
        J[1 * N + 4 + j] = dFq[1] + dFl[1];
        J[2 * N + 4 + j] = ko_cross(rq, dFq) + ko_cross(rpl, dFl);
        J[(3 + j) * N + 4 + j] = -1.0;
        J[6 * N + 4 + j] = -el[j];
    }
    /* d/dalpha: every patellar-frame vector v turns as dv = k cw(v). */
    {
        const double drq[2] = {DEG * rq[1], -DEG * rq[0]};
        const double drpl[2] = {DEG * rpl[1], -DEG * rpl[0]};
        const double drr[2] = {DEG * rr[1], -DEG * rr[0]};
        const double dn[2] = {DEG * n[1], -DEG * n[0]};
        const double dup[2] = {DEG * up[1], -DEG * up[0]};
        /* dvq = -drq, dvl = -drpl */
        double sq = -(drq[0] * eqp[0] + drq[1] * eqp[1]) * fq / Lq;
        double sl = -(drpl[0] * elp[0] + drpl[1] * elp[1]) * Fpl / Ll;
        const double dFq[2] = {sq * eqp[0], sq * eqp[1]};
        const double dFl[2] = {sl * elp[0], sl * elp[1]};
        const double dFr[2] = {Fr * dn[0], Fr * dn[1]};
        J[0 * N + 6] = dFq[0] + dFl[0] + dFr[0];
        J[1 * N + 6] = dFq[1] + dFl[1] + dFr[1];
        J[2 * N + 6] = ko_cross(drq, Fqv) + ko_cross(rq, dFq) +
                       ko_cross(drpl, Flv) + ko_cross(rpl, dFl) +
                       ko_cross(drr, Frv) + ko_cross(rr, dFr);
        J[3 * N + 6] = -drr[0];
        J[4 * N + 6] = -drr[1];
        J[5 * N + 6] = ko_cross(uf, dup);
        J[6 * N + 6] = -(el[0] * drpl[0] + el[1] * drpl[1]);
    }
    return 0;
}

static int check(const void *self, const ko_frame_ctx *ctx, const double *x)
{
    const double fq = ctx->fq;
    (void)self;
    /* A pulling contact force means the patella would leave the femur; a
     * pushing ligament is not a ligament.  The sign is relative to the
     * direction of the quadriceps pull. */
    if (x[KO_HX_FR] * (fq >= 0.0 ? 1.0 : -1.0) < 0.0)
        return KO_REASON_NEG_CONTACT;
    if (x[KO_HX_FPL] * (fq >= 0.0 ? 1.0 : -1.0) < 0.0)
        return KO_REASON_NEG_LIGAMENT;
    return KO_REASON_OK;
}

static int outputs(const void *self, const ko_frame_ctx *ctx, const double *x,
                   double *out)
{
    const double fq = ctx->fq;
    const hinged *h = self;
    const ko_hinged_params *p = &h->p;
    double ca, sa;
    ko_ctx_cossin_recall(ctx, 0, x[6], &ca, &sa);
    double rpl[2], P[2], rr[2];

    /* ma_pl: distance from the hinge to the line through the ligament's two
     * ends (simulator driver, PTMA). */
    ko_rot(ca, sa, p->lig_origin, rpl);
    const double B[2] = {rpl[0] + x[4], rpl[1] + x[5]};
    const double A[2] = {p->lig_insertion[0], p->lig_insertion[1]};
    const double u[2] = {B[0] - A[0], B[1] - A[1]};
    const double a[2] = {p->hinge[0] - A[0], p->hinge[1] - A[1]};
    const double lu = ko_norm2(u);
    out[KO_HO_MA_PL] = lu > 0.0 ? fabs(ko_cross(a, u)) / lu : (double)NAN;
    out[KO_HO_MA_EFF] = x[KO_HX_FPL] * out[KO_HO_MA_PL] / fq;
    /* ma_act_thesis: sensitivity driver, the distance from the hinge to the
     * line from the origin through (tx, ty), shown in thesis figs. 12-13. */
    const double lt = ko_norm2(x + 4);
    out[KO_HO_MA_ACT_THESIS] =
        lt > 0.0 ? fabs(ko_cross(x + 4, p->hinge)) / lt : (double)NAN;
    out[KO_HO_MA_EFF_THESIS] = x[KO_HX_FPL] * out[KO_HO_MA_ACT_THESIS] / fq;
    out[KO_HO_FQ] = fq;
    out[KO_HO_FR_FQ] = x[KO_HX_FR] / fq;
    if (ko_spline_eval_inline(h->pat, x[KO_HX_TP], P, NULL, NULL) == KO_OK) {
        ko_rot(ca, sa, P, rr);
        out[KO_HO_CP_X] = rr[0] + x[4];
        out[KO_HO_CP_Y] = rr[1] + x[5];
    } else {
        out[KO_HO_CP_X] = out[KO_HO_CP_Y] = NAN;
    }
    return 0;
}

/* The femoral sample nearest q, searched in a window of two control
 * intervals around *hint (the last one: neighbouring patellar points have
 * neighbouring nearest points), the whole surface when the nearest falls
 * on the window's edge or there is no hint; *hint becomes it.  Each search
 * gives a scan's in index order (ko_nearest_sample), from the hint or the
 * window's nearest. */
static int femoral_nearest(const hinged *h, const double *q, int *hint,
                           double *d2min)
{
    enum { WIN = 2 * PEN_PER_F };
    int best;
    if (*hint >= 0) {
        int lo = *hint > WIN ? *hint - WIN : 0;
        int hi = *hint + WIN < h->nfs - 1 ? *hint + WIN : h->nfs - 1;
        best = ko_nearest_sample(h->fs, h->fb, q, lo, hi, *hint, d2min);
        if ((best == lo && lo > 0) || (best == hi && hi < h->nfs - 1))
            best = ko_nearest_sample(h->fs, h->fb, q, 0, h->nfs - 1, best,
                                     d2min);
    } else {
        best = ko_nearest_sample_all(h->fs, h->fb, h->nfs, q, d2min);
    }
    *hint = best;
    return best;
}

/* The distance of q from the tangent of femoral sample `best`, positive on
 * the patella's side. */
static double tangent_distance(const hinged *h, const double *q, int best)
{
    const double dx = q[0] - h->fs[2 * best], dy = q[1] - h->fs[2 * best + 1];
    return dx * h->fn[2 * best] + dy * h->fn[2 * best + 1];
}

/* Clearly on the patella's side of the nearest sample's tangent (the
 * spline lies within a sample interval's sag of it): no refinement. */
#define PEN_CLEAR 0.05 /* cm */

/* Newton on the spline parameter within a sample interval of sample
 * `best`: the signed distance at the closest point found (femoral_distance's
 * returns).  An iteration that leaves u unchanged (a nonzero u: equal
 * doubles are then the same bits) has reached the iteration's fixed point:
 * the remaining ones would repeat it, so they are skipped. */
static int femoral_refine(const hinged *h, const double *q, int best,
                          double *d)
{
    const double tmax = ko_spline_tmax(h->fem), h1 = 1.0 / PEN_PER_F;
    const double lo = fmax(0.0, (best - 1) * h1), hi = fmin(tmax, (best + 1) * h1);
    double u = best * h1, F[2], F1[2], F2[2];
    for (int it = 0; it < 6; it++) {
        if (ko_spline_eval_inline(h->fem, u, F, F1, F2) != KO_OK)
            return 1;
        const double r[2] = {F[0] - q[0], F[1] - q[1]};
        const double g = r[0] * F1[0] + r[1] * F1[1];
        double gp = F1[0] * F1[0] + F1[1] * F1[1] + r[0] * F2[0] + r[1] * F2[1];
        if (!(gp > 0.0))
            gp = F1[0] * F1[0] + F1[1] * F1[1];
        const double un = fmin(hi, fmax(lo, u - g / gp));
        if (un == u && un != 0.0)
            break;
        u = un;
    }
    if (u <= 0.0 || u >= tmax || ko_spline_eval_inline(h->fem, u, F, F1, NULL))
        return 1;
    *d = ((q[0] - F[0]) * -F1[1] + (q[1] - F[1]) * F1[0]) / ko_norm2(F1);
    return 0;
}

/* Signed distance of q (femoral frame) from the femoral surface, positive
 * on the patella's side (the femur's left normal), at its closest point:
 * the nearest sample first (a global search: a local projection is
 * misled by the surface's concave stretches), then Newton on the spline
 * parameter within a sample interval of it.  Returns 0, or 1 when the
 * closest point is an end of the surface (no verdict beyond an end). */
static int femoral_distance(const hinged *h, const double *q, int *hint,
                            double *d)
{
    double d2;
    const int best = femoral_nearest(h, q, hint, &d2);
    const double da = tangent_distance(h, q, best);
    if (da > PEN_CLEAR) {
        *d = da;
        return 0;
    }
    return femoral_refine(h, q, best, d);
}

/* q (femoral frame) of the patellar point P (patellar frame). */
static void patellar_to_femoral(const hinged *h, const double *x, double ct,
                                double st, double ca, double sa,
                                const double *P, double *q)
{
    double w[2];
    ko_rot(ca, sa, P, w);
    w[0] += x[KO_HX_TX] - h->p.hinge[0];
    w[1] += x[KO_HX_TY] - h->p.hinge[1];
    q[0] = ct * w[0] - st * w[1]; /* R(theta)^T w (see ko_rot) */
    q[1] = st * w[0] + ct * w[1];
}

/* Depth (cm, > 0 inside) of the patellar point at parameter t, or -HUGE_VAL
 * where there is no verdict. */
static double depth_at(const hinged *h, const double *x, double ct, double st,
                       double ca, double sa, double t, int *hint)
{
    double P[2], q[2], d;
    if (ko_spline_eval_inline(h->pat, t, P, NULL, NULL) != KO_OK)
        return -HUGE_VAL;
    patellar_to_femoral(h, x, ct, st, ca, sa, P, q);
    return femoral_distance(h, q, hint, &d) == 0 ? -d : -HUGE_VAL;
}

/*
 * For u within a sample interval of femoral sample j (|u - u_j| <= h,
 * h = 1 / PEN_PER_F, as femoral_refine's u), bounds on how far the tangent
 * at F(u) can be from sample j's: *turn on the angle between the normals
 * (rad), *sag on the distance of F_j from the tangent at F(u) (cm).  On a
 * sample interval [u_m, u_m + h], inside one cubic segment, F'' is linear,
 * so |F''| <= K2 = the larger of its ends' norms, and |F'| >= min of its
 * ends' - K2 h / 2.  The normal turns by at most h K2 / min |F'| (dphi/du
 * <= |F''| / |F'|); (F_j - F(u)) . n(u), a Taylor remainder, is at most
 * K2 h^2 / 2.  At a knot an end's values are the next segment's, which the
 * C2 spline matches up to rounding: K2 is inflated by 1e-6 relative and
 * 1e-9 absolute for that, the bounds by as much again.  Returns 0, or 1
 * when there is no bound (|F'| may vanish, a value is not finite).
 */
static int tangent_bound(const hinged *h, int j, double *turn, double *sag)
{
    const double hh = 1.0 / PEN_PER_F, tmax = ko_spline_tmax(h->fem);
    double g[3], f2q[3];
    const int m0 = j > 0 ? -1 : 0, m1 = j + 1 < h->nfs ? 1 : 0;
    for (int m = m0; m <= m1; m++) {
        double F[2], F1[2], F2[2];
        const double u = (j + m) * hh;
        if (ko_spline_eval_inline(h->fem, u < tmax ? u : tmax, F, F1, F2))
            return 1;
        g[m + 1] = ko_norm2(F1);
        f2q[m + 1] = F2[0] * F2[0] + F2[1] * F2[1];
    }
    double k2 = 0.0, k1 = HUGE_VAL;
    for (int m = m0; m < m1; m++) { /* the intervals [j + m, j + m + 1] */
        const double a = f2q[m + 1] > f2q[m + 2] ? f2q[m + 1] : f2q[m + 2];
        const double gm = g[m + 1] < g[m + 2] ? g[m + 1] : g[m + 2];
        const double k2m = sqrt(a) * (1.0 + 1e-6) + 1e-9;
        const double k1m = (gm - 0.5 * k2m * hh) * (1.0 - 1e-6);
        if (!(k1m > 0.0 && k2m < HUGE_VAL)) /* also a NaN */
            return 1;
        k2 = k2m > k2 ? k2m : k2;
        k1 = k1m < k1 ? k1m : k1;
    }
    if (!(k1 < HUGE_VAL)) /* a surface of one sample */
        return 1;
    *turn = hh * k2 / k1 * (1.0 + 1e-6) + 1e-12;
    *sag = 0.5 * k2 * hh * hh * (1.0 + 1e-6) + 1e-9;
    return 0;
}

/* The deepest point of the patellar surface on the femur's bone side:
 * sampled 4 times a control interval, the deepest sample refined by a
 * parabola through it and its neighbours.
 *
 * A sample's depth is minus its distance from the femoral surface: minus
 * the distance from the nearest femoral sample's tangent when that is
 * above PEN_CLEAR, else minus the distance Newton finds within a sample
 * interval of it (femoral_distance).  Only the deepest sample and its two
 * neighbours enter the result, so the Newton refinement of the others is
 * put off while a bound shows they cannot be the deepest: for u within a
 * sample interval of femoral sample j, the distance from the tangent at
 * F(u) is at least da - |q - F_j| turn_j - sag_j (tangent_bound, with a
 * margin for rounding),
 * so a sample whose bound is below the deepest depth known is never the
 * deepest.  The result is the one refining every sample gives, bit for
 * bit (tests/test_overlap.c keeps that algorithm and compares). */
enum { PEN_MAXP = (KO_MAX_SPLINE_POINTS - 1) * PEN_PER_P + 1 };

static double penetration(const void *self, const ko_frame_ctx *ctx,
                          const double *x)
{
    const hinged *h = self;
    const double ca = cos(x[KO_HX_ALPHA] * DEG), sa = sin(x[KO_HX_ALPHA] * DEG);
    const double ct = ctx->c[C_COS], st = ctx->c[C_SIN];
    const double hs = 1.0 / PEN_PER_P;
    const int n = h->nps;
    double q[PEN_MAXP][2], val[PEN_MAXP];
    int near[PEN_MAXP];
    unsigned char open[PEN_MAXP]; /* val is only an upper bound */
    double top = -HUGE_VAL;       /* the deepest exact depth so far */
    int hint = -1, nopen = 0;

    for (int k = 0; k < n; k++) {
        double d2, d;
        patellar_to_femoral(h, x, ct, st, ca, sa, h->ps + 2 * k, q[k]);
        const int j = femoral_nearest(h, q[k], &hint, &d2);
        const double da = tangent_distance(h, q[k], j);
        near[k] = j;
        open[k] = 0;
        if (da > PEN_CLEAR) {
            val[k] = -da;
        } else {
            double turn, sag;
            const double lb = tangent_bound(h, j, &turn, &sag)
                                  ? -HUGE_VAL
                                  : da - sqrt(d2) * turn - sag;
            if (lb > 0.0) {
                val[k] = -lb;
                open[k] = 1;
                nopen++;
                continue;
            }
            val[k] = femoral_refine(h, q[k], j, &d) == 0 ? -d : -HUGE_VAL;
        }
        if (val[k] > top)
            top = val[k];
    }
    /* refine the open samples whose bound reaches the deepest exact depth,
     * highest bound first, until none does */
    while (nopen > 0) {
        int kb = -1;
        for (int k = 0; k < n; k++)
            if (open[k] && (kb < 0 || val[k] > val[kb]))
                kb = k;
        if (val[kb] < top)
            break;
        double d;
        open[kb] = 0;
        nopen--;
        val[kb] = femoral_refine(h, q[kb], near[kb], &d) == 0 ? -d : -HUGE_VAL;
        if (val[kb] > top)
            top = val[kb];
    }
    /* the first sample at the deepest depth (none when every depth is
     * -HUGE_VAL or NaN), as a scan keeping the first strict maximum finds */
    int best = -1;
    for (int k = 0; k < n && top > -HUGE_VAL; k++)
        if (!open[k] && val[k] == top) {
            best = k;
            break;
        }
    double worst = top;
    if (best > 0 && best + 1 < n) {
        for (int k = best - 1; k <= best + 1; k += 2)
            if (open[k]) {
                double d;
                open[k] = 0;
                val[k] = femoral_refine(h, q[k], near[k], &d) == 0 ? -d : -HUGE_VAL;
            }
        const double dm = val[best - 1], dp = val[best + 1];
        if (dm > -HUGE_VAL && dp > -HUGE_VAL) {
            const double den = dm - 2.0 * worst + dp;
            if (den < 0.0) {
                double off = 0.5 * (dm - dp) / den; /* in samples, |off| <= 1/2 */
                int hbest = near[best];
                double dr = depth_at(h, x, ct, st, ca, sa, (best + off) * hs, &hbest);
                worst = fmax(worst, dr);
            }
        }
    }
    return worst > 0.0 ? worst : 0.0;
}

const ko_model_class ko_model_class_hinged = {
    .name = "hinged",
    .title = "hinged total knee replacement (thesis sec. 3.2)",
    .nx = KO_HINGED_NX,
    .x_names = x_names,
    .x_units = x_units,
    .nout = KO_HINGED_NOUT,
    .nout_lead = 3,
    .out_names = out_names,
    .out_units = out_units,
    .params_size = sizeof(ko_hinged_params),
    .params = param_table,
    .nparams = sizeof param_table / sizeof param_table[0],
    .params_default = params_default,
    .create = create,
    .destroy = destroy,
    .defaults = defaults,
    .bounds = bounds,
    .bound_reason = bound_reason,
    .fq_ref = 1000.0, /* the thesis's load, for which the weights are set */
    .frame = frame,
    .residual = residual,
    .check = check,
    .outputs = outputs,
    .penetration = penetration,
};

const ko_model_class *ko_hinged_class(void)
{
    return &ko_model_class_hinged;
}

/* ------------------------------------------------------------ drawing */

int ko_hinged_pose_of(const ko_model *m, double theta, double fq,
                      const double *x, ko_hinged_pose *pose)
{
    if (!m || m->cls != &ko_model_class_hinged || !x || !pose)
        return KO_ERR_ARG;
    for (int i = 0; i < KO_HINGED_NX; i++)
        if (!isfinite(x[i]))
            return KO_ERR_ARG;
    if (!isfinite(theta) || !isfinite(fq))
        return KO_ERR_ARG;
    const hinged *h = m->self;
    const ko_hinged_params *p = &h->p;
    const double ct = cos(theta * DEG), st = sin(theta * DEG);
    const double ca = cos(x[KO_HX_ALPHA] * DEG), sa = sin(x[KO_HX_ALPHA] * DEG);
    const double T[2] = {x[KO_HX_TX], x[KO_HX_TY]};
    double P[2], P1[2], F[2], v[2];
    if (ko_spline_eval(h->pat, x[KO_HX_TP], P, P1, NULL) != KO_OK ||
        ko_spline_eval(h->fem, x[KO_HX_TF], F, NULL, NULL) != KO_OK)
        return KO_ERR_ARG;
    memset(pose, 0, sizeof *pose);
    pose->femur_angle = theta;
    pose->femur_origin[0] = p->hinge[0];
    pose->femur_origin[1] = p->hinge[1];
    pose->patella_angle = x[KO_HX_ALPHA];
    pose->patella_origin[0] = T[0];
    pose->patella_origin[1] = T[1];
    /* femoral body -> tibial: R(theta) q + hinge; patellar: R(alpha) q + T */
    ko_rot(ct, st, p->quad_origin, v);
    pose->quad[0][0] = v[0] + p->hinge[0];
    pose->quad[0][1] = v[1] + p->hinge[1];
    ko_rot(ca, sa, p->quad_insertion, v);
    pose->quad[1][0] = v[0] + T[0];
    pose->quad[1][1] = v[1] + T[1];
    ko_rot(ca, sa, p->lig_origin, v);
    pose->lig[0][0] = v[0] + T[0];
    pose->lig[0][1] = v[1] + T[1];
    pose->lig[1][0] = p->lig_insertion[0];
    pose->lig[1][1] = p->lig_insertion[1];
    ko_rot(ct, st, F, v);
    pose->contact[0] = v[0] + p->hinge[0];
    pose->contact[1] = v[1] + p->hinge[1];
    ko_rot(ca, sa, P, v);
    pose->contact_patella[0] = v[0] + T[0];
    pose->contact_patella[1] = v[1] + T[1];
    /* the forces as the residual's force rows have them */
    const double vq[2] = {pose->quad[0][0] - pose->quad[1][0],
                          pose->quad[0][1] - pose->quad[1][1]};
    const double vl[2] = {pose->lig[1][0] - pose->lig[0][0],
                          pose->lig[1][1] - pose->lig[0][1]};
    double dp[2];
    ko_rot(ca, sa, P1, dp);
    const double Lq = ko_norm2(vq), Ll = ko_norm2(vl), gp = ko_norm2(dp);
    if (!(Lq > 0.0) || !(Ll > 0.0) || !(gp > 0.0))
        return KO_ERR_ARG;
    for (int k = 0; k < 2; k++) {
        pose->Fq[k] = fq * vq[k] / Lq;
        pose->Fpl[k] = x[KO_HX_FPL] * vl[k] / Ll;
    }
    /* inward normal n = (-u1, u0) of the patella's unit tangent u */
    pose->Fr[0] = x[KO_HX_FR] * (-dp[1] / gp);
    pose->Fr[1] = x[KO_HX_FR] * (dp[0] / gp);
    return KO_OK;
}

int ko_hinged_surface(const ko_model *m, int which, size_t n, double *xy)
{
    if (!m || m->cls != &ko_model_class_hinged || n < 2 || !xy ||
        (which != 0 && which != 1))
        return KO_ERR_ARG;
    const hinged *h = m->self;
    const ko_spline *s = which == 0 ? h->fem : h->pat;
    const double tmax = ko_spline_tmax(s);
    for (size_t k = 0; k < n; k++) {
        double t = tmax * (double)k / (double)(n - 1);
        if (k == n - 1)
            t = tmax;
        if (ko_spline_eval(s, t, xy + 2 * k, NULL, NULL) != KO_OK)
            return KO_ERR_ARG;
    }
    return KO_OK;
}
