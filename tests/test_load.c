/*
 * test_load.c - load modes (issue 10 part 5): the measured table of Fq
 * against flexion, the virtual Oxford rig, their problem-file keys and
 * the claim that a sweep solved at one load gives any other by scaling.
 *
 * Tolerances:
 *   - interpolation of a hand-made table: exact values chosen so that
 *     every interpolant is a short binary fraction, compared to 1e-15;
 *   - the rig's balance, 1e-9 relative (the figure): the moment
 *     the rig's load makes about the knee is computed here from explicit
 *     hip, knee and ankle coordinates and the statics of the linkage
 *     (not the closed form of ko_rig_moment), the moment the model's
 *     patellar ligament makes about the hinge from the solved state and
 *     the attachment points (not the model's ma_pl output); both are
 *     rounding-level apart when the scaling is right; the statics'
 *     moment is checked against a second principle, virtual work on the
 *     hip's height (a central difference: 1e-7, worst seen 7e-10);
 *   - a frame under the rig solved directly at its Fq by Newton against
 *     the scaled frame: both satisfy max |w_i F_i| <= 1e-9 (the solver
 *     tolerance) with residual weights of 1 to 5000 on rows whose
 *     Jacobian is O(1) to O(Fq), so they agree to about 1e-9 absolute in
 *     the geometric unknowns and 1e-9 relative in the forces; asserted
 *     at 1e-7.
 */
#include <setjmp.h>
#include <stdarg.h>
#include <stddef.h>
#include <stdint.h>
#include <cmocka.h>

#include <math.h>

#include "kneeopt/hinged.h"
#include "kneeopt/load.h"
#include "kneeopt/problem.h"
#include "kneeopt/solver.h"
#include "kneeopt/status.h"
#include "solve/frame_columns.h"
#include "support/cli_run.h"

#define DEG (3.14159265358979323846 / 180.0)

static char tmpdir[256];

static int setup(void **state)
{
    (void)state;
    make_tmpdir(tmpdir, sizeof tmpdir);
    return tmpdir[0] ? 0 : -1;
}

static int teardown(void **state)
{
    (void)state;
    return remove_tmpdir(tmpdir);
}

static const char *tmp_path(const char *name)
{
    static char path[8][400];
    static int i;
    i = (i + 1) % 8;
    snprintf(path[i], sizeof path[i], "%s/%s", tmpdir, name);
    return path[i];
}

static ko_problem *load_text(const char *name, const char *text)
{
    char err[1024] = "";
    const char *path = tmp_path(name);
    write_file(path, text);
    ko_problem *p = NULL;
    int st = ko_problem_load(path, NULL, 0, &p, err, sizeof err);
    if (st != KO_OK)
        fprintf(stderr, "%s\n", err);
    assert_int_equal(st, KO_OK);
    return p;
}

/* The problem's sweep under its load: solved, then ko_load_apply. */
static ko_frame *sweep(const ko_problem *p, ko_sweep_stats *st)
{
    ko_model *m = NULL;
    char err[512];
    assert_int_equal(ko_problem_model(p, &m, err, sizeof err), KO_OK);
    ko_frame *fr = malloc(p->nframes * sizeof *fr);
    assert_int_equal(ko_sweep_run(m, p->theta, NULL, p->fq, p->nframes, p->x0,
                                  p->weights, &p->solver, fr, st),
                     KO_OK);
    assert_int_equal(ko_load_apply(&p->load, p->cls, fr, p->nframes,
                                   p->solver.stop_on_failure, st),
                     KO_OK);
    ko_model_destroy(m);
    return fr;
}

/* ---------------------------------------------------------- the table */

