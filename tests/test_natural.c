/*
 * test_natural.c - the natural knee model (thesis sec. 3.1, appendix
 * YZ_resid): analytic Jacobian against central differences, solved frames
 * against independent geometric and static facts, the two moment-arm
 * definitions, the contact table's range, parameter checks, and bad input
 * files (exit status 2, a message naming the file and the line).
 */
#include <setjmp.h>
#include <stdarg.h>
#include <stddef.h>
#include <stdint.h>
#include <cmocka.h>

#include "support/jacobian.h"

#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include "support/cli_run.h"

#include "kneeopt/hinged.h"
#include "kneeopt/natural.h"
#include "kneeopt/problem.h"
#include "kneeopt/solver.h"
#include "kneeopt/status.h"

#define KO_PI 3.14159265358979323846
#define DEGR (KO_PI / 180.0)
#define NOMINAL KO_SOURCE_DIR "/problems/natural_yz.yaml"
#define DEFAULT_TABLE KO_SOURCE_DIR "/problems/data/tf_contact_default.csv"
#define LINEAR_TABLE KO_SOURCE_DIR "/problems/data/tf_contact_linear.csv"
#define FIXTURES KO_SOURCE_DIR "/tests/data/natural"

enum { N = KO_NATURAL_NX };

static char tmpdir[256];
static char *nominal_text;

static int setup(void **state)
{
    (void)state;
    make_tmpdir(tmpdir, sizeof tmpdir);
    nominal_text = slurp_file(NOMINAL);
    return tmpdir[0] && nominal_text ? 0 : -1;
}

static int teardown(void **state)
{
    (void)state;
    free(nominal_text);
    return remove_tmpdir(tmpdir);
}

static ko_model *model_of(const ko_natural_params *p)
{
    ko_model *m = NULL;
    char err[256];
    int st = ko_model_create(ko_natural_class(), p, &m, err, sizeof err);
    if (st != KO_OK) {
        fprintf(stderr, "%s\n", err);
        fail();
    }
    return m;
}

static ko_model *nominal_model(void)
{
    ko_natural_params p;
    ko_natural_params_thesis(&p);
    return model_of(&p);
}

/* Deterministic pseudo-random numbers (xorshift), so that failures are
 * reproducible. */
static double urand(uint64_t *s)
{
    *s ^= *s << 13;
    *s ^= *s >> 7;
    *s ^= *s << 17;
    return (double)(*s >> 11) / 9007199254740992.0;
}

/* A sweep of n frames theta0, theta0 + step, ... from the model's own
 * defaults; frames must hold n. */
static void sweep(const ko_model *m, double theta0, double step, int n,
                  double fq, ko_frame *frames)
{
    double theta[128], w[N], x0[N];
    assert_true(n <= 128);
    for (int i = 0; i < n; i++)
        theta[i] = theta0 + step * i;
    m->cls->defaults(m->self, w, x0);
    assert_int_equal(
        ko_sweep_run(m, theta, NULL, fq, (size_t)n, x0, w, NULL, frames, NULL),
        KO_OK);
}


/* A random state of the box [lb, ub] into x, a force the box leaves
 * unbounded drawn from -500 to 1000 N (either sign). */
static void random_state(const double *lb, const double *ub, uint64_t *seed,
                         double *x)
{
    for (int i = 0; i < N; i++) {
        double lo = isfinite(lb[i]) ? lb[i] : -500.0;
        double hi = isfinite(ub[i]) ? ub[i] : 1000.0;
        x[i] = lo + (hi - lo) * urand(seed);
    }
}

static void natural_jacobian_matches_finite_differences(void **state)
{
    (void)state;
    ko_model *m = nominal_model();
    double lb[N], ub[N];
    m->cls->bounds(m->self, lb, ub);
    uint64_t seed = 0x2545F4914F6CDD1Dull;
    /* 1000 states spread over the whole box (forces of both signs, which
     * the box does not bound), flexion over the table's 0..120 deg. */
    for (int k = 0; k < 1000; k++) {
        double x[N];
        random_state(lb, ub, &seed, x);
        check_jacobian(m, 120.0 * urand(&seed), 1.0 + 999.0 * urand(&seed), x);
    }
    ko_model_destroy(m);
}

/* The residual writes every entry of the Jacobian (its structural zeros
 * one by one, not by a memset): the same bits into a buffer of NaNs as
 * into one of zeros, at random states of the Jacobian test's box. */
static void natural_jacobian_writes_every_entry(void **state)
{
    (void)state;
    ko_model *m = nominal_model();
    double lb[N], ub[N];
    m->cls->bounds(m->self, lb, ub);
    uint64_t seed = 0x9E3779B97F4A7C15ull;
    for (int k = 0; k < 100; k++) {
        double x[N], f[N], J0[N * N], Jn[N * N];
        random_state(lb, ub, &seed, x);
        const double theta = 120.0 * urand(&seed);
        for (int i = 0; i < N * N; i++) {
            J0[i] = 0.0;
            Jn[i] = NAN;
        }
        assert_int_equal(ko_model_residual(m, theta, 250.0, x, f, J0), 0);
        assert_int_equal(ko_model_residual(m, theta, 250.0, x, f, Jn), 0);
        assert_memory_equal(J0, Jn, sizeof J0);
    }
    ko_model_destroy(m);
}

static void
natural_jacobian_matches_finite_differences_on_the_solution_path(void **state)
{
    (void)state;
    /* The nominal knee and the Osgood-Schlatter corner (tubercle 1 cm,
     * ligament 7.2 cm), every frame of 0..90 deg. */
    ko_natural_params p;
    ko_natural_params_thesis(&p);
    for (int c = 0; c < 2; c++) {
        if (c == 1) {
            p.tubercle_length = 1.0;
            p.lig_length = 7.2;
        }
        ko_model *m = model_of(&p);
        ko_frame fr[91];
        sweep(m, 0.0, 1.0, 91, 250.0, fr);
        for (int i = 0; i < 91; i++) {
            assert_true(fr[i].converged);
            check_jacobian(m, fr[i].theta, 250.0, fr[i].x);
        }
        ko_model_destroy(m);
    }
}

