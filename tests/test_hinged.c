/*
 * test_hinged.c - the hinged TKR model (thesis sec. 3.2, appendix
 * HingeResid_LSQ): analytic Jacobian against central differences, the
 * residual against independent physical facts, and parameter checks.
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

#include "kneeopt/hinged.h"
#include "kneeopt/solver.h"
#include "kneeopt/spline.h"
#include "kneeopt/status.h"

#define KO_PI 3.14159265358979323846

static ko_model *thesis_model(void)
{
    ko_hinged_params p;
    ko_model *m = NULL;
    char err[256];
    ko_hinged_params_thesis(&p);
    assert_int_equal(
        ko_model_create(ko_hinged_class(), &p, &m, err, sizeof err), KO_OK);
    return m;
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


/* A random state of the Jacobian tests' box (the thesis sweep's, with
 * forces of both signs and patellar angles from -40 to 80 deg) into x;
 * returns a flexion angle drawn before it, 0..90 deg. */
static double random_state(const double *ub, uint64_t *seed, double *x)
{
    double theta = 90.0 * urand(seed);
    x[0] = -500 + 3000 * urand(seed);
    x[1] = -500 + 3000 * urand(seed);
    x[2] = 0.01 + (ub[2] - 0.02) * urand(seed);
    x[3] = 0.01 + (ub[3] - 0.02) * urand(seed);
    x[4] = -4 + 6 * urand(seed);
    x[5] = 5 + 8 * urand(seed);
    x[6] = -40 + 120 * urand(seed);
    return theta;
}

static void hinged_jacobian_matches_finite_differences(void **state)
{
    (void)state;
    ko_model *m = thesis_model();
    double lb[7], ub[7];
    m->cls->bounds(m->self, lb, ub);
    uint64_t seed = 0x9E3779B97F4A7C15ull;
    /* 400 states spread over the whole box of the thesis sweep, with
     * forces of both signs and patellar angles from -40 to 80 deg. */
    for (int k = 0; k < 400; k++) {
        double x[7];
        double theta = random_state(ub, &seed, x);
        check_jacobian(m, theta, 1000.0 * urand(&seed) + 1.0, x);
    }
    ko_model_destroy(m);
}

/* The residual writes every entry of the Jacobian (its structural zeros
 * one by one, not by a memset): the same bits into a buffer of NaNs as
 * into one of zeros, at random states of the Jacobian test's box. */
static void hinged_jacobian_writes_every_entry(void **state)
{
    (void)state;
    ko_model *m = thesis_model();
    double lb[7], ub[7];
    m->cls->bounds(m->self, lb, ub);
    uint64_t seed = 0x9E3779B97F4A7C15ull;
    for (int k = 0; k < 100; k++) {
        double x[7], f[7], J0[49], Jn[49];
        double theta = random_state(ub, &seed, x);
        for (int i = 0; i < 49; i++) {
            J0[i] = 0.0;
            Jn[i] = NAN;
        }
        assert_int_equal(ko_model_residual(m, theta, 1000.0, x, f, J0), 0);
        assert_int_equal(ko_model_residual(m, theta, 1000.0, x, f, Jn), 0);
        assert_memory_equal(J0, Jn, sizeof J0);
    }
    ko_model_destroy(m);
}

static void
hinged_jacobian_matches_finite_differences_on_the_solution_path(void **state)
{
    (void)state;
    ko_model *m = thesis_model();
    enum { NF = 91 };
    double theta[NF], w[7], x0[7];
    ko_frame fr[NF];
    for (int i = 0; i < NF; i++)
        theta[i] = i;
    m->cls->defaults(m->self, w, x0);
    assert_int_equal(
        ko_sweep_run(m, theta, NULL, 1000.0, NF, x0, w, NULL, fr, NULL), KO_OK);
    for (int i = 0; i < NF; i++) {
        assert_true(fr[i].converged);
        check_jacobian(m, theta[i], 1000.0, fr[i].x);
    }
    ko_model_destroy(m);
}

/* At a solved frame the three forces on the patella balance; checked here
 * from the outputs and the geometry independently of the residual code:
 * the patellar-ligament force must be Fpl along the ligament line, whose
 * length is the ligament length. */