static void fq_table_interpolates_linearly(void **state)
{
    (void)state;
    ko_fq_table t = {0};
    char err[200];
    const double th[4] = {0, 30, 60, 90}, fq[4] = {100, 400, 250, 1000};
    assert_int_equal(ko_fq_table_set(&t, th, fq, 4, err, sizeof err), KO_OK);
    /* values by hand: the rows, then the middle and a quarter of spans */
    const double at[7] = {0, 15, 30, 45, 67.5, 90, 82.5};
    const double want[7] = {100, 250, 400, 325, 437.5, 1000, 812.5};
    for (int i = 0; i < 7; i++) {
        double v = NAN;
        assert_int_equal(ko_fq_table_eval(&t, at[i], &v), KO_OK);
        assert_true(fabs(v - want[i]) <= 1e-15 * want[i]);
    }
    double v;
    assert_int_equal(ko_fq_table_eval(&t, -0.001, &v), KO_ERR_RANGE);
    assert_int_equal(ko_fq_table_eval(&t, 90.001, &v), KO_ERR_RANGE);
    assert_int_equal(ko_fq_table_eval(&t, NAN, &v), KO_ERR_RANGE);
    /* the contract a trial reader must meet */
    const double dup[3] = {0, 10, 10}, neg[3] = {1, -1, 2},
                 bad[3] = {0, NAN, 2};
    assert_int_equal(ko_fq_table_set(&t, dup, fq, 3, err, sizeof err),
                     KO_ERR_INPUT);
    assert_non_null(strstr(err, "row 2"));
    assert_int_equal(t.n, 0); /* emptied on failure */
    assert_int_equal(ko_fq_table_set(&t, th, neg, 3, err, sizeof err),
                     KO_ERR_INPUT);
    assert_int_equal(ko_fq_table_set(&t, bad, fq, 3, err, sizeof err),
                     KO_ERR_NONFINITE);
    assert_int_equal(ko_fq_table_set(&t, th, fq, 1, err, sizeof err),
                     KO_ERR_INPUT);
    assert_int_equal(ko_fq_table_eval(&t, 10, &v), KO_ERR_RANGE);
    ko_fq_table_clear(&t);
}

static const char measured_problem[] =
    "base: " KO_SOURCE_DIR "/problems/hinged_thesis.yaml\n"
    "flexion: {start: 0, stop: 90, step: 5}\n"
    "load: {mode: measured, table: fq.csv}\n";

/* A table in rad and kN, extra columns and comments: the sweep's Fq is
 * the hand-computed interpolant, and every force is the constant-load
 * sweep's times Fq / 1000 N (both solved at the model's 1000 N). */
static void measured_mode_scales_the_constant_sweep(void **state)
{
    (void)state;
    char csv[512];
    /* flexion 0, 45, 90 deg as radians; Fq 0.2, 0.6, 1.4 kN */
    snprintf(csv, sizeof csv,
             "\xEF\xBB\xBF# hand-made, with a byte-order mark\r\n"
             "time (s), flexion [rad], PF (N), Fq (kN)\r\n"
             "0, %.17g, 1, 0.2\r\n"
             "1, %.17g, 2, 0.6\r\n"
             "2, %.17g, 3, 1.4\r\n",
             0.0, 45.0 * DEG, 90.0 * DEG);
    write_file(tmp_path("fq.csv"), csv);
    ko_problem *p = load_text("measured.yaml", measured_problem);
    assert_int_equal(p->load.mode, KO_LOAD_MEASURED);
    assert_int_equal((int)p->load.table.n, 3);
    ko_problem *c = load_text(
        "constant.yaml", "base: " KO_SOURCE_DIR "/problems/hinged_thesis.yaml\n"
                         "flexion: {start: 0, stop: 90, step: 5}\n");
    ko_sweep_stats s1, s2;
    ko_frame *fm = sweep(p, &s1), *fc = sweep(c, &s2);
    assert_int_equal((int)s1.nconverged, (int)p->nframes);
    const int cfq = ko_frames_column(p->cls, "Fq") - KO_MAX_X;
    for (size_t k = 0; k < p->nframes; k++) {
        double th = p->theta[k];
        /* 200 N + (400 N / 45 deg) * theta below 45, then 800 N / 45 deg;
         * rad -> deg rounds, so 1e-12 */
        double want = th <= 45 ? 200 + 400 * th / 45 : 600 + 800 * (th - 45) / 45;
        assert_true(fabs(fm[k].fq - want) <= 1e-12 * want);
        assert_true(fm[k].out[cfq] == fm[k].fq);
        double sc = fm[k].fq / fc[k].fq;
        for (int i = 0; i < p->cls->nx; i++) {
            double a = fm[k].x[i], b = fc[k].x[i];
            double want_i = ko_unit_is_force(p->cls->x_units[i]) ? b * sc : b;
            assert_true(fabs(a - want_i) <= 1e-14 * fabs(want_i) + 1e-300);
        }
    }
    free(fm), free(fc);
    ko_problem_destroy(p);
    ko_problem_destroy(c);
}

/* ------------------------------------------------------------ the rig */