static void natural_default_guess_converges_at_full_extension(void **state)
{
    (void)state;
    /* x0 = [100 250 2 0 0 270 180 0 0] assembles the first frame on the
     * anatomical branch: the patella in front of the femoral groove. */
    ko_model *m = nominal_model();
    ko_frame fr[1];
    sweep(m, 0.0, 1.0, 1, 250.0, fr);
    assert_true(fr[0].converged);
    assert_int_equal(fr[0].reason, KO_REASON_OK);
    assert_true(fr[0].x[KO_NX_PHI2] > 170.0 && fr[0].x[KO_NX_PHI2] < 190.0);
    assert_true(fr[0].x[KO_NX_PHI1] > 250.0 && fr[0].x[KO_NX_PHI1] < 270.0);
    assert_true(fr[0].x[KO_NX_FR] > 0.0 && fr[0].x[KO_NX_FPL] > 0.0);
    /* the PF contact is anterior of the femoral origin */
    assert_true(fr[0].out[KO_NO_PF_X] < fr[0].x[KO_NX_TX] - 2.0);
    ko_model_destroy(m);
}

static void wide_bounds(const void *self, double *lb, double *ub)
{
    (void)self;
    for (int i = 0; i < N; i++) {
        lb[i] = -HUGE_VAL;
        ub[i] = HUGE_VAL;
    }
    lb[KO_NX_H] = 0.0;
    ub[KO_NX_H] = 3.94;
}

/* Regression: docs/thesis-notes.md's guess, phi2 = 0, "converges
 * at theta = 0", but to the root with the patella BEHIND the femur (a
 * pulling contact force): the reason natural.c's box keeps phi2 in
 * [90, 300] and its default guess has phi2 = 180. */
static void
appendix_guess_without_the_box_finds_the_patella_behind_the_femur(void **state)
{
    (void)state;
    ko_model *m = nominal_model();
    ko_model_class wide = *m->cls;
    wide.bounds = wide_bounds;
    ko_model mw = {&wide, m->self};
    double w[N], x[N], lbw[N], ubw[N];
    ko_solver_opts o;
    ko_solve_info info;
    m->cls->defaults(m->self, w, x);
    x[KO_NX_PHI2] = 0.0;
    ko_solver_opts_resolve(NULL, &o);
    wide_bounds(m->self, lbw, ubw);
    /* the solver itself, which returns the root it found (a sweep blanks
     * an unphysical frame) */
    assert_int_equal(
        ko_newton_solve(&mw, 0.0, 250.0, w, lbw, ubw, x, &o, &info), KO_OK);
    assert_true(info.residual < 1e-8);                    /* a root ... */
    assert_int_equal(info.reason, KO_REASON_NEG_CONTACT); /* ... unphysical */
    assert_true(x[KO_NX_PHI2] < 0.0 && x[KO_NX_PHI2] > -90.0);
    assert_true(x[KO_NX_BETA] > 30.0);
    /* and a sweep from there writes that frame as failed, without a state */
    double theta[1] = {0.0}, x0[N];
    ko_frame fr[1];
    m->cls->defaults(m->self, w, x0);
    x0[KO_NX_PHI2] = 0.0;
    assert_int_equal(
        ko_sweep_run(&mw, theta, NULL, 250.0, 1, x0, w, NULL, fr, NULL), KO_OK);
    assert_false(fr[0].converged);
    assert_int_equal(fr[0].reason, KO_REASON_NEG_CONTACT);
    assert_true(isnan(fr[0].x[KO_NX_FR]) && isnan(fr[0].out[0]));
    /* and the appendix guess is outside the shipped box */
    double lb[N], ub[N];
    m->cls->bounds(m->self, lb, ub);
    assert_true(0.0 < lb[KO_NX_PHI2]);
    ko_model_destroy(m);
}

/* Sample of an ellipse (semi-axes a, b, centre c in the femoral frame)
 * turned into the tibial frame; returns min over the samples of
 * (point - p) . nrm. */
static double ellipse_min_side(double a, double b, const double *c,
                               double theta, const double *t, const double *p,
                               const double *nrm)
{
    double ct = cos(theta * DEGR), st = sin(theta * DEGR), best = HUGE_VAL;
    for (int i = 0; i < 20000; i++) {
        double ph = 2 * KO_PI * i / 20000.0;
        double qx = c[0] + a * cos(ph), qy = c[1] + b * sin(ph);
        double gx = ct * qx + st * qy + t[0], gy = -st * qx + ct * qy + t[1];
        best = fmin(best, (gx - p[0]) * nrm[0] + (gy - p[1]) * nrm[1]);
    }
    return best;
}

/* At solved frames, checked from the outputs and the geometry
 * independently of the residual code: both contact points lie on their
 * ellipses; each femoral ellipse touches its partner's line without
 * crossing it, from the anatomical side (the femur above the plateau and
 * behind the patella); the patella is in equilibrium under the three
 * forces, moments taken about the origin (the residual takes them about
 * the PF contact point, in the patellar frame). */
