/*
 * test_gradient.c - design gradients through the equilibrium (issue 7).
 *
 * ko_design_gradient differentiates the smooth vector (per-frame
 * objective values, contact and patellar-angle margins) by the implicit
 * function theorem.  Checked here against central finite differences of
 * whole sweeps (every frame re-solved by Newton, nothing shared with the
 * gradient code but the model), for every kind of design variable - scalar
 * geometry keys (hinge, ligament length, an attachment point), the
 * quadriceps force, and spline shape modes of both surfaces - in both
 * models, at several designs, and under the virtual rig's load (Fq and Fr
 * at equal task, load.mode rig).
 *
 * Tolerance: 1e-6 relative to the largest derivative of the same block
 * (an objective's or a margin's rows) with respect to the same variable.
 * The sweep differences use h = 1e-4 of the variable's range: truncation
 * O(h^2) ~ 1e-8, solver noise (residual about 1e-12 at convergence) over h
 * ~ 1e-8; the gradient itself is first order in its step of 1e-7, so both
 * sit well inside 1e-6.
 */
#include <setjmp.h>
#include <stdarg.h>
#include <stddef.h>
#include <stdint.h>
#include <cmocka.h>

#include <math.h>

#include "kneeopt/design.h"
#include "kneeopt/problem.h"
#include "kneeopt/status.h"
#include "support/cli_run.h"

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

static const char hinged_design[] =
    "base: " KO_SOURCE_DIR "/problems/hinged_thesis.yaml\n"
    "name: grad_hinged\n"
    "flexion: {start: 0, stop: 90, step: 2}\n"
    "design:\n"
    "  variables:\n"
    "    - {key: hinge.x, lower: 2.95, upper: 3.95}\n"
    "    - {key: hinge.y, lower: 5.5, upper: 6.5}\n"
    "    - {key: ligament.length, lower: 6.6, upper: 7.3}\n"
    "    - {key: quadriceps.force, lower: 800, upper: 1200}\n"
    "    - {key: ligament.insertion.x, lower: -0.5, upper: 0.5}\n"
    "    - {key: shape.troch, lower: -0.08, upper: 0.08}\n"
    "    - {key: shape.pat, lower: -0.05, upper: 0.05}\n"
    "  shape_modes:\n"
    "    - {name: troch, surface: femur.points, points: [9, 10, 11, 12, 13],"
    " weights: [0.5, 1, 1, 1, 0.5]}\n"
    "    - {name: pat, surface: patella.points, points: [3, 4, 5, 6, 7],"
    " weights: [0.5, 1, 1, 1, 0.5]}\n"
    "  objectives:\n"
    "    - {name: ma_eff_mean, quantity: ma_eff, aggregate: mean, sense: "
    "maximize}\n"
    "    - {name: Fr_max, quantity: Fr, aggregate: max, sense: minimize}\n"
    "    - {name: fpl_min, quantity: Fpl, aggregate: min, sense: maximize,"
    " per_fq: true}\n"
    "  constraints:\n"
    "    contact_margin: 0.1\n"
    "    patellar_angle: {min: -30, max: 80}\n";

static const char natural_design[] =
    "base: " KO_SOURCE_DIR "/problems/natural_yz.yaml\n"
    "name: grad_natural\n"
    "flexion: {start: 0, stop: 90, step: 3}\n"
    "design:\n"
    "  variables:\n"
    "    - {key: ligament.length, lower: 6.2, upper: 6.8}\n"
    "    - {key: tibia.slope, lower: 4, upper: 12}\n"
    "    - {key: femur.groove.centre.x, lower: 0.1, upper: 0.4}\n"
    "    - {key: tubercle.length, lower: 0, upper: 0.5}\n"
    "    - {key: quadriceps.force, lower: 200, upper: 300}\n"
    "  objectives:\n"
    "    - {name: ma_eff_mean, quantity: ma_eff, aggregate: mean, sense: "
    "maximize}\n"
    "    - {name: Fr_max, quantity: Fr, aggregate: max, sense: minimize}\n"
    "  constraints:\n"
    "    contact_margin: 0\n";

/* Under the virtual Oxford rig (issue 10 part 5): the quadriceps force
 * of each frame is M_rig / ma_eff, so the objectives on Fq and Fr carry
 * the derivative of 1 / ma_eff as well. */
static const char rig_design[] =
    "base: " KO_SOURCE_DIR "/problems/hinged_thesis.yaml\n"
    "name: grad_rig\n"
    "flexion: {start: 0, stop: 90, step: 2}\n"
    "load:\n"
    "  mode: rig\n"
    "  rig: {load: 200, thigh: 42, shank: 40, hip_offset: 3}\n"
    "design:\n"
    "  variables:\n"
    "    - {key: hinge.x, lower: 2.95, upper: 3.95}\n"
    "    - {key: hinge.y, lower: 5.5, upper: 6.5}\n"
    "    - {key: ligament.length, lower: 6.6, upper: 7.3}\n"
    "    - {key: shape.troch, lower: -0.08, upper: 0.08}\n"
    "  shape_modes:\n"
    "    - {name: troch, surface: femur.points, points: [9, 10, 11, 12, 13],"
    " weights: [0.5, 1, 1, 1, 0.5]}\n"
    "  objectives:\n"
    "    - {name: Fq_max, quantity: Fq, aggregate: max, sense: minimize}\n"
    "    - {name: Fr_max, quantity: Fr, aggregate: max, sense: minimize}\n"
    "    - {name: Fq_mean, quantity: Fq, aggregate: mean, sense: minimize}\n"
    "    - {name: Fr_at_60, quantity: Fr, aggregate: at, angle: 60,"
    " sense: minimize}\n"
    "  constraints:\n"
    "    contact_margin: 0.1\n"
    "    patellar_angle: {min: -30, max: 80}\n";