static const char rig_problem[] =
    "base: " KO_SOURCE_DIR "/problems/hinged_thesis.yaml\n"
    "flexion: {start: 0, stop: 90, step: 1}\n"
    "load:\n"
    "  mode: rig\n"
    "  rig: {load: 250, thigh: 42, shank: 38, hip_offset: 6}\n";

/* The rig's moment about the knee from explicit coordinates.  The leg
 * built in a frame at the knee: shank K -> A straight down, thigh K -> H
 * at 180 deg - theta from it; then turned about A until H lies on the
 * vertical guide x = e (ankle A at the origin).  Statics: the whole leg
 * takes the load W down at H, a horizontal guide force Hx at H and the
 * ankle force at A; its moment about A vanishes, e * (-W) - y_H * Hx = 0,
 * so Hx = -e W / y_H and the ankle pushes (-Hx, W).  The shank then
 * balances that ankle force's moment about K with the knee's. */
static double rig_moment_by_statics(double W, double lt, double ls, double e,
                                    double theta)
{
    const double t = theta * DEG;
    const double Kl[2] = {0, 0}, Al[2] = {0, -ls};
    const double Hl[2] = {-lt * sin(t), lt * cos(t)};
    /* H - A, and the turn that makes its angle from the vertical
     * asin(e / |HA|) */
    const double v[2] = {Hl[0] - Al[0], Hl[1] - Al[1]};
    const double ha = hypot(v[0], v[1]);
    const double turn = asin(e / ha) - atan2(v[0], v[1]);
    const double c = cos(turn), s = sin(turn);
    /* x' = R x about A, R turning clockwise by `turn` (angles from the
     * vertical grow clockwise): (c x + s y, -s x + c y) */
#define TURN(P, out)                                                           \
    do {                                                                       \
        double dx_ = (P)[0] - Al[0], dy_ = (P)[1] - Al[1];                     \
        (out)[0] = c * dx_ + s * dy_;                                          \
        (out)[1] = -s * dx_ + c * dy_;                                         \
    } while (0)
    double H[2], K[2];
    TURN(Hl, H);
    TURN(Kl, K);
#undef TURN
    assert_true(fabs(H[0] - e) <= 1e-12 * ha); /* on the guide */
    const double yh = H[1];
    const double Fa[2] = {e * W / yh, W}; /* on the leg at the ankle */
    const double r[2] = {-K[0], -K[1]};   /* K -> A */
    return fabs(r[0] * Fa[1] - r[1] * Fa[0]);
}

/* The rig's moment by virtual work, a second principle beside the
 * statics above: the rig is one degree of freedom, and when the knee
 * flexes by d(theta) the load W (down) does work W * (-dy_H), which the
 * knee's flexion moment takes: M = -W dy_H / d(theta) (theta in rad).
 * y_H from explicit coordinates (thigh and shank as vectors, hip and
 * ankle apart by |H - A|, the hip on its guide e from the ankle), its
 * derivative by a central difference with h = 1e-3 deg: truncation
 * h^2 y''' / (6 y') about 1e-11 relative, rounding about 1e-16 y_H / (h
 * y') <= 1e-9 from 1 deg on; asserted at 1e-7. */
static double rig_moment_by_virtual_work(double W, double lt, double ls,
                                         double e, double theta)
{
    double y[2];
    const double h = 1e-3;
    for (int i = 0; i < 2; i++) {
        const double t = (theta + (i ? h : -h)) * DEG;
        const double Hl[2] = {-lt * sin(t), lt * cos(t)}, Al[2] = {0, -ls};
        const double ha = hypot(Hl[0] - Al[0], Hl[1] - Al[1]);
        y[i] = sqrt(ha * ha - e * e);
    }
    return -W * (y[1] - y[0]) / (2.0 * h * DEG);
}

/* The patellar ligament's moment about the hinge from a hinged state:
 * Fpl times the hinge's distance from the ligament's line, its ends the
 * insertion on the tibia and the origin on the patella (patellar frame
 * rotated by alpha, R(a) p = (c p0 + s p1, -s p0 + c p1), then moved by
 * (tx, ty)). */
static double ligament_moment(const ko_hinged_params *hp, const double *x)
{
    double c = cos(x[KO_HX_ALPHA] * DEG), s = sin(x[KO_HX_ALPHA] * DEG);
    const double *o = hp->lig_origin, *ins = hp->lig_insertion;
    double B[2] = {c * o[0] + s * o[1] + x[KO_HX_TX],
                   -s * o[0] + c * o[1] + x[KO_HX_TY]};
    double u[2] = {B[0] - ins[0], B[1] - ins[1]};
    double q[2] = {hp->hinge[0] - ins[0], hp->hinge[1] - ins[1]};
    double d = fabs(q[0] * u[1] - q[1] * u[0]) / hypot(u[0], u[1]);
    return x[KO_HX_FPL] * d;
}