static void natural_solution_satisfies_contact_and_equilibrium(void **state)
{
    (void)state;
    ko_natural_params p;
    ko_natural_params_thesis(&p);
    ko_model *m = model_of(&p);
    ko_frame fr[4];
    sweep(m, 0.0, 30.0, 4, 250.0, fr);
    const double zero[2] = {0.0, 0.0};
    for (int k = 0; k < 4; k++) {
        const double *x = fr[k].x, *o = fr[k].out, th = fr[k].theta;
        assert_true(fr[k].converged);
        const double T[2] = {x[KO_NX_TX], x[KO_NX_TY]};
        double ct = cos(th * DEGR), st = sin(th * DEGR);
        /* contact points on their ellipses (femoral frame) */
        const double tf[2] = {o[KO_NO_TF_X], o[KO_NO_TF_Y]};
        const double pf[2] = {o[KO_NO_PF_X], o[KO_NO_PF_Y]};
        double u = tf[0] - T[0], v = tf[1] - T[1];
        double qx = ct * u - st * v, qy = st * u + ct * v;
        assert_true(fabs(pow(qx / p.condyle_a, 2) + pow(qy / p.condyle_b, 2) -
                         1.0) < 1e-9);
        u = pf[0] - T[0];
        v = pf[1] - T[1];
        qx = ct * u - st * v - p.groove_centre[0];
        qy = st * u + ct * v - p.groove_centre[1];
        assert_true(fabs(pow(qx / p.groove_a, 2) + pow(qy / p.groove_b, 2) -
                         1.0) < 1e-9);
        /* tangent from the right side: the condyle above the plateau, the
         * groove behind (posterior of) the patella's posterior face */
        const double up[2] = {sin(p.tib_slope * DEGR), cos(p.tib_slope * DEGR)};
        const double a = x[KO_NX_ALPHA] * DEGR;
        const double back[2] = {cos(a), -sin(a)};
        assert_true(ellipse_min_side(p.condyle_a, p.condyle_b, zero, th, T, tf,
                                     up) > -1e-7);
        assert_true(ellipse_min_side(p.groove_a, p.groove_b, p.groove_centre,
                                     th, T, pf, back) > -1e-7);
        /* equilibrium: quadriceps at the superior anterior corner
         * A + Lp (sin a, cos a), ligament at A, contact force at pf */
        const double b = x[KO_NX_BETA] * DEGR, fq = 250.0;
        const double A[2] = {-p.tubercle_length + p.lig_length * sin(b),
                             p.lig_length * cos(b)};
        const double Q[2] = {A[0] + p.pat_length * sin(a),
                             A[1] + p.pat_length * cos(a)};
        const double Fq[2] = {fq * st, fq * ct};
        const double Fl[2] = {-x[KO_NX_FPL] * sin(b), -x[KO_NX_FPL] * cos(b)};
        const double Fr[2] = {-x[KO_NX_FR] * cos(a), x[KO_NX_FR] * sin(a)};
        assert_true(fabs(Fq[0] + Fl[0] + Fr[0]) < 1e-6);
        assert_true(fabs(Fq[1] + Fl[1] + Fr[1]) < 1e-6);
        double M = Q[0] * Fq[1] - Q[1] * Fq[0] + A[0] * Fl[1] - A[1] * Fl[0] +
                   pf[0] * Fr[1] - pf[1] * Fr[0];
        assert_true(fabs(M) < 1e-5);
        /* the contact pushes, the ligament pulls */
        assert_true(x[KO_NX_FR] > 0.0 && x[KO_NX_FPL] > 0.0);
    }
    ko_model_destroy(m);
}

static void natural_forces_scale_linearly_with_quadriceps_force(void **state)
{
    (void)state;
    /* Every equation is linear and homogeneous in (Fr, Fpl, Fq): forces
     * scale with Fq, positions and angles do not depend on it. */
    ko_model *m = nominal_model();
    ko_frame a[46], b[46];
    sweep(m, 0.0, 2.0, 46, 250.0, a);
    sweep(m, 0.0, 2.0, 46, 1000.0, b);
    for (int i = 0; i < 46; i++) {
        assert_true(a[i].converged && b[i].converged);
        for (int j = 0; j < 2; j++)
            assert_true(fabs(b[i].x[j] - 4.0 * a[i].x[j]) <
                        1e-7 * fabs(b[i].x[j]));
        for (int j = 2; j < N; j++)
            assert_true(fabs(b[i].x[j] - a[i].x[j]) < 1e-7);
        assert_true(fabs(b[i].out[KO_NO_MA_EFF] - a[i].out[KO_NO_MA_EFF]) <
                    1e-8);
    }
    ko_model_destroy(m);
}

static void
moment_arms_agree_without_a_tubercle_and_differ_with_one(void **state)
{
    (void)state;
    ko_natural_params p;
    ko_natural_params_thesis(&p);
    for (int c = 0; c < 2; c++) {
        p.tubercle_length = c == 0 ? 0.0 : 0.5;
        ko_model *m = model_of(&p);
        ko_frame fr[91];
        sweep(m, 0.0, 1.0, 91, 250.0, fr);
        for (int i = 0; i < 91; i++) {
            const double *x = fr[i].x, *o = fr[i].out;
            assert_true(fr[i].converged);
            /* ma_act from its definition, by projection: the component
             * of C - T normal to the ligament direction */
            const double b = x[KO_NX_BETA] * DEGR;
            const double e[2] = {sin(b), cos(b)};
            const double v[2] = {o[KO_NO_TF_X] + p.tubercle_length,
                                 o[KO_NO_TF_Y]};
            const double along = v[0] * e[0] + v[1] * e[1];
            const double ma = hypot(v[0] - along * e[0], v[1] - along * e[1]);
            assert_true(fabs(o[KO_NO_MA_ACT] - ma) < 1e-12);
            assert_true(fabs(o[KO_NO_MA_EFF] -
                             x[KO_NX_FPL] * o[KO_NO_MA_ACT] / 250.0) < 1e-12);
            assert_true(fabs(o[KO_NO_MA_EFF_THESIS] -
                             x[KO_NX_FPL] * o[KO_NO_MA_ACT_THESIS] / 250.0) <
                        1e-12);
            if (c == 0) {
                assert_true(fabs(o[KO_NO_MA_EFF] - o[KO_NO_MA_EFF_THESIS]) <
                            1e-12);
            } else {
                /* the thesis's line through the origin passes nearer the
                 * TF contact point than the ligament does, by roughly
                 * Ltub (1 - y_C / y_A) ~ 0.13 cm (0.09..0.18 over the
                 * sweep): at least 0.05 cm at every frame */
                assert_true(o[KO_NO_MA_ACT] - o[KO_NO_MA_ACT_THESIS] > 0.05);
            }
        }
        ko_model_destroy(m);
    }
}