static void hinged_solution_satisfies_ligament_length_and_contact(void **state)
{
    (void)state;
    ko_hinged_params p;
    ko_hinged_params_thesis(&p);
    ko_model *m = thesis_model();
    double theta[1] = {30.0}, w[7], x0[7];
    ko_frame fr[1];
    m->cls->defaults(m->self, w, x0);
    assert_int_equal(
        ko_sweep_run(m, theta, NULL, 1000.0, 1, x0, w, NULL, fr, NULL), KO_OK);
    assert_true(fr[0].converged);
    const double *x = fr[0].x;
    double a = x[KO_HX_ALPHA] * KO_PI / 180.0;
    /* patellar-frame ligament origin rotated by R(alpha), translated */
    double ox = cos(a) * p.lig_origin[0] + sin(a) * p.lig_origin[1] + x[4];
    double oy = -sin(a) * p.lig_origin[0] + cos(a) * p.lig_origin[1] + x[5];
    assert_true(fabs(hypot(ox, oy) - p.lig_length) < 1e-9);
    /* the patellar contact point lies on the femoral curve: its distance
     * to the densely sampled femoral surface is ~0 */
    double best = HUGE_VAL, t = 30.0 * KO_PI / 180.0;
    ko_spline *fem = NULL;
    assert_int_equal(ko_spline_create(p.femur, p.n_femur, &fem), KO_OK);
    for (int i = 0; i <= 150000; i++) {
        double q[2], s = 15.0 * i / 150000.0;
        ko_spline_eval(fem, s, q, NULL, NULL);
        double gx = cos(t) * q[0] + sin(t) * q[1] + p.hinge[0];
        double gy = -sin(t) * q[0] + cos(t) * q[1] + p.hinge[1];
        best = fmin(best, hypot(gx - fr[0].out[KO_HO_CP_X],
                                gy - fr[0].out[KO_HO_CP_Y]));
    }
    assert_true(best < 1e-4);
    /* forces are positive (compressive contact, ligament in tension) */
    assert_true(x[KO_HX_FR] > 0 && x[KO_HX_FPL] > 0);
    ko_spline_destroy(fem);
    ko_model_destroy(m);
}

static void hinged_forces_scale_linearly_with_quadriceps_force(void **state)
{
    (void)state;
    /* thesis sec. 3.2: Fq = 1000 N is a "dummy input": forces scale with
     * Fq, positions do not depend on it. */
    ko_model *m = thesis_model();
    double theta[46], w[7], x0[7];
    ko_frame a[46], b[46];
    for (int i = 0; i < 46; i++)
        theta[i] = 2.0 * i;
    m->cls->defaults(m->self, w, x0);
    assert_int_equal(
        ko_sweep_run(m, theta, NULL, 1000.0, 46, x0, w, NULL, a, NULL), KO_OK);
    x0[0] *= 0.25;
    x0[1] *= 0.25;
    assert_int_equal(
        ko_sweep_run(m, theta, NULL, 250.0, 46, x0, w, NULL, b, NULL), KO_OK);
    for (int i = 0; i < 46; i++) {
        assert_true(a[i].converged && b[i].converged);
        assert_true(fabs(b[i].x[0] * 4.0 - a[i].x[0]) < 1e-6 * a[i].x[0]);
        assert_true(fabs(b[i].x[1] * 4.0 - a[i].x[1]) < 1e-6 * a[i].x[1]);
        for (int j = 2; j < 7; j++)
            assert_true(fabs(b[i].x[j] - a[i].x[j]) < 1e-7);
        /* ma_eff = Fpl ma / Fq does not depend on Fq either */
        assert_true(fabs(b[i].out[KO_HO_MA_EFF] - a[i].out[KO_HO_MA_EFF]) <
                    1e-8);
    }
    ko_model_destroy(m);
}

static void hinged_rejects_invalid_parameters(void **state)
{
    (void)state;
    ko_hinged_params p;
    ko_model *m = NULL;
    char err[256] = "";
    ko_hinged_params_thesis(&p);
    p.lig_length = -1.0;
    assert_int_equal(
        ko_model_create(ko_hinged_class(), &p, &m, err, sizeof err),
        KO_ERR_RANGE);
    assert_null(m);
    assert_non_null(strstr(err, "ligament.length"));

    ko_hinged_params_thesis(&p);
    p.hinge[1] = NAN;
    assert_int_equal(
        ko_model_create(ko_hinged_class(), &p, &m, err, sizeof err),
        KO_ERR_NONFINITE);
    assert_non_null(strstr(err, "hinge.y"));

    ko_hinged_params_thesis(&p);
    p.n_patella = 3;
    assert_int_equal(
        ko_model_create(ko_hinged_class(), &p, &m, err, sizeof err),
        KO_ERR_INPUT);
    assert_non_null(strstr(err, "patella.points"));
}

static void hinged_residual_refuses_states_off_the_splines(void **state)
{
    (void)state;
    ko_model *m = thesis_model();
    double x[7] = {300, 1000, 4, 13, -1.7, 9.7, -6}, f[7];
    assert_int_equal(ko_model_residual(m, 0, 1000, x, f, NULL), 0);
    x[2] = 10.0 + 1e-12; /* beyond the last patellar knot */
    assert_true(ko_model_residual(m, 0, 1000, x, f, NULL) > 0);
    x[2] = 4;
    x[3] = -1e-12;
    assert_true(ko_model_residual(m, 0, 1000, x, f, NULL) > 0);
    ko_model_destroy(m);
}

/* The outputs at a state reuse the cos and sin of alpha of the residual's
 * last evaluation when it was at that state (the memo in the context's
 * ko_model_scratch, src/model/scratch.h): they must be the same bits
 * whatever was evaluated before, and the contact point the one computed
 * here from the spline and libm directly (the same operations in the
 * same order: exact). */