static void rig_balances_the_external_moment_at_every_frame(void **state)
{
    (void)state;
    ko_problem *p = load_text("rig.yaml", rig_problem);
    assert_int_equal(p->load.mode, KO_LOAD_RIG);
    const ko_hinged_params *hp = p->params;
    ko_sweep_stats st;
    ko_frame *fr = sweep(p, &st);
    assert_int_equal((int)st.nconverged, (int)p->nframes);
    double worst = 0.0, worst_vw = 0.0;
    for (size_t k = 0; k < p->nframes; k++) {
        double ext = rig_moment_by_statics(250, 42, 38, 6, p->theta[k]);
        double in = ligament_moment(hp, fr[k].x);
        assert_true(isfinite(in));
        /* at 0 deg the rig needs no quadriceps: both exactly 0 */
        if (p->theta[k] == 0.0) {
            assert_true(ext < 1e-9);
            assert_true(fr[k].fq == 0.0 && in == 0.0);
            continue;
        }
        double rel = fabs(in - ext) / ext;
        worst = fmax(worst, rel);
        assert_true(rel <= 1e-9);
        /* virtual work says the same */
        double vw = rig_moment_by_virtual_work(250, 42, 38, 6, p->theta[k]);
        worst_vw = fmax(worst_vw, fabs(vw - ext) / ext);
        assert_true(fabs(vw - ext) <= 1e-7 * ext);
        /* and the closed form agrees with the statics */
        double m;
        assert_int_equal(ko_rig_moment(&p->load.rig, p->theta[k], &m), KO_OK);
        assert_true(fabs(m - ext) <= 1e-12 * ext);
    }
    print_message("rig balance: worst relative difference %.2e over %zu "
                  "frames; statics against virtual work %.2e\n",
                  worst, p->nframes, worst_vw);
    free(fr);
    ko_problem_destroy(p);
}

/* The claim behind the rig: forces are linear in Fq, so the scaled frame
 * is the frame solved at Fq.  Newton from a disturbed start, at the
 * frame's own Fq, lands on it. */
static void rig_frames_equal_direct_solves_at_their_load(void **state)
{
    (void)state;
    ko_problem *p = load_text("rig2.yaml", rig_problem);
    ko_sweep_stats st;
    ko_frame *fr = sweep(p, &st);
    ko_model *m = NULL;
    char err[512];
    assert_int_equal(ko_problem_model(p, &m, err, sizeof err), KO_OK);
    double lb[KO_MAX_X], ub[KO_MAX_X];
    m->cls->bounds(m->self, lb, ub);
    const int nx = p->cls->nx;
    int checked = 0;
    for (size_t k = 5; k < p->nframes; k += 17) {
        double x[KO_MAX_X];
        for (int i = 0; i < nx; i++)
            x[i] = ko_unit_is_force(p->cls->x_units[i])
                       ? fr[k].x[i] * 1.02
                       : fr[k].x[i] + 1e-3;
        ko_solve_info info;
        assert_int_equal(ko_newton_solve(m, fr[k].theta, fr[k].fq, p->weights,
                                         lb, ub, x, &p->solver, &info),
                         KO_OK);
        assert_true(info.converged);
        for (int i = 0; i < nx; i++) {
            double a = x[i], b = fr[k].x[i];
            if (ko_unit_is_force(p->cls->x_units[i]))
                assert_true(fabs(a - b) <= 1e-7 * fabs(b));
            else
                assert_true(fabs(a - b) <= 1e-7);
        }
        /* and the scaled state is a root at that load itself */
        double f[KO_MAX_X];
        assert_int_equal(
            ko_model_residual(m, fr[k].theta, fr[k].fq, fr[k].x, f, NULL), 0);
        for (int i = 0; i < nx; i++)
            assert_true(fabs(p->weights[i] * f[i]) <=
                        p->solver.ftol * fr[k].fq / p->cls->fq_ref * 1.0001 +
                            1e-12);
        checked++;
    }
    assert_true(checked >= 5);
    ko_model_destroy(m);
    free(fr);
    ko_problem_destroy(p);
}

/* A frame whose ma_eff is not > 0 cannot be balanced: it fails with
 * no_extension_moment, the frames after it are not reached when the
 * sweep stops on failure (a design search), and the totals follow. */