/* The outputs at a state reuse the cos and sin of alpha and beta of the
 * residual's last evaluation when it was at that state (the memos in the
 * context's ko_model_scratch, src/model/scratch.h): they must be the same
 * bits whatever was evaluated before, and the PF contact point the one
 * computed here from the parameters and libm directly (the same
 * operations in the same order: exact). */
static void natural_outputs_do_not_depend_on_the_last_residual(void **state)
{
    (void)state;
    ko_natural_params p;
    ko_natural_params_thesis(&p);
    ko_model *m = model_of(&p);
    ko_frame_ctx ctx;
    ko_model_scratch sc = {0};
    const double k = 3.14159265358979323846 / 180.0;
    uint64_t seed = 0x2545F4914F6CDD1Dull;
    assert_int_equal(ko_model_frame_scratch(m, 40.0, 250.0, &sc, &ctx), 0);
    assert_ptr_equal(ctx.scratch, &sc);
    for (int i = 0; i < 200; i++) {
        double x[N] = {300.0,
                       400.0,
                       p.pat_length * urand(&seed),
                       -2.0 + 4.0 * urand(&seed),
                       -2.0 + 4.0 * urand(&seed),
                       250.0 + 100.0 * urand(&seed),
                       120.0 + 100.0 * urand(&seed),
                       -60.0 + 120.0 * urand(&seed),
                       -60.0 + 120.0 * urand(&seed)};
        if (i < 2)
            x[KO_NX_ALPHA] = x[KO_NX_BETA] = i ? -0.0 : 0.0;
        double y[N], f[N], o_fresh[KO_MAX_OUT], o_hit[KO_MAX_OUT];
        double o_stale[KO_MAX_OUT];
        memcpy(y, x, sizeof y);
        for (int j = KO_NX_ALPHA; j <= KO_NX_BETA; j++)
            y[j] = i == 0 ? -0.0 : i == 1 ? 0.0 : x[j] + 7.0 * (j - 6);
        /* the memos hold y's angles */
        assert_int_equal(m->cls->residual(m->self, &ctx, y, f, NULL), 0);
        assert_int_equal(m->cls->outputs(m->self, &ctx, x, o_fresh), 0);
        /* the memos hold x's angles */
        assert_int_equal(m->cls->residual(m->self, &ctx, x, f, NULL), 0);
        for (int j = 0; j < 2; j++) {
            uint64_t key;
            memcpy(&key, &x[KO_NX_ALPHA + j], sizeof key);
            assert_true(sc.angle[j].valid && sc.angle[j].bits == key);
        }
        assert_int_equal(m->cls->outputs(m->self, &ctx, x, o_hit), 0);
        /* the memos hold x's angles, the outputs are asked at y */
        assert_int_equal(m->cls->outputs(m->self, &ctx, y, o_stale), 0);
        assert_memory_equal(o_fresh, o_hit, KO_NATURAL_NOUT * sizeof(double));
        for (int j = 0; j < 2; j++) {
            const double *z = j ? y : x, *o = j ? o_stale : o_hit;
            const double ca = cos(z[KO_NX_ALPHA] * k);
            const double sa = sin(z[KO_NX_ALPHA] * k);
            const double cb = cos(z[KO_NX_BETA] * k);
            const double sb = sin(z[KO_NX_BETA] * k);
            const double t = p.pat_thickness, h = z[KO_NX_H];
            const double ax = -p.tubercle_length + p.lig_length * sb;
            const double ay = 0.0 + p.lig_length * cb;
            const double px = ax + t * ca + h * sa;
            const double py = ay - t * sa + h * ca;
            assert_memory_equal(&px, &o[KO_NO_PF_X], sizeof px);
            assert_memory_equal(&py, &o[KO_NO_PF_Y], sizeof py);
        }
    }
    ko_model_destroy(m);
}

static void frames_outside_the_contact_table_are_undefined(void **state)
{
    (void)state;
    ko_model *m = nominal_model();
    ko_frame_ctx ctx;
    /* the default table covers 0..120 deg: its ends are inside */
    assert_int_equal(ko_model_frame(m, 0.0, 250.0, &ctx), 0);
    assert_int_equal(ko_model_frame(m, 120.0, 250.0, &ctx), 0);
    assert_true(ko_model_frame(m, -1e-9, 250.0, &ctx) > 0);
    assert_true(ko_model_frame(m, 120.0 + 1e-9, 250.0, &ctx) > 0);
    assert_true(ko_model_frame(m, NAN, 250.0, &ctx) > 0);
    /* a sweep from -2 deg: the frames before the table are reported as
     * undefined geometry, the rest converge */
    ko_frame fr[5];
    sweep(m, -2.0, 1.0, 5, 250.0, fr);
    for (int i = 0; i < 5; i++) {
        if (i < 2) {
            assert_false(fr[i].converged);
            assert_int_equal(fr[i].reason, KO_REASON_GEOMETRY);
        } else {
            assert_true(fr[i].converged);
        }
    }
    ko_model_destroy(m);
}