static void hinged_outputs_do_not_depend_on_the_last_residual(void **state)
{
    (void)state;
    ko_model *m = thesis_model();
    ko_frame_ctx ctx;
    ko_model_scratch sc = {0};
    uint64_t seed = 0x2545F4914F6CDD1Dull;
    ko_hinged_params p;
    ko_spline *pat = NULL;
    ko_hinged_params_thesis(&p);
    assert_int_equal(ko_spline_create(p.patella, p.n_patella, &pat), KO_OK);
    assert_int_equal(ko_model_frame_scratch(m, 40.0, 1000.0, &sc, &ctx), 0);
    assert_ptr_equal(ctx.scratch, &sc);
    for (int k = 0; k < 200; k++) {
        double x[7] = {300.0,
                       1200.0,
                       2.0 + 6.0 * urand(&seed),
                       7.0 + 2.0 * urand(&seed),
                       -1.5 + urand(&seed),
                       9.0 + urand(&seed),
                       -40.0 + 120.0 * urand(&seed)};
        if (k == 0)
            x[6] = 0.0;
        if (k == 1)
            x[6] = -0.0;
        double y[7], f[7], o_fresh[KO_MAX_OUT], o_hit[KO_MAX_OUT];
        double o_stale[KO_MAX_OUT];
        memcpy(y, x, sizeof y);
        y[6] = k == 0 ? -0.0 : k == 1 ? 0.0 : x[6] + 7.0;
        /* the memo holds y's alpha */
        assert_int_equal(m->cls->residual(m->self, &ctx, y, f, NULL), 0);
        assert_int_equal(m->cls->outputs(m->self, &ctx, x, o_fresh), 0);
        /* the memo holds x's alpha */
        assert_int_equal(m->cls->residual(m->self, &ctx, x, f, NULL), 0);
        uint64_t key;
        memcpy(&key, &x[6], sizeof key);
        assert_true(sc.angle[0].valid && sc.angle[0].bits == key);
        assert_int_equal(m->cls->outputs(m->self, &ctx, x, o_hit), 0);
        /* the memo holds x's alpha, the outputs are asked at y */
        assert_int_equal(m->cls->outputs(m->self, &ctx, y, o_stale), 0);
        assert_memory_equal(o_fresh, o_hit, KO_HINGED_NOUT * sizeof(double));
        double P[2];
        for (int j = 0; j < 2; j++) {
            const double *z = j ? y : x, *o = j ? o_stale : o_hit;
            const double ca = cos(z[6] * (KO_PI / 180.0));
            const double sa = sin(z[6] * (KO_PI / 180.0));
            assert_int_equal(ko_spline_eval(pat, z[2], P, NULL, NULL), KO_OK);
            const double cx = (ca * P[0] + sa * P[1]) + z[4];
            const double cy = (-sa * P[0] + ca * P[1]) + z[5];
            assert_memory_equal(&cx, &o[KO_HO_CP_X], sizeof cx);
            assert_memory_equal(&cy, &o[KO_HO_CP_Y], sizeof cy);
        }
    }
    ko_spline_destroy(pat);
    ko_model_destroy(m);
}

static void param_address_resolves_scalars_and_point_coordinates(void **state)
{
    (void)state;
    ko_hinged_params p;
    ko_hinged_params_thesis(&p);
    const ko_model_class *c = ko_hinged_class();
    assert_ptr_equal(ko_param_address(c, &p, "hinge.x"), &p.hinge[0]);
    assert_ptr_equal(ko_param_address(c, &p, "ligament.length"), &p.lig_length);
    assert_ptr_equal(ko_param_address(c, &p, "femur.points[3][1]"),
                     &p.femur[7]);
    assert_null(ko_param_address(c, &p, "femur.points[16][0]"));
    assert_null(ko_param_address(c, &p, "femur.points[2][2]"));
    assert_null(ko_param_address(c, &p, "femur.points"));
    assert_null(ko_param_address(c, &p, "hinge.z"));
}

int main(void)
{
    const struct CMUnitTest tests[] = {
        cmocka_unit_test(hinged_jacobian_matches_finite_differences),
        cmocka_unit_test(hinged_jacobian_writes_every_entry),
        cmocka_unit_test(
            hinged_jacobian_matches_finite_differences_on_the_solution_path),
        cmocka_unit_test(hinged_solution_satisfies_ligament_length_and_contact),
        cmocka_unit_test(hinged_forces_scale_linearly_with_quadriceps_force),
        cmocka_unit_test(hinged_rejects_invalid_parameters),
        cmocka_unit_test(hinged_residual_refuses_states_off_the_splines),
        cmocka_unit_test(hinged_outputs_do_not_depend_on_the_last_residual),
        cmocka_unit_test(param_address_resolves_scalars_and_point_coordinates),
    };
    return cmocka_run_group_tests(tests, NULL, NULL);
}