static void rig_frame_without_extension_moment_fails(void **state)
{
    (void)state;
    ko_problem *p = load_text("rig4.yaml", rig_problem);
    ko_sweep_stats st;
    ko_frame *fr = sweep(p, &st);
    ko_model *m = NULL;
    char err[512];
    assert_int_equal(ko_problem_model(p, &m, err, sizeof err), KO_OK);
    /* solved again at the constant load, with one frame's moment arm
     * made negative by hand */
    assert_int_equal(ko_sweep_run(m, p->theta, NULL, p->fq, p->nframes, p->x0,
                                  p->weights, &p->solver, fr, &st),
                     KO_OK);
    const int cma = ko_frames_column(p->cls, "ma_eff") - KO_MAX_X;
    fr[40].out[cma] = -0.1;
    ko_frame keep = fr[39];
    assert_int_equal(ko_load_apply(&p->load, p->cls, fr, p->nframes, 1, &st),
                     KO_OK);
    assert_int_equal((int)st.nconverged, 40);
    assert_int_equal((int)st.first_failed, 40);
    assert_false(fr[40].converged);
    assert_string_equal(ko_reason_token(fr[40].reason), "no_extension_moment");
    for (size_t k = 41; k < p->nframes; k++) {
        assert_false(fr[k].converged);
        assert_int_equal(fr[k].reason, KO_REASON_NOT_REACHED);
    }
    /* the frames before it carry the rig's load */
    assert_true(fr[39].fq > 0 && fr[39].fq != keep.fq);
    /* not stopping: only that frame fails */
    assert_int_equal(ko_sweep_run(m, p->theta, NULL, p->fq, p->nframes, p->x0,
                                  p->weights, &p->solver, fr, &st),
                     KO_OK);
    fr[40].out[cma] = NAN;
    assert_int_equal(ko_load_apply(&p->load, p->cls, fr, p->nframes, 0, &st),
                     KO_OK);
    assert_int_equal((int)st.nconverged, (int)p->nframes - 1);
    assert_false(fr[40].converged);
    assert_true(fr[41].converged);
    ko_model_destroy(m);
    free(fr);
    ko_problem_destroy(p);
}

/* ko_load_fq at the ends of the rig's range: a straight leg needs no
 * quadriceps force whatever the moment arm (the rig's moment is exactly
 * 0: sin(0) = 0), hyperextension is refused (a negative moment would
 * need a pushing quadriceps), and a frame with a moment to hold but no
 * extending moment arm cannot be balanced. */
static void rig_fq_at_zero_and_negative_flexion(void **state)
{
    (void)state;
    ko_load ld = {.mode = KO_LOAD_RIG,
                  .rig = {.load = 200, .thigh = 42, .shank = 40}};
    double fq = NAN;
    assert_int_equal(ko_load_fq(&ld, 0.0, 5.0, &fq), KO_OK);
    assert_true(fq == 0.0);
    fq = NAN;
    assert_int_equal(ko_load_fq(&ld, 0.0, -0.5, &fq), KO_OK);
    assert_true(fq == 0.0);
    assert_int_equal(ko_load_fq(&ld, 0.0, NAN, &fq), 1);
    assert_int_equal(ko_load_fq(&ld, -5.0, 5.0, &fq), KO_ERR_RANGE);
    assert_int_equal(ko_load_fq(&ld, 30.0, -0.5, &fq), 1);
    assert_int_equal(ko_load_fq(&ld, 30.0, 0.0, &fq), 1);
    /* 30 deg, hip above the ankle: W Lt Ls sin / sqrt(Lt^2 + Ls^2 + 2 Lt
     * Ls cos), by hand: 200*42*40*0.5 / sqrt(1764+1600+3360*cos30) */
    assert_int_equal(ko_load_fq(&ld, 30.0, 5.0, &fq), KO_OK);
    const double want = 168000.0 / sqrt(3364.0 + 3360.0 * sqrt(3.0) / 2.0) / 5.0;
    assert_true(fabs(fq - want) <= 1e-14 * want);
}

/* --set load.*: the rig is linear in its load, so twice the load is
 * twice every force; the geometry keys change the moment as the closed
 * form says. */