/* Reads a two-column fixture CSV (skipping '#' lines and the header). */
static size_t read_table(const char *path, double *rows)
{
    FILE *f = fopen(path, "r");
    char line[256];
    size_t n = 0;
    assert_non_null(f);
    while (fgets(line, sizeof line, f)) {
        double a, b;
        if (line[0] != '#' && sscanf(line, "%lf,%lf", &a, &b) == 2) {
            rows[2 * n] = a;
            rows[2 * n + 1] = b;
            n++;
        }
    }
    fclose(f);
    return n;
}

/* No state passes from one model to the next on a thread (the contact
 * table's per-thread cursor, the cos/sin memos): a sweep of model B is
 * the same bits before and after one of model A, whose longer table
 * (tf_contact_default.csv against tf_contact_linear.csv) it swept
 * downwards at other angles and loads, leaving the cursor past B's last
 * segment.  B alone is the reference: an independent run of the same
 * code with no other model in between. */
static void a_model_swept_between_leaves_the_next_sweep_unchanged(void **state)
{
    (void)state;
    ko_natural_params pa, pb;
    ko_natural_params_thesis(&pa);
    ko_natural_params_thesis(&pb);
    pa.n_contact = read_table(DEFAULT_TABLE, pa.contact);
    pb.n_contact = read_table(LINEAR_TABLE, pb.contact);
    assert_true(pa.n_contact >= pb.n_contact + 10); /* 15 rows, 5 */
    ko_model *a = model_of(&pa), *b = model_of(&pb);
    enum { NB = 91 };
    static ko_frame fb0[NB], fb1[NB], fa[60];
    sweep(b, 0.0, 1.0, NB, 250.0, fb0);
    sweep(a, 118.0, -1.7, 60, 400.0, fa); /* ends low in A's table */
    sweep(a, 119.5, 0.0, 1, 400.0, fa);   /* A's last segment */
    sweep(b, 0.0, 1.0, NB, 250.0, fb1);
    int conv = 0;
    for (int i = 0; i < NB; i++) {
        conv += fb0[i].converged;
        assert_memory_equal(fb0[i].x, fb1[i].x, sizeof fb0[i].x);
        assert_memory_equal(fb0[i].out, fb1[i].out, sizeof fb0[i].out);
        assert_int_equal(fb0[i].iterations, fb1[i].iterations);
        assert_int_equal(fb0[i].reason, fb1[i].reason);
    }
    assert_int_equal(conv, NB); /* the comparison is of solved frames */
    ko_model_destroy(a);
    ko_model_destroy(b);
}

/* A frame context with a scratch (ko_model_frame_scratch) gives the same
 * bits as one without (ko_model_frame: every cos, sin and table lookup
 * afresh), also when one scratch serves three models in turn: natural
 * knees with a 15-row and a 5-row contact table (the segment cursor left
 * in the other's table) and the hinged knee (its alpha in the memo the
 * natural knees keep their alpha in, sometimes at the very same angle).
 * The context without a scratch is the reference: it takes none of the
 * shortcuts.  Frame constants, residual, Jacobian, check and outputs,
 * each called twice: the outputs after the residual at the same state
 * (they hit the memo), then after one at other angles (they must miss). */
static void a_scratch_changes_no_bit_of_any_model(void **state)
{
    (void)state;
    ko_natural_params pa, pb;
    ko_natural_params_thesis(&pa);
    ko_natural_params_thesis(&pb);
    pa.n_contact = read_table(DEFAULT_TABLE, pa.contact);
    pb.n_contact = read_table(LINEAR_TABLE, pb.contact);
    ko_hinged_params ph;
    ko_hinged_params_thesis(&ph);
    ko_model *ms[3] = {model_of(&pa), model_of(&pb), NULL};
    char err[256];
    assert_int_equal(
        ko_model_create(ko_hinged_class(), &ph, &ms[2], err, sizeof err),
        KO_OK);
    ko_model_scratch sc = {0};
    uint64_t seed = 0x9E3779B97F4A7C15ull;
    double last_alpha = 0.0;
    int hits = 0, defined = 0;
    for (int i = 0; i < 600; i++) {
        const ko_model *m = ms[i % 3];
        const int nx = m->cls->nx;
        /* mostly a sweep up, now and then a jump anywhere */
        const double th = (i % 37 == 0) ? 120.0 * urand(&seed)
                                        : fmod(0.2 * i, 120.0);
        ko_frame_ctx c0, c1;
        /* the same non-zero fill in both: ko_model_frame must itself set
         * c0.scratch to NULL (a stale pointer there would be written
         * through), and c[] entries a model leaves unset compare equal */
        memset(&c0, 0xA5, sizeof c0);
        memset(&c1, 0xA5, sizeof c1);
        const int r0 = ko_model_frame(m, th, 250.0, &c0);
        const int r1 = ko_model_frame_scratch(m, th, 250.0, &sc, &c1);
        assert_null(c0.scratch);
        assert_ptr_equal(c1.scratch, &sc);
        assert_int_equal(r0, r1);
        assert_memory_equal(c0.c, c1.c, sizeof c0.c);
        if (r0 != 0)
            continue;
        double x[KO_MAX_X];
        if (nx == N) {
            const double xn[N] = {300.0,
                                  400.0,
                                  pa.pat_length * urand(&seed),
                                  -2.0 + 4.0 * urand(&seed),
                                  -2.0 + 4.0 * urand(&seed),
                                  250.0 + 100.0 * urand(&seed),
                                  120.0 + 100.0 * urand(&seed),
                                  -60.0 + 120.0 * urand(&seed),
                                  -60.0 + 120.0 * urand(&seed)};
            memcpy(x, xn, sizeof xn);
        } else {
            const double xh[7] = {300.0,
                                  1200.0,
                                  2.0 + 6.0 * urand(&seed),
                                  7.0 + 2.0 * urand(&seed),
                                  -1.5 + urand(&seed),
                                  9.0 + urand(&seed),
                                  -40.0 + 120.0 * urand(&seed)};
            memcpy(x, xh, sizeof xh);
            if (i % 4 == 2)
                x[6] = last_alpha; /* the natural knee's alpha just before */
        }
        if (nx == N)
            last_alpha = x[KO_NX_ALPHA];
        for (int rep = 0; rep < 2; rep++) {
            double f0[KO_MAX_X], f1[KO_MAX_X], o0[KO_MAX_OUT], o1[KO_MAX_OUT];
            double J0[KO_MAX_X * KO_MAX_X], J1[KO_MAX_X * KO_MAX_X];
            memset(o0, 0, sizeof o0);
            memset(o1, 0, sizeof o1);
            const int e0 = m->cls->residual(m->self, &c0, x, f0, J0);
            const int e1 = m->cls->residual(m->self, &c1, x, f1, J1);
            assert_int_equal(e0, e1);
            if (e0 != 0)
                break;
            defined++;
            assert_memory_equal(f0, f1, (size_t)nx * sizeof f0[0]);
            assert_memory_equal(J0, J1, (size_t)(nx * nx) * sizeof J0[0]);
            assert_int_equal(m->cls->check(m->self, &c0, x),
                             m->cls->check(m->self, &c1, x));
            uint64_t key;
            memcpy(&key, &x[nx == N ? KO_NX_ALPHA : 6], sizeof key);
            hits += sc.angle[0].valid && sc.angle[0].bits == key;
            if (rep == 1) {
                /* the memo left at other angles: the outputs must miss */
                double y[KO_MAX_X];
                memcpy(y, x, sizeof y);
                for (int j = nx == N ? KO_NX_ALPHA : 6; j < nx; j++)
                    y[j] += 3.0;
                (void)m->cls->residual(m->self, &c1, y, f1, NULL);
            }
            assert_int_equal(m->cls->outputs(m->self, &c0, x, o0),
                             m->cls->outputs(m->self, &c1, x, o1));
            assert_memory_equal(o0, o1, sizeof o0);
        }
    }
    assert_true(defined > 600); /* the comparisons are of defined states */
    assert_true(hits > 600);    /* and the memo was there to be used */
    for (int j = 0; j < 3; j++)
        ko_model_destroy(ms[j]);
}