static ko_problem *load(const char *name, const char *text)
{
    char path[400], err[1024] = "";
    snprintf(path, sizeof path, "%s/%s", tmpdir, name);
    write_file(path, text);
    ko_problem *p = NULL;
    int st = ko_problem_load(path, NULL, 0, &p, err, sizeof err);
    if (st != KO_OK)
        fprintf(stderr, "%s\n", err);
    assert_int_equal(st, KO_OK);
    assert_int_equal(ko_design_prepare(p, NULL, err, sizeof err), KO_OK);
    return p;
}

/* The smooth vector of design v from a full sweep. */
static void sweep_values(const ko_problem *p, ko_design_ws *ws, const double *v,
                         double *val)
{
    ko_design_eval e;
    assert_int_equal(ko_design_evaluate(p, v, ws, &e), KO_OK);
    assert_int_equal((int)e.nconverged, (int)p->nframes);
    ko_design_smooth_values(p, ws, &e, val);
}

/* Compares the gradient at design v with central differences; returns
 * the worst relative error met. */
static double check_design(const ko_problem *p, const double *v)
{
    const ko_design_def *d = p->design;
    ko_smooth_layout lay;
    const int n = ko_design_smooth_layout(p, &lay), nv = d->nvars;
    ko_design_ws *ws;
    assert_int_equal(ko_design_ws_create(p, &ws), KO_OK);
    double *val = malloc((size_t)n * sizeof *val),
           *dval = malloc((size_t)nv * (size_t)n * sizeof *dval),
           *vp = malloc((size_t)n * sizeof *vp),
           *vm = malloc((size_t)n * sizeof *vm);
    ko_design_eval e;
    assert_int_equal(ko_design_evaluate(p, v, ws, &e), KO_OK);
    assert_int_equal((int)e.nconverged, (int)p->nframes);
    ko_design_smooth_values(p, ws, &e, val);
    assert_int_equal(ko_design_gradient(p, ws, v, &e, val, dval), KO_OK);

    /* the blocks: each objective's rows, then the margins by family */
    int starts[KO_MAX_OBJ + 8], nb = 0;
    for (int i = 0; i < d->nobj; i++)
        starts[nb++] = lay.obj_off[i];
    starts[nb++] = lay.cons_off;     /* failed frames: always 0 */
    starts[nb++] = lay.cons_off + 1; /* contact margins ... */
    if (d->alpha_limits)
        starts[nb++] = lay.cons_off + lay.cons_n - 2 * (int)p->nframes -
                       (d->curvature_check && d->nmodes > 0);
    starts[nb] = n;
    double worst = 0.0;
    for (int j = 0; j < nv; j++) {
        double h = 1e-4 * (d->vars[j].upper - d->vars[j].lower);
        double w[KO_MAX_DVARS];
        memcpy(w, v, (size_t)nv * sizeof *w);
        w[j] = v[j] + h;
        sweep_values(p, ws, w, vp);
        w[j] = v[j] - h;
        sweep_values(p, ws, w, vm);
        for (int b = 0; b < nb; b++) {
            /* the block's largest derivative, floored at its values'
             * size over the variable's range (a derivative that is 0 in
             * exact arithmetic, as of a moment arm by the quadriceps
             * force, is then compared with that, not with round-off) */
            double scale = 0.0, size = 0.0;
            for (int i = starts[b]; i < starts[b + 1]; i++) {
                scale = fmax(scale, fabs(vp[i] - vm[i]) / (2 * h));
                size = fmax(size, fabs(val[i]));
            }
            scale = fmax(scale, size / (d->vars[j].upper - d->vars[j].lower));
            for (int i = starts[b]; i < starts[b + 1]; i++) {
                double fd = (vp[i] - vm[i]) / (2 * h);
                double g = dval[(size_t)j * (size_t)n + (size_t)i];
                assert_true(isfinite(g));
                double err = scale > 0.0 ? fabs(g - fd) / scale : fabs(g);
                if (err > 1e-6)
                    fprintf(stderr,
                            "%s: var %s row %d (block %d): gradient %.10g, "
                            "differences %.10g, block scale %.3g\n",
                            p->name, d->vars[j].key, i, b, g, fd, scale);
                worst = fmax(worst, err);
            }
        }
    }
    print_message("%s: worst relative difference %.2e\n", p->name, worst);
    free(val), free(dval), free(vp), free(vm);
    ko_design_ws_destroy(ws);
    return worst;
}