static void rig_keys_can_be_set_from_the_command_line(void **state)
{
    (void)state;
    const char *path = tmp_path("rig3.yaml");
    write_file(path, rig_problem);
    char err[1024];
    ko_problem *a = NULL, *b = NULL;
    const char *sets[2] = {"load.rig.load=500", "load.rig.hip_offset=0"};
    assert_int_equal(ko_problem_load(path, NULL, 0, &a, err, sizeof err),
                     KO_OK);
    assert_int_equal(ko_problem_load(path, sets, 1, &b, err, sizeof err),
                     KO_OK);
    assert_true(b->load.rig.load == 500);
    assert_true(a->hash != b->hash); /* a run record tells them apart */
    ko_sweep_stats st;
    ko_frame *fa = sweep(a, &st), *fb = sweep(b, &st);
    for (size_t k = 1; k < a->nframes; k++)
        assert_true(fabs(fb[k].fq - 2 * fa[k].fq) <= 1e-13 * fb[k].fq);
    free(fa), free(fb);
    ko_problem_destroy(b);
    assert_int_equal(ko_problem_load(path, sets + 1, 1, &b, err, sizeof err),
                     KO_OK);
    assert_true(b->load.rig.hip_offset == 0);
    ko_problem_destroy(b);
    /* quadriceps.force from the base file is unused; asked for on the
     * command line it would be ignored, so it is refused */
    const char *q[1] = {"quadriceps.force=500"};
    b = NULL;
    assert_int_equal(ko_problem_load(path, q, 1, &b, err, sizeof err),
                     KO_ERR_INPUT);
    assert_null(b);
    assert_non_null(strstr(err, "--set quadriceps.force: not the load"));
    b = NULL;
    /* the mode switched on the command line: the file's rig is left
     * unused (before, "load.rig: read only under load.mode: rig" refused
     * it, so a rig problem could not be run at constant load), and the
     * problem is the constant-load one at the base's quadriceps.force */
    const char *mc[2] = {"load.mode=constant", "load.rig.load=5"};
    assert_int_equal(ko_problem_load(path, mc, 1, &b, err, sizeof err),
                     KO_OK);
    assert_int_equal(b->load.mode, KO_LOAD_CONSTANT);
    ko_problem *c = NULL;
    const char *cpath = tmp_path("rig3_constant.yaml");
    write_file(cpath, "base: " KO_SOURCE_DIR "/problems/hinged_thesis.yaml\n"
                      "flexion: {start: 0, stop: 90, step: 1}\n");
    assert_int_equal(ko_problem_load(cpath, NULL, 0, &c, err, sizeof err),
                     KO_OK);
    assert_true(b->fq == c->fq);
    assert_true(b->hash == c->hash);
    const uint64_t chash = c->hash;
    ko_problem_destroy(c);
    ko_problem_destroy(b);
    b = NULL;
    /* ... but a rig key asked for with it would be ignored: refused */
    assert_int_equal(ko_problem_load(path, mc, 2, &b, err, sizeof err),
                     KO_ERR_INPUT);
    assert_non_null(strstr(err, "read only under load.mode: rig"));
    /* a file whose base has the rig chooses another mode the same way */
    const char *child = tmp_path("rig3_child.yaml");
    char text[600];
    snprintf(text, sizeof text, "base: %s\nload: {mode: constant}\n", path);
    write_file(child, text);
    assert_int_equal(ko_problem_load(child, NULL, 0, &b, err, sizeof err),
                     KO_OK);
    assert_int_equal(b->load.mode, KO_LOAD_CONSTANT);
    assert_true(b->hash == chash);
    ko_problem_destroy(b);
    b = NULL;
    ko_problem_destroy(a);
    ko_problem_destroy(b);
}

/* ------------------------------------------------------- bad input */

typedef struct bad_case {
    const char *csv;
    const char *where; /* "FILE:LINE" expected in the message */
    const char *what;  /* a phrase of it */
} bad_case;