static void
a_spline_overshooting_the_plateau_makes_frames_undefined(void **state)
{
    (void)state;
    ko_natural_params p;
    ko_natural_params_thesis(&p);
    p.n_contact = read_table(FIXTURES "/overshoot.csv", p.contact);
    assert_int_equal(p.n_contact, 4);
    ko_model *m = model_of(&p); /* every row is within 0..100 */
    ko_frame_ctx ctx;
    assert_int_equal(ko_model_frame(m, 0.0, 250.0, &ctx), 0);
    assert_true(ko_model_frame(m, 2.0, 250.0, &ctx) > 0); /* about -17.6 % */
    assert_int_equal(ko_model_frame(m, 15.0, 250.0, &ctx), 0);
    ko_model_destroy(m);
}

static void a_patella_contact_off_its_end_is_reported(void **state)
{
    (void)state;
    /* A short ligament (patella baja) pushes the PF contact to the top of
     * the patella (h = Lp) by 60 deg. */
    ko_natural_params p;
    ko_natural_params_thesis(&p);
    p.lig_length = 5.0;
    ko_model *m = model_of(&p);
    ko_frame fr[10];
    sweep(m, 0.0, 10.0, 10, 250.0, fr);
    assert_true(fr[0].converged);
    assert_false(fr[9].converged);
    assert_int_equal(fr[9].reason, KO_REASON_PATELLA_OFF);
    assert_true(isnan(fr[9].x[KO_NX_H])); /* no state for a failed frame */
    /* the solver, from the last converged frame, ends pinned at h = Lp */
    int last = 8;
    while (!fr[last].converged)
        last--;
    double w[N], x[N], x0[N], lb[N], ub[N];
    ko_solver_opts o;
    ko_solve_info info;
    m->cls->defaults(m->self, w, x0);
    m->cls->bounds(m->self, lb, ub);
    memcpy(x, fr[last].x, sizeof x);
    ko_solver_opts_resolve(NULL, &o);
    assert_int_equal(
        ko_newton_solve(m, fr[9].theta, 250.0, w, lb, ub, x, &o, &info), KO_OK);
    assert_int_equal(info.reason, KO_REASON_PATELLA_OFF);
    assert_true(x[KO_NX_H] == p.pat_length);
    ko_model_destroy(m);
}

static void natural_rejects_invalid_parameters(void **state)
{
    (void)state;
    ko_natural_params p;
    ko_model *m = NULL;
    char err[256] = "";
    const ko_model_class *c = ko_natural_class();

    ko_natural_params_thesis(&p);
    p.pat_length = 0.0;
    assert_int_equal(ko_model_create(c, &p, &m, err, sizeof err), KO_ERR_RANGE);
    assert_null(m);
    assert_non_null(strstr(err, "patella.length"));

    ko_natural_params_thesis(&p);
    p.tubercle_length = -0.1;
    assert_int_equal(ko_model_create(c, &p, &m, err, sizeof err), KO_ERR_RANGE);
    assert_non_null(strstr(err, "tubercle.length"));

    ko_natural_params_thesis(&p);
    p.groove_centre[1] = NAN;
    assert_int_equal(ko_model_create(c, &p, &m, err, sizeof err),
                     KO_ERR_NONFINITE);
    assert_non_null(strstr(err, "femur.groove.centre.y"));

    ko_natural_params_thesis(&p);
    p.tib_slope = 60.0;
    assert_int_equal(ko_model_create(c, &p, &m, err, sizeof err), KO_ERR_RANGE);
    assert_non_null(strstr(err, "tibia.slope"));

    ko_natural_params_thesis(&p);
    p.contact[2 * 3] = p.contact[2 * 2]; /* a repeated angle */
    assert_int_equal(ko_model_create(c, &p, &m, err, sizeof err), KO_ERR_RANGE);
    assert_non_null(strstr(err, "tibiofemoral_contact.table"));

    ko_natural_params_thesis(&p);
    p.contact[2 * 5 + 1] = 100.5;
    assert_int_equal(ko_model_create(c, &p, &m, err, sizeof err), KO_ERR_RANGE);
    assert_non_null(strstr(err, "tibiofemoral_contact.table"));

    ko_natural_params_thesis(&p);
    p.n_contact = 3;
    assert_int_equal(ko_model_create(c, &p, &m, err, sizeof err), KO_ERR_INPUT);
    assert_non_null(strstr(err, "tibiofemoral_contact.table"));
}