static void hinged_gradient_matches_sweep_differences(void **state)
{
    (void)state;
    ko_problem *p = load("hinged.yaml", hinged_design);
    double v[KO_MAX_DVARS];
    ko_design_nominal(p, v);
    assert_true(check_design(p, v) <= 1e-6);
    /* two designs away from the nominal, shapes of both surfaces moved */
    const double a[7] = {3.7, 5.8, 7.1, 900, 0.2, 0.04, -0.02};
    const double b[7] = {3.2, 6.1, 6.9, 1100, -0.1, -0.03, 0.01};
    assert_true(check_design(p, a) <= 1e-6);
    assert_true(check_design(p, b) <= 1e-6);
    ko_problem_destroy(p);
}

static void natural_gradient_matches_sweep_differences(void **state)
{
    (void)state;
    ko_problem *p = load("natural.yaml", natural_design);
    double v[KO_MAX_DVARS];
    ko_design_nominal(p, v);
    v[3] = 0.1; /* the nominal tubercle length 0 sits on its key's bound */
    assert_true(check_design(p, v) <= 1e-6);
    const double a[5] = {6.7, 10, 0.3, 0.3, 280};
    assert_true(check_design(p, a) <= 1e-6);
    ko_problem_destroy(p);
}

static void rig_gradient_matches_sweep_differences(void **state)
{
    (void)state;
    ko_problem *p = load("rig.yaml", rig_design);
    double v[KO_MAX_DVARS];
    ko_design_nominal(p, v);
    assert_true(check_design(p, v) <= 1e-6);
    const double a[4] = {3.2, 6.1, 6.9, -0.03};
    assert_true(check_design(p, a) <= 1e-6);
    ko_problem_destroy(p);
}

static void failed_design_has_no_gradient(void **state)
{
    (void)state;
    ko_problem *p = load("hinged2.yaml", hinged_design);
    ko_smooth_layout lay;
    const int n = ko_design_smooth_layout(p, &lay);
    ko_design_ws *ws;
    assert_int_equal(ko_design_ws_create(p, &ws), KO_OK);
    /* the hinge far anterior with the shortest ligament: the patella
     * leaves its surface within the sweep */
    const double v[7] = {2.95, 6.5, 6.6, 1000, 0, 0.08, 0.05};
    ko_design_eval e;
    assert_int_equal(ko_design_evaluate(p, v, ws, &e), KO_OK);
    double *val = malloc((size_t)n * sizeof *val),
           *dval = malloc(7 * (size_t)n * sizeof *dval);
    ko_design_smooth_values(p, ws, &e, val);
    if (e.nconverged < p->nframes) {
        assert_true(val[lay.cons_off] > 1.0); /* failed row violated */
        assert_int_equal(ko_design_gradient(p, ws, v, &e, val, dval), 1);
        for (int i = 0; i < 7 * n; i++)
            assert_true(dval[i] == 0.0);
    } else {
        /* this design converges after all: the check above must not
         * silently pass; make the test say so */
        fail_msg("the chosen design converges; pick one that fails");
    }
    for (int i = 0; i < n; i++)
        assert_true(isfinite(val[i]));
    free(val), free(dval);
    ko_design_ws_destroy(ws);
    ko_problem_destroy(p);
}

/* Regression (review of issue 7): a per-N worst-case objective (fpl_min
 * here) read the quadriceps force of the frame before the buffer when no
 * frame converged.  The values must be finite, the failed-frame row 2. */
static void design_failing_at_its_first_frame_has_finite_values(void **state)
{
    (void)state;
    ko_problem *p = load("hinged3.yaml", hinged_design);
    ko_smooth_layout lay;
    const int n = ko_design_smooth_layout(p, &lay);
    ko_design_ws *ws;
    assert_int_equal(ko_design_ws_create(p, &ws), KO_OK);
    /* the femoral contact runs off its surface at 0 deg */
    const double v[7] = {3.8, 5.7, 7.1, 950, 0.0, 0.05, 0.02};
    ko_design_eval e;
    assert_int_equal(ko_design_evaluate(p, v, ws, &e), KO_OK);
    assert_int_equal((int)e.nconverged, 0);
    double *val = malloc((size_t)n * sizeof *val);
    ko_design_smooth_values(p, ws, &e, val);
    for (int i = 0; i < n; i++)
        assert_true(isfinite(val[i]));
    assert_true(val[lay.cons_off] == 2.0);
    free(val);
    ko_design_ws_destroy(ws);
    ko_problem_destroy(p);
}

int main(void)
{
    const struct CMUnitTest tests[] = {
        cmocka_unit_test(hinged_gradient_matches_sweep_differences),
        cmocka_unit_test(natural_gradient_matches_sweep_differences),
        cmocka_unit_test(rig_gradient_matches_sweep_differences),
        cmocka_unit_test(failed_design_has_no_gradient),
        cmocka_unit_test(design_failing_at_its_first_frame_has_finite_values),
    };
    return cmocka_run_group_tests(tests, setup, teardown);
}