static void bad_load_tables_exit_2_naming_file_and_line(void **state)
{
    (void)state;
    const bad_case cases[] = {
        {"theta (deg),Force (N)\n0,100\n90,200\n", "bad0.csv:1:",
         "no 'Fq' column"},
        {"theta (deg),Fq (lb)\n0,100\n90,200\n", "bad1.csv:1:",
         "unknown unit 'lb'"},
        {"theta,Fq (N)\n0,100\n90,200\n", "bad2.csv:1:", "has no unit"},
        {"theta (deg),Fq (N)\n0,100\n50,150\n50,160\n90,200\n", "bad3.csv:4:",
         "does not increase"},
        {"# a comment\ntheta (deg),Fq (N)\n0,100\n45,nan\n90,200\n",
         "bad4.csv:4:", "not a finite number"},
        {"", "bad5.csv:", "empty"},
        {"theta (deg),Fq (N)\n0,100\n", "bad6.csv:1:", "at least 2"},
        {"theta (deg),Fq (N)\n0,100\n90,abc\n", "bad7.csv:3:",
         "is not a number"},
        {"theta (deg),Fq (N)\n0,100\n90\n", "bad8.csv:3:", "the header has"},
        {"theta (deg),Fq (N)\n10,100\n90,200\n", "bad9.csv",
         "covers flexion 10 to 90"},
        {"theta (deg),Fq (kN)\n0,100\n90,1e10\n", "bad10.csv:3:",
         "expected at most 1e+12 N"},
        /* short of 90 deg by 1.5e-6 deg (1.5707963 rad = 89.99999846 deg): the message shows it (at 6 digits
         * it read "covers flexion 0 to 90 deg; the sweep runs from 0 to
         * 90 deg") */
        {"theta (rad),Fq (N)\n0,100\n1.5707963,200\n", "bad11.csv",
         "covers flexion 0 to 89.99999846"},
    };
    for (size_t i = 0; i < sizeof cases / sizeof cases[0]; i++) {
        char name[32], yaml[512];
        snprintf(name, sizeof name, "bad%zu.csv", i);
        write_file(tmp_path(name), cases[i].csv);
        snprintf(yaml, sizeof yaml,
                 "base: " KO_SOURCE_DIR "/problems/hinged_thesis.yaml\n"
                 "flexion: {start: 0, stop: 90, step: 5}\n"
                 "load: {mode: measured, table: %s}\n",
                 name);
        const char *pp = tmp_path("bad.yaml");
        write_file(pp, yaml);
        cli_result r = cli_run("sweep", pp, "-o", tmp_path("out.csv"), NULL);
        if (r.status != 2 || !strstr(r.err, cases[i].where) ||
            !strstr(r.err, cases[i].what))
            fprintf(stderr, "case %zu: status %d, stderr: %s", i, r.status,
                    r.err);
        assert_int_equal(r.status, 2);
        assert_non_null(strstr(r.err, cases[i].where));
        assert_non_null(strstr(r.err, cases[i].what));
        cli_free(&r);
    }
}

static void bad_load_sections_are_refused(void **state)
{
    (void)state;
    const char *base = "base: " KO_SOURCE_DIR "/problems/hinged_thesis.yaml\n";
    const struct {
        const char *body, *what;
    } cases[] = {
        {"load: {mode: squat}\n", "unknown load mode 'squat'"},
        {"load: {mode: rig}\n", "load.rig: missing key"},
        {"load: {mode: rig, rig: {load: 100, thigh: 40}}\n",
         "load.rig.shank: missing key"},
        {"load: {mode: rig, rig: {load: -1, thigh: 40, shank: 40}}\n",
         "load.rig.load"},
        {"load: {mode: rig, rig: {load: 1, thigh: 40, shank: 40, "
         "hip_offset: 70}}\n",
         "cannot reach its guide"},
        {"load: {mode: measured}\n", "load.table: missing key"},
        {"load: {mode: constant, rig: {load: 1, thigh: 4, shank: 4}}\n",
         "read only under load.mode: rig"},
        {"load: {mode: rig, rig: {load: 1, thigh: 40, shank: 40, lenght: 3}}\n",
         "unknown key"},
        {"load: {mode: rig, rig: {load: 1, thigh: 40, shank: 40}}\n"
         "study: {vary: [{key: quadriceps.force, values: [500, 1000]}]}\n",
         "quadriceps.force is not the load"},
        /* hyperextension: the rig's moment is negative, and so would be
         * the quadriceps force (the sweep gave Fq = -70 N, Fr = -17 N at
         * -5 deg, converged, before this was refused) */
        {"flexion: {start: -10, stop: 20, step: 5}\n"
         "load: {mode: rig, rig: {load: 200, thigh: 42, shank: 40}}\n",
         "flexion.start: -10 deg: under load.mode rig the flexion must be "
         ">= 0"},
    };
    for (size_t i = 0; i < sizeof cases / sizeof cases[0]; i++) {
        char yaml[1024], err[1024] = "";
        snprintf(yaml, sizeof yaml, "%s%s", base, cases[i].body);
        const char *pp = tmp_path("bad_section.yaml");
        write_file(pp, yaml);
        ko_problem *p = NULL;
        int st = ko_problem_load(pp, NULL, 0, &p, err, sizeof err);
        if (st == KO_OK || !strstr(err, cases[i].what) ||
            !strstr(err, "bad_section.yaml:"))
            fprintf(stderr, "case %zu: status %d: %s\n", i, st, err);
        assert_true(st != KO_OK);
        assert_null(p);
        assert_non_null(strstr(err, cases[i].what));
        assert_non_null(strstr(err, "bad_section.yaml:"));
    }
}