static void class_names_follow_the_appendix(void **state)
{
    (void)state;
    const ko_model_class *c = ko_model_class_find("natural");
    static const char *const xs[N] = {"Fr",   "Fpl",  "h",     "tx",  "ty",
                                      "phi1", "phi2", "alpha", "beta"};
    assert_ptr_equal(c, ko_natural_class());
    assert_int_equal(c->nx, N);
    for (int i = 0; i < N; i++)
        assert_string_equal(c->x_names[i], xs[i]);
    assert_int_equal(c->nout_lead, 3);
    assert_string_equal(c->out_names[0], "ma_act");
    assert_string_equal(c->out_names[1], "ma_eff");
    assert_string_equal(c->out_names[2], "ma_eff_thesis");
}

/* The shipped problem file is thesis Table 1, and its default table is the
 * library's built-in copy, row for row. */
static void nominal_problem_is_table_1_and_the_built_in_table(void **state)
{
    (void)state;
    char err[1024];
    ko_problem *p = NULL;
    if (ko_problem_load(NOMINAL, NULL, 0, &p, err, sizeof err) != KO_OK) {
        fprintf(stderr, "%s\n", err);
        fail();
    }
    ko_natural_params ref;
    ko_natural_params_thesis(&ref);
    const ko_natural_params *q = p->params;
    assert_ptr_equal(p->cls, ko_natural_class());
    for (size_t i = 0; i < p->cls->nparams; i++) {
        const ko_param_desc *d = &p->cls->params[i];
        if (d->kind == KO_PARAM_REAL)
            assert_true(*ko_param_real(d, p->params) ==
                        *ko_param_real(d, &ref));
    }
    assert_int_equal(q->n_contact, ref.n_contact);
    assert_memory_equal(q->contact, ref.contact,
                        2 * ref.n_contact * sizeof ref.contact[0]);
    assert_true(p->fq == 250.0);
    assert_int_equal(p->nframes, 91);
    /* the file's solver block spells out the model's defaults */
    ko_model *m = NULL;
    double w[N], x0[N];
    assert_int_equal(ko_problem_model(p, &m, err, sizeof err), KO_OK);
    m->cls->defaults(m->self, w, x0);
    for (int i = 0; i < N; i++) {
        assert_true(fabs(p->weights[i] - w[i]) <= 1e-15);
        assert_true(p->x0[i] == x0[i]);
    }
    ko_model_destroy(m);
    ko_problem_destroy(p);
}

/* ------------------------------------------------------ bad input files */

/* The nominal problem with its table line pointing at `table` (absolute)
 * and, if match is not NULL, one more line edited; written to tmpdir/name.
 * *line is the edited line (or the table line when match is NULL). */
static const char *problem_with(const char *name, const char *table,
                                const char *match, const char *repl, int *line)
{
    static char path[512];
    char tl[600];
    int tline;
    snprintf(tl, sizeof tl, "  table: %s", table);
    char *t = edit_line(nominal_text, "  table: ", tl, &tline);
    assert_int_not_equal(tline, 0);
    *line = tline;
    if (match) {
        char *t2 = edit_line(t, match, repl, line);
        assert_int_not_equal(*line, 0);
        free(t);
        t = t2;
    }
    snprintf(path, sizeof path, "%s/%s", tmpdir, name);
    write_file(path, t);
    free(t);
    return path;
}

/* Runs `sweep path [--set s]`; checks exit 2, "where:" and the words. */
static void expect_error(const char *path, const char *set, const char *where,
                         const char *w1, const char *w2)
{
    cli_result r = set ? cli_run("sweep", path, "--set", set, NULL)
                       : cli_run("sweep", path, NULL);
    if (r.status != 2 || !strstr(r.err, where) || (w1 && !strstr(r.err, w1)) ||
        (w2 && !strstr(r.err, w2))) {
        fprintf(stderr, "expected exit 2 with '%s' '%s' '%s', got %d: %s\n",
                where, w1 ? w1 : "", w2 ? w2 : "", r.status, r.err);
        fail();
    }
    assert_string_equal(r.out, ""); /* no partial CSV */
    cli_free(&r);
}

static void table_with_a_decreasing_angle_names_the_csv_line(void **state)
{
    (void)state;
    int line;
    const char *t = FIXTURES "/decreasing_angle.csv";
    char where[600], set[600];
    snprintf(where, sizeof where, "%s:7:", t); /* 70 after 80 */
    const char *p = problem_with("decr.yaml", t, NULL, NULL, &line);
    expect_error(p, NULL, where, "70 does not increase", "increasing");
    /* the same through --set (a path relative to the working directory,
     * absolute here) */
    p = problem_with("ok.yaml", DEFAULT_TABLE, NULL, NULL, &line);
    snprintf(set, sizeof set, "tibiofemoral_contact.table=%s", t);
    expect_error(p, set, where, "70 does not increase", "increasing");
}

static void table_with_a_percentage_above_100_names_the_csv_line(void **state)
{
    (void)state;
    int line;
    const char *t = FIXTURES "/percent_out_of_range.csv";
    const char *p = problem_with("pct.yaml", t, NULL, NULL, &line);
    char where[600];
    snprintf(where, sizeof where, "%s:4:", t);
    expect_error(p, NULL, where, "104.5", "0 to 100");
}

static void table_with_too_few_rows_is_rejected(void **state)
{
    (void)state;
    int line;
    const char *t = FIXTURES "/too_few_rows.csv";
    const char *p = problem_with("few.yaml", t, NULL, NULL, &line);
    expect_error(p, NULL, t, "3 rows", "at least 4");
}

static void missing_table_file_names_the_problem_line(void **state)
{
    (void)state;
    int line;
    const char *p =
        problem_with("missing.yaml", "/nonexistent/tf.csv", NULL, NULL, &line);
    char where[600];
    snprintf(where, sizeof where, "%s:%d:", p, line);
    expect_error(p, NULL, where, "tibiofemoral_contact.table", "cannot open");
}

static void bad_natural_keys_name_the_key_and_line(void **state)
{
    (void)state;
    int line;
    char where[600];
    const char *p = problem_with("thick.yaml", DEFAULT_TABLE,
                                 "  thickness: 1.63", "  thickness: 0", &line);
    snprintf(where, sizeof where, "%s:%d:", p, line);
    expect_error(p, NULL, where, "patella.thickness", "out of range");

    p = problem_with("typo.yaml", DEFAULT_TABLE, "    centre: {x: 0.25",
                     "    center: {x: 0.25, y: 0.79}", &line);
    /* a misspelt key is named, at its line, with the key it stands for
     * (it was reported as the real one missing) */
    snprintf(where, sizeof where, "%s:%d: femur.groove.center: unknown key",
             p, line);
    expect_error(p, NULL, where, "did you mean `femur.groove.centre`?", NULL);

    p = problem_with("slope.yaml", DEFAULT_TABLE, "  slope: 8",
                     "  slope: steep", &line);
    snprintf(where, sizeof where, "%s:%d:", p, line);
    expect_error(p, NULL, where, "tibia.slope", "expected a number");

    p = problem_with("guess.yaml", DEFAULT_TABLE, "                  phi2: 180",
                     "                  phi2: 0, alpha: 0, beta: 0}", &line);
    snprintf(where, sizeof where, "%s:%d:", p, line);
    expect_error(p, NULL, where, "solver.initial_guess.phi2", "out of range");
}

static void replacing_the_table_is_one_line_or_one_set(void **state)
{
    (void)state;
    int line;
    const char *p = problem_with("lin.yaml", LINEAR_TABLE, NULL, NULL, &line);
    char set[600];
    snprintf(set, sizeof set, "tibiofemoral_contact.table=%s", LINEAR_TABLE);
    cli_result a = cli_run("sweep", p, NULL);
    cli_result b = cli_run("sweep", NOMINAL, "--set", set, NULL);
    cli_result c = cli_run("sweep", NOMINAL, NULL);
    assert_int_equal(a.status, 0);
    assert_int_equal(b.status, 0);
    assert_int_equal(c.status, 0);
    assert_string_equal(a.out, b.out);
    assert_string_not_equal(a.out, c.out);
    const char *want = "theta,Fr,Fpl,h,tx,ty,phi1,phi2,alpha,beta,ma_act,"
                       "ma_eff,ma_eff_thesis,residual,iterations,converged,"
                       "reason,Fq,ma_act_thesis";
    assert_memory_equal(c.out, want, strlen(want));
    cli_free(&a);
    cli_free(&b);
    cli_free(&c);
}

int main(void)
{
    const struct CMUnitTest tests[] = {
        cmocka_unit_test(natural_jacobian_matches_finite_differences),
        cmocka_unit_test(natural_jacobian_writes_every_entry),
        cmocka_unit_test(
            natural_jacobian_matches_finite_differences_on_the_solution_path),
        cmocka_unit_test(natural_default_guess_converges_at_full_extension),
        cmocka_unit_test(
            appendix_guess_without_the_box_finds_the_patella_behind_the_femur),
        cmocka_unit_test(natural_solution_satisfies_contact_and_equilibrium),
        cmocka_unit_test(natural_forces_scale_linearly_with_quadriceps_force),
        cmocka_unit_test(
            moment_arms_agree_without_a_tubercle_and_differ_with_one),
        cmocka_unit_test(frames_outside_the_contact_table_are_undefined),
        cmocka_unit_test(natural_outputs_do_not_depend_on_the_last_residual),
        cmocka_unit_test(
            a_model_swept_between_leaves_the_next_sweep_unchanged),
        cmocka_unit_test(
            a_spline_overshooting_the_plateau_makes_frames_undefined),
        cmocka_unit_test(a_patella_contact_off_its_end_is_reported),
        cmocka_unit_test(natural_rejects_invalid_parameters),
        cmocka_unit_test(class_names_follow_the_appendix),
        cmocka_unit_test(nominal_problem_is_table_1_and_the_built_in_table),
        cmocka_unit_test(table_with_a_decreasing_angle_names_the_csv_line),
        cmocka_unit_test(table_with_a_percentage_above_100_names_the_csv_line),
        cmocka_unit_test(table_with_too_few_rows_is_rejected),
        cmocka_unit_test(missing_table_file_names_the_problem_line),
        cmocka_unit_test(bad_natural_keys_name_the_key_and_line),
        cmocka_unit_test(replacing_the_table_is_one_line_or_one_set),
        cmocka_unit_test(a_scratch_changes_no_bit_of_any_model),
    };
    return cmocka_run_group_tests(tests, setup, teardown);
}