/* ---------------------------------------- unchanged without load: */

/* The fingerprint of the shipped design problem before load modes
 * existed (run.json of a search with the build before this change): a
 * problem without `load:` means what it meant, so --resume of an old
 * run still works. */
static void problems_without_load_keep_their_fingerprint(void **state)
{
    (void)state;
    char err[1024];
    ko_problem *p = NULL;
    assert_int_equal(ko_problem_load(KO_SOURCE_DIR "/problems/hinge_design.yaml",
                                     NULL, 0, &p, err, sizeof err),
                     KO_OK);
    assert_int_equal(p->load.mode, KO_LOAD_CONSTANT);
    assert_true(p->hash == 0x34cdb74028967436ull);
    ko_problem_destroy(p);
    /* load.mode: constant spelt out is the same problem */
    const char *sets[1] = {"load.mode=constant"};
    assert_int_equal(ko_problem_load(KO_SOURCE_DIR "/problems/hinge_design.yaml",
                                     sets, 1, &p, err, sizeof err),
                     KO_OK);
    assert_true(p->hash == 0x34cdb74028967436ull);
    ko_problem_destroy(p);
}

/* ------------------------------------------ rig evaluations, threads */

static void rig_search_is_the_same_on_1_and_2_threads(void **state)
{
    (void)state;
    const char *prob = KO_SOURCE_DIR "/problems/hinge_design_rig.yaml";
    char d1[400], d2[400];
    snprintf(d1, sizeof d1, "%s/t1", tmpdir);
    snprintf(d2, sizeof d2, "%s/t2", tmpdir);
    cli_result r1 = cli_run("optimize", prob, "-o", d1, "--budget", "48",
                            "--threads", "1", "-q", "--set",
                            "flexion.step=1", NULL);
    cli_result r2 = cli_run("optimize", prob, "-o", d2, "--budget", "48",
                            "--threads", "2", "-q", "--set",
                            "flexion.step=1", NULL);
    if (r1.status > 1 || r2.status > 1)
        fprintf(stderr, "%s\n%s\n", r1.err, r2.err);
    assert_true(r1.status <= 1 && r2.status <= 1);
    const char *files[] = {"evaluations.csv", "pareto.csv"};
    for (int f = 0; f < 2; f++) {
        char a[512], b[512];
        snprintf(a, sizeof a, "%s/%s", d1, files[f]);
        snprintf(b, sizeof b, "%s/%s", d2, files[f]);
        char *ta = slurp_file(a), *tb = slurp_file(b);
        assert_non_null(ta);
        assert_non_null(tb);
        assert_string_equal(ta, tb);
        /* the objectives are the rig's: the header names them, and the
         * rows hold feasible designs */
        assert_non_null(strstr(ta, "Fq_max"));
        if (f == 0)
            assert_non_null(strstr(ta, ",1,ok,"));
        free(ta), free(tb);
    }
    cli_free(&r1);
    cli_free(&r2);
}

int main(void)
{
    const struct CMUnitTest tests[] = {
        cmocka_unit_test(fq_table_interpolates_linearly),
        cmocka_unit_test(measured_mode_scales_the_constant_sweep),
        cmocka_unit_test(rig_balances_the_external_moment_at_every_frame),
        cmocka_unit_test(rig_frames_equal_direct_solves_at_their_load),
        cmocka_unit_test(rig_frame_without_extension_moment_fails),
        cmocka_unit_test(rig_fq_at_zero_and_negative_flexion),
        cmocka_unit_test(rig_keys_can_be_set_from_the_command_line),
        cmocka_unit_test(bad_load_tables_exit_2_naming_file_and_line),
        cmocka_unit_test(bad_load_sections_are_refused),
        cmocka_unit_test(problems_without_load_keep_their_fingerprint),
        cmocka_unit_test(rig_search_is_the_same_on_1_and_2_threads),
    };
    return cmocka_run_group_tests(tests, setup, teardown);
}
