/*
 * test_report.c - the HTML report and the animation: the drawn geometry
 * of a hinged frame (ko_hinged_pose_of) against the model's own
 * equations at solved frames, the report's refusals of what is not a run,
 * its escaping, and the front it embeds against pareto.csv.
 *
 * The page's behaviour in a browser (points, clicks, slider) is checked by
 * tests/browser/report_test.mjs (CTest: browser_report).
 */
#ifndef _POSIX_C_SOURCE
#define _POSIX_C_SOURCE 200809L
#endif

/* cmocka.h needs these first */
/* clang-format off */
#include <stdarg.h>
#include <stddef.h>
#include <stdint.h>
#include <setjmp.h>
#include <cmocka.h>
/* clang-format on */

#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <sys/stat.h>

#include "kneeopt/hinged.h"
#include "kneeopt/natural.h"
#include "kneeopt/problem.h"
#include "kneeopt/solver.h"
#include "kneeopt/status.h"
#include "report/jsonscan.h"
#include "solve/frame_columns.h"
#include "support/cli_run.h"

#define SRC KO_SOURCE_DIR

static double dist(const double *a, const double *b)
{
    return hypot(a[0] - b[0], a[1] - b[1]);
}

/* ------------------------------------------------------------ geometry */

/* At every solved frame of the thesis sweep the drawn geometry obeys the
 * model's equations (thesis eqs. 28, 32, 34): the femoral and patellar
 * contact points coincide, the three forces on the patella balance, the
 * ligament has its length, |Fq| is the load.  The pose is computed apart
 * from the residual, so this checks its frames and rotations.
 * Tolerances: the solver stops at max |w_i F_i| <= 1e-8 (solver.tol) with
 * weights >= 1 (N rows) and 600 (cm rows): 1e-8 N and 1e-10 cm; 1e-6 is
 * far above that and far below a wrong transform (cm, hundreds of N). */
static void pose_is_the_solved_geometry(void **state)
{
    (void)state;
    ko_problem *p = NULL;
    ko_model *m = NULL;
    char err[512];
    assert_int_equal(ko_problem_load(SRC "/problems/hinged_thesis.yaml", NULL,
                                     0, &p, err, sizeof err),
                     KO_OK);
    assert_int_equal(ko_problem_model(p, &m, err, sizeof err), KO_OK);
    ko_frame *fr = calloc(p->nframes, sizeof *fr);
    assert_non_null(fr);
    assert_int_equal(ko_sweep_run(m, p->theta, NULL, p->fq, p->nframes, p->x0,
                                  p->weights, &p->solver, fr, NULL),
                     KO_OK);
    const ko_hinged_params *hp = p->params;
    size_t solved = 0;
    for (size_t k = 0; k < p->nframes; k++) {
        if (!fr[k].converged)
            continue;
        ko_hinged_pose ps;
        assert_int_equal(
            ko_hinged_pose_of(m, fr[k].theta, fr[k].fq, fr[k].x, &ps), KO_OK);
        assert_true(dist(ps.contact, ps.contact_patella) < 1e-6);
        double sum[2] = {ps.Fq[0] + ps.Fpl[0] + ps.Fr[0],
                         ps.Fq[1] + ps.Fpl[1] + ps.Fr[1]};
        assert_true(hypot(sum[0], sum[1]) < 1e-6 * p->fq);
        assert_true(fabs(dist(ps.lig[0], ps.lig[1]) - hp->lig_length) < 1e-6);
        assert_true(fabs(hypot(ps.Fq[0], ps.Fq[1]) - fr[k].fq) < 1e-9 * fr[k].fq);
        assert_true(fabs(hypot(ps.Fr[0], ps.Fr[1]) - fabs(fr[k].x[KO_HX_FR])) <
                    1e-9 * p->fq);
        /* the femur turns about the hinge: its quadriceps origin keeps
         * its distance from it */
        assert_true(fabs(dist(ps.quad[0], ps.femur_origin) -
                         hypot(hp->quad_origin[0], hp->quad_origin[1])) < 1e-9);
        assert_true(ps.femur_angle == fr[k].theta);
        assert_true(ps.patella_angle == fr[k].x[KO_HX_ALPHA]);
        /* the model's own output cp_x, cp_y is the contact point */
        double cp[2] = {fr[k].out[KO_HO_CP_X], fr[k].out[KO_HO_CP_Y]};
        assert_true(dist(cp, ps.contact) < 1e-6);
        solved++;
    }
    assert_true(solved == p->nframes); /* the thesis sweep converges */

    /* the surfaces: samples run from the first control point to the last
     * (the spline interpolates its knots) */
    double xy[2 * 20];
    assert_int_equal(ko_hinged_surface(m, 0, 20, xy), KO_OK);
    assert_true(dist(xy, hp->femur) < 1e-12);
    assert_true(dist(xy + 38, hp->femur + 2 * (hp->n_femur - 1)) < 1e-12);
    assert_int_equal(ko_hinged_surface(m, 1, 20, xy), KO_OK);
    assert_true(dist(xy, hp->patella) < 1e-12);
    assert_true(dist(xy + 38, hp->patella + 2 * (hp->n_patella - 1)) < 1e-12);

    /* refusals: a state off the splines, NaN, a surface index */
    ko_hinged_pose ps;
    double x[KO_HINGED_NX];
    memcpy(x, fr[0].x, sizeof x);
    x[KO_HX_TP] = -1.0;
    assert_int_equal(ko_hinged_pose_of(m, 0.0, 1000.0, x, &ps), KO_ERR_ARG);
    memcpy(x, fr[0].x, sizeof x);
    x[KO_HX_ALPHA] = NAN;
    assert_int_equal(ko_hinged_pose_of(m, 0.0, 1000.0, x, &ps), KO_ERR_ARG);
    assert_int_equal(ko_hinged_surface(m, 2, 20, xy), KO_ERR_ARG);
    assert_int_equal(ko_hinged_surface(m, 0, 1, xy), KO_ERR_ARG);
    free(fr);
    ko_model_destroy(m);
    ko_problem_destroy(p);

    /* a natural-knee model is not drawn as a hinged one */
    assert_int_equal(ko_problem_load(SRC "/problems/natural_yz.yaml", NULL, 0,
                                     &p, err, sizeof err),
                     KO_OK);
    assert_int_equal(ko_problem_model(p, &m, err, sizeof err), KO_OK);
    double z[KO_MAX_X] = {0};
    assert_int_equal(ko_hinged_pose_of(m, 0.0, 1.0, z, &ps), KO_ERR_ARG);
    ko_model_destroy(m);
    ko_problem_destroy(p);
}

/* The natural knee's drawing at every solved frame of its sweep, against
 * its equations (thesis eqs. 3, 4, 11-20): the patella's PF contact point
 * is the groove ellipse's, the TF contact point lies on the plateau line
 * at the contact table's fraction, the forces balance, the ligament has
 * its length, and the patella's outline is its rectangle.  Tolerances as
 * above (the same solver criterion). */
static void natural_pose_is_the_solved_geometry(void **state)
{
    (void)state;
    ko_problem *p = NULL;
    ko_model *m = NULL;
    char err[512];
    assert_int_equal(ko_problem_load(SRC "/problems/natural_yz.yaml", NULL, 0,
                                     &p, err, sizeof err),
                     KO_OK);
    assert_int_equal(ko_problem_model(p, &m, err, sizeof err), KO_OK);
    ko_frame *fr = calloc(p->nframes, sizeof *fr);
    assert_int_equal(ko_sweep_run(m, p->theta, NULL, p->fq, p->nframes, p->x0,
                                  p->weights, &p->solver, fr, NULL),
                     KO_OK);
    const ko_natural_params *np = p->params;
    int tfx = ko_frames_column(p->cls, "tf_x"), tfy = ko_frames_column(p->cls, "tf_y");
    int pfx = ko_frames_column(p->cls, "pf_x"), pfy = ko_frames_column(p->cls, "pf_y");
    assert_true(tfx >= 0 && tfy >= 0 && pfx >= 0 && pfy >= 0);
    size_t solved = 0;
    for (size_t k = 0; k < p->nframes; k++) {
        if (!fr[k].converged)
            continue;
        ko_natural_pose ps;
        assert_int_equal(
            ko_natural_pose_of(m, fr[k].theta, fr[k].fq, fr[k].x, &ps), KO_OK);
        assert_true(dist(ps.contact, ps.contact_femur) < 1e-6);
        double sum[2] = {ps.Fq[0] + ps.Fpl[0] + ps.Fr[0],
                         ps.Fq[1] + ps.Fpl[1] + ps.Fr[1]};
        assert_true(hypot(sum[0], sum[1]) < 1e-6 * p->fq);
        assert_true(fabs(dist(ps.lig[0], ps.lig[1]) - np->lig_length) < 1e-9);
        /* the TF point on the plateau line: collinear with its ends */
        double u[2] = {ps.plateau[1][0] - ps.plateau[0][0],
                       ps.plateau[1][1] - ps.plateau[0][1]};
        double w[2] = {ps.tf_contact[0] - ps.plateau[0][0],
                       ps.tf_contact[1] - ps.plateau[0][1]};
        assert_true(fabs(u[0] * w[1] - u[1] * w[0]) / hypot(u[0], u[1]) < 1e-6);
        assert_true(fabs(hypot(u[0], u[1]) - np->plateau_length) < 1e-12);
        /* the model's own outputs name the same points */
        double tf[2] = {ko_frames_value(&fr[k], tfx), ko_frames_value(&fr[k], tfy)};
        double pf[2] = {ko_frames_value(&fr[k], pfx), ko_frames_value(&fr[k], pfy)};
        assert_true(dist(tf, ps.tf_contact) < 1e-6);
        assert_true(dist(pf, ps.contact) < 1e-6);
        solved++;
    }
    assert_true(solved == p->nframes);
    double xy[2 * 5];
    assert_int_equal(ko_natural_outline(m, 2, 5, xy), KO_OK);
    assert_true(xy[0] == 0 && xy[1] == 0 && xy[2] == np->pat_thickness &&
                xy[5] == np->pat_length && xy[8] == 0 && xy[9] == 0);
    double e[2 * 9];
    assert_int_equal(ko_natural_outline(m, 1, 9, e), KO_OK);
    assert_true(fabs(e[0] - (np->groove_centre[0] + np->groove_a)) < 1e-12);
    assert_true(fabs(e[5] - (np->groove_centre[1] + np->groove_b)) < 1e-12);
    assert_int_equal(ko_natural_outline(m, 3, 9, e), KO_ERR_ARG);
    free(fr);
    ko_model_destroy(m);
    ko_problem_destroy(p);
}

/* ------------------------------------------------------------ the page */

/* The JSON data block of a page: malloc'd copy, NULL if absent. */
static char *data_block(const char *html)
{
    const char *tag = "<script id=\"ko-data\" type=\"application/json\">";
    const char *b = strstr(html, tag);
    if (!b)
        return NULL;
    b += strlen(tag);
    const char *e = strstr(b, "</script>");
    if (!e)
        return NULL;
    return strndup(b, (size_t)(e - b));
}

static size_t count(const char *s, const char *what)
{
    size_t n = 0;
    for (const char *p = strstr(s, what); p; p = strstr(p + 1, what))
        n++;
    return n;
}

static size_t lines(const char *s)
{
    size_t n = 0;
    for (; *s; s++)
        n += *s == '\n';
    return n;
}

/* Entries of the top-level array key of a checked JSON object (arrays of
 * arrays or objects: counts the top-level elements). */
static size_t array_len(const char *json, const char *key)
{
    size_t b, e;
    if (ko_jscan_get(json, strlen(json), key, &b, &e) != 0)
        return (size_t)-1;
    if (json[b] != '[')
        return (size_t)-1;
    if (e - b == 2)
        return 0;
    size_t n = 1;
    int depth = 0, str = 0;
    for (size_t i = b + 1; i + 1 < e; i++) {
        char c = json[i];
        if (str) {
            if (c == '\\')
                i++;
            else if (c == '"')
                str = 0;
        } else if (c == '"')
            str = 1;
        else if (c == '[' || c == '{')
            depth++;
        else if (c == ']' || c == '}')
            depth--;
        else if (c == ',' && depth == 0)
            n++;
    }
    return n;
}

typedef struct run_dir {
    char tmp[64];
    char dir[256];     /* the search directory */
    char problem[256]; /* its problem file */
} run_dir;

/* A small search of a copy of hinge_design.yaml (2-deg frames) whose name
 * and output directory hold characters that must be escaped in HTML. */
static void make_run(run_dir *r)
{
    make_tmpdir(r->tmp, sizeof r->tmp);
    assert_true(r->tmp[0] != '\0');
    char *text = slurp_file(SRC "/problems/hinge_design.yaml");
    assert_non_null(text);
    int line;
    char *a = edit_line(text, "base:", "base: " SRC "/problems/hinged_thesis.yaml",
                        &line);
    char *b = edit_line(a, "name:", "name: '</script><b>x&\"y'", &line);
    char *c = edit_line(b, "flexion:", "flexion: {start: 0, stop: 90, step: 2}",
                        &line);
    snprintf(r->problem, sizeof r->problem, "%s/design.yaml", r->tmp);
    write_file(r->problem, c);
    free(text);
    free(a);
    free(b);
    free(c);
    snprintf(r->dir, sizeof r->dir, "%s/run <i>&'q", r->tmp);
    cli_result res = cli_run("optimize", r->problem, "-o", r->dir, "--budget",
                             "120", "--quiet", NULL);
    assert_int_equal(res.status, 0);
    cli_free(&res);
}

static void report_embeds_the_front_escaped(void **state)
{
    (void)state;
    run_dir r;
    make_run(&r);
    char out[320];
    snprintf(out, sizeof out, "%s/report.html", r.tmp);
    cli_result res = cli_run("report", r.dir, "-o", out, "--quiet", NULL);
    assert_int_equal(res.status, 0);
    assert_string_equal(res.err, "");
    cli_free(&res);
    char *html = slurp_file(out);
    assert_non_null(html);
    /* the title is HTML-escaped, the data block holds no '<' at all and
     * is valid JSON; only the two real script blocks close */
    assert_non_null(strstr(html, "<title>kneeopt report: &lt;/script&gt;&lt;b&gt;x&amp;&quot;y</title>"));
    assert_int_equal(count(html, "</script>"), 2);
    assert_null(strstr(html, "<b>x"));
    assert_null(strstr(html, "<i>&"));
    char *data = data_block(html);
    assert_non_null(data);
    assert_null(strchr(data, '<'));
    assert_null(strchr(data, '>'));
    size_t at = 0;
    assert_int_equal(ko_jscan_check(data, strlen(data), &at), 0);
    /* the directory's name survives the escaping */
    size_t b, e;
    char dir[300];
    assert_int_equal(ko_jscan_get(data, strlen(data), "dir", &b, &e), 0);
    assert_int_equal(ko_jscan_string(data, b, e, dir, sizeof dir), 0);
    assert_string_equal(dir, r.dir);
    /* as many points and swept designs as pareto.csv has rows */
    char pareto[320];
    snprintf(pareto, sizeof pareto, "%s/pareto.csv", r.dir);
    char *csv = slurp_file(pareto);
    assert_non_null(csv);
    size_t rows = lines(csv) - 1;
    assert_true(rows >= 2);
    assert_int_equal(array_len(data, "front_rows"), rows);
    assert_int_equal(array_len(data, "front"), rows);
    /* the cloud of evaluations.csv is there, and counts every row */
    assert_int_equal(ko_jscan_get(data, strlen(data), "cloud", &b, &e), 0);
    assert_true(strncmp(data + b, "{\"rows\":120,", 12) == 0);
    free(csv);
    free(data);
    free(html);
    assert_int_equal(remove_tmpdir(r.tmp), 0);
}

static void report_refuses_what_is_not_a_run(void **state)
{
    (void)state;
    run_dir r;
    make_run(&r);
    char out[320], path[320];
    snprintf(out, sizeof out, "%s/report.html", r.tmp);

    /* a directory that is no run */
    cli_result res = cli_run("report", r.tmp, "-o", out, NULL);
    assert_int_equal(res.status, 2);
    assert_non_null(strstr(res.err, r.tmp));
    assert_non_null(strstr(res.err, "not a search or study directory"));
    cli_free(&res);
    res = cli_run("report", SRC "/no/such/dir", NULL);
    assert_int_equal(res.status, 2);
    cli_free(&res);
    /* -o naming a directory: a usage error before any work, as sweep's */
    res = cli_run("report", r.dir, "-o", r.tmp, NULL);
    assert_int_equal(res.status, 2);
    assert_non_null(strstr(res.err, "is a directory; name a file"));
    cli_free(&res);
    /* -o naming a file the report reads (the run's own, or the problem
     * file run.json names): refused before it is overwritten, where the
     * report replaced it and the run was lost */
    {
        char f[4][400];
        snprintf(f[0], sizeof f[0], "%s/pareto.csv", r.dir);
        snprintf(f[1], sizeof f[1], "%s/run.json", r.dir);
        snprintf(f[2], sizeof f[2], "%s/evaluations.csv", r.dir);
        snprintf(f[3], sizeof f[3], "%s", r.problem);
        for (int i = 0; i < 4; i++) {
            char *before = slurp_file(f[i]);
            assert_non_null(before);
            res = cli_run("report", r.dir, "-o", f[i], "--quiet", NULL);
            assert_int_equal(res.status, 2);
            assert_non_null(strstr(res.err, "would overwrite"));
            cli_free(&res);
            char *after = slurp_file(f[i]);
            assert_non_null(after);
            assert_string_equal(after, before);
            free(before);
            free(after);
        }
        /* a report under another name in the directory is written, and
         * written again */
        snprintf(f[0], sizeof f[0], "%s/front_report.txt", r.dir);
        for (int k = 0; k < 2; k++) {
            res = cli_run("report", r.dir, "-o", f[0], "--quiet", NULL);
            assert_int_equal(res.status, 0);
            cli_free(&res);
        }
    }

    /* a damaged pareto.csv: a NaN objective, a short row */
    snprintf(path, sizeof path, "%s/pareto.csv", r.dir);
    char *orig = slurp_file(path);
    assert_non_null(orig);
    char *nl = strchr(orig, '\n');
    assert_non_null(nl);
    char *bad = malloc(strlen(orig) + 64);
    /* row 2: the index then NaN in the first design variable */
    const char *row2 = nl + 1;
    const char *comma = strchr(row2, ',');
    snprintf(bad, strlen(orig) + 64, "%.*snan%s", (int)(comma + 1 - orig), orig,
             strchr(comma + 1, ','));
    write_file(path, bad);
    res = cli_run("report", r.dir, "-o", out, NULL);
    assert_int_equal(res.status, 2);
    assert_non_null(strstr(res.err, "pareto.csv:2: hinge.x: 'nan' is not a "
                                    "finite number"));
    cli_free(&res);
    snprintf(bad, strlen(orig) + 64, "%.*s1,2\n", (int)(nl + 1 - orig), orig);
    write_file(path, bad);
    res = cli_run("report", r.dir, "-o", out, NULL);
    assert_int_equal(res.status, 2);
    assert_non_null(strstr(res.err, "pareto.csv:2: 2 fields"));
    cli_free(&res);

    /* an empty front: a report that says so */
    snprintf(bad, strlen(orig) + 64, "%.*s", (int)(nl + 1 - orig), orig);
    write_file(path, bad);
    res = cli_run("report", r.dir, "-o", out, "--quiet", NULL);
    assert_int_equal(res.status, 0);
    cli_free(&res);
    char *html = slurp_file(out);
    char *data = data_block(html);
    assert_int_equal(array_len(data, "front_rows"), 0);
    free(data);
    free(html);
    write_file(path, orig);

    /* a damaged run.json; one whose problem file is gone */
    snprintf(path, sizeof path, "%s/run.json", r.dir);
    char *run = slurp_file(path);
    assert_non_null(run);
    run[strlen(run) / 2] = '\0';
    write_file(path, run);
    res = cli_run("report", r.dir, "-o", out, NULL);
    assert_int_equal(res.status, 2);
    assert_non_null(strstr(res.err, "run.json: damaged: not valid JSON"));
    cli_free(&res);
    free(run);
    char moved[320];
    snprintf(moved, sizeof moved, "%s/moved.yaml", r.tmp);
    res = cli_run("optimize", r.problem, "-o", r.dir, "--budget", "40",
                  "--force", "--quiet", NULL);
    assert_int_equal(res.status, 0);
    cli_free(&res);
    assert_int_equal(rename(r.problem, moved), 0);
    res = cli_run("report", r.dir, "-o", out, NULL);
    assert_int_equal(res.status, 2);
    assert_non_null(strstr(res.err, "--problem FILE"));
    cli_free(&res);
    res = cli_run("report", r.dir, "-o", out, "--problem", moved, "--quiet",
                  NULL);
    assert_int_equal(res.status, 0);
    cli_free(&res);
    /* a problem that is not the run's: every objective differs, and the
     * report says so */
    res = cli_run("report", r.dir, "-o", out, "--problem",
                  SRC "/problems/hinge_design.yaml", NULL);
    assert_int_equal(res.status, 0);
    assert_non_null(strstr(res.err, "warning"));
    cli_free(&res);

    free(orig);
    free(bad);
    assert_int_equal(remove_tmpdir(r.tmp), 0);
}

/* A front of 250 rows: every row is a point, the first 200 get curves
 * and an animation (MAX_FRONT in report.c), and the page stays small. */
static void report_of_a_large_front(void **state)
{
    (void)state;
    run_dir r;
    make_run(&r);
    char path[320], out[320];
    snprintf(path, sizeof path, "%s/pareto.csv", r.dir);
    snprintf(out, sizeof out, "%s/report.html", r.tmp);
    char *orig = slurp_file(path);
    assert_non_null(orig);
    char *nl = strchr(orig, '\n');
    char *row = nl + 1, *rowend = strchr(row, '\n');
    const char *rest = strchr(row, ','); /* the row after its index */
    FILE *f = fopen(path, "w");
    assert_non_null(f);
    fprintf(f, "%.*s", (int)(nl + 1 - orig), orig);
    for (int i = 0; i < 250; i++)
        fprintf(f, "%d%.*s\n", 1000000 + i, (int)(rowend - rest), rest);
    fclose(f);
    cli_result res = cli_run("report", r.dir, "-o", out, "--quiet", NULL);
    assert_int_equal(res.status, 0);
    cli_free(&res);
    char *html = slurp_file(out);
    char *data = data_block(html);
    assert_int_equal(array_len(data, "front_rows"), 250);
    assert_int_equal(array_len(data, "front"), 200);
    assert_true(strlen(html) < 1500000);
    free(data);
    free(html);
    free(orig);
    assert_int_equal(remove_tmpdir(r.tmp), 0);
}

static void report_of_a_shipped_study(void **state)
{
    (void)state;
    char tmp[64], out[128];
    make_tmpdir(tmp, sizeof tmp);
    snprintf(out, sizeof out, "%s/study.html", tmp);
    cli_result res = cli_run("report", SRC "/results/thesis_hinge_ap", "-o",
                             out, "--quiet", NULL);
    assert_int_equal(res.status, 0);
    cli_free(&res);
    char *html = slurp_file(out);
    char *data = data_block(html);
    assert_non_null(data);
    size_t at;
    assert_int_equal(ko_jscan_check(data, strlen(data), &at), 0);
    char *sum = slurp_file(SRC "/results/thesis_hinge_ap/summary.csv");
    assert_int_equal(array_len(data, "cases"), lines(sum) - 1);
    free(sum);
    free(data);
    free(html);
    assert_int_equal(remove_tmpdir(tmp), 0);
}

static void animate_draws_the_design_set(void **state)
{
    (void)state;
    char tmp[64], a[128], b[128];
    make_tmpdir(tmp, sizeof tmp);
    snprintf(a, sizeof a, "%s/a.html", tmp);
    snprintf(b, sizeof b, "%s/b.html", tmp);
    cli_result res = cli_run("animate", SRC "/problems/hinge_design.yaml",
                             "--set", "flexion.step=5", "-o", a, "--quiet",
                             NULL);
    assert_int_equal(res.status, 0);
    cli_free(&res);
    res = cli_run("animate", SRC "/problems/hinge_design.yaml", "--set",
                  "flexion.step=5", "--set", "shape.trochlea=0.06", "-o", b,
                  "--quiet", NULL);
    assert_int_equal(res.status, 0);
    cli_free(&res);
    char *ha = slurp_file(a), *hb = slurp_file(b);
    char *da = data_block(ha), *db = data_block(hb);
    size_t at, b0, e0, b1, e1;
    assert_int_equal(ko_jscan_check(da, strlen(da), &at), 0);
    assert_int_equal(ko_jscan_check(db, strlen(db), &at), 0);
    /* 19 frames (0..90 by 5), every one in the animation */
    assert_int_equal(array_len(da, "theta"), 19);
    /* the shape mode moves the femoral surface drawn */
    assert_int_equal(ko_jscan_get(da, strlen(da), "nominal", &b0, &e0), 0);
    assert_int_equal(ko_jscan_get(db, strlen(db), "nominal", &b1, &e1), 0);
    const char *fa = strstr(da + b0, "\"fem\":"), *fb = strstr(db + b1, "\"fem\":");
    assert_non_null(fa);
    assert_non_null(fb);
    size_t la = strcspn(fa, "]"), lb = strcspn(fb, "]");
    assert_false(la == lb && !memcmp(fa, fb, la));
    assert_non_null(strstr(hb, "shape.trochlea=0.06"));
    free(da);
    free(db);
    free(ha);
    free(hb);

    /* the natural knee is drawn too */
    res = cli_run("animate", SRC "/problems/natural_yz.yaml", "-o", a,
                  "--quiet", NULL);
    assert_int_equal(res.status, 0);
    cli_free(&res);
    ha = slurp_file(a);
    da = data_block(ha);
    assert_int_equal(ko_jscan_check(da, strlen(da), &at), 0);
    assert_non_null(strstr(da, "\"model\":\"natural\""));
    assert_non_null(strstr(da, "\"fem2\":["));
    free(da);
    free(ha);
    /* -o is required */
    res = cli_run("animate", SRC "/problems/hinged_thesis.yaml", NULL);
    assert_int_equal(res.status, 2);
    cli_free(&res);
    assert_int_equal(remove_tmpdir(tmp), 0);
}

/* animate splits --set as sweep and evaluate do (src/cli/point.c): a
 * shape mode the problem does not have is named as such, a design value
 * outside its range is noted, a bad number is refused. */
static void animate_reads_set_as_sweep_does(void **state)
{
    (void)state;
    char tmp[64], a[128];
    make_tmpdir(tmp, sizeof tmp);
    snprintf(a, sizeof a, "%s/a.html", tmp);
    cli_result res = cli_run("animate", SRC "/problems/hinge_design.yaml",
                             "--set", "shape.nosuch=0.01", "-o", a, NULL);
    assert_int_equal(res.status, 2);
    assert_non_null(strstr(res.err, "has no design variable shape.nosuch"));
    cli_free(&res);
    cli_result sw = cli_run("sweep", SRC "/problems/hinge_design.yaml",
                            "--set", "shape.nosuch=0.01", NULL);
    assert_int_equal(sw.status, 2);
    cli_free(&sw);
    res = cli_run("animate", SRC "/problems/hinge_design.yaml", "--set",
                  "shape.trochlea=abc", "-o", a, NULL);
    assert_int_equal(res.status, 2);
    assert_non_null(strstr(res.err, "'abc' is not a finite number"));
    cli_free(&res);
    /* hinge.x range [2.95, 3.95] in hinge_design.yaml */
    res = cli_run("animate", SRC "/problems/hinge_design.yaml", "--set",
                  "flexion.step=10", "--set", "hinge.x=3.99", "-o", a, NULL);
    assert_int_equal(res.status, 0);
    assert_non_null(strstr(res.err, "hinge.x = 3.99 is outside its design "
                                    "range"));
    cli_free(&res);
    assert_int_equal(remove_tmpdir(tmp), 0);
}

/* A `kneeopt simulate` directory has a summary.csv too, but it is no
 * study: the refusal says what it is (not "not a study summary"). */
static void report_names_a_simulate_directory(void **state)
{
    (void)state;
    char tmp[64], dir[128], out[160];
    make_tmpdir(tmp, sizeof tmp);
    snprintf(dir, sizeof dir, "%s/sim", tmp);
    snprintf(out, sizeof out, "%s/sim.html", tmp);
    cli_result res = cli_run("simulate", SRC "/problems/hinged_simulator.yaml",
                             "-o", dir, "--quiet", NULL);
    assert_int_equal(res.status, 0);
    cli_free(&res);
    res = cli_run("report", dir, "-o", out, NULL);
    assert_int_equal(res.status, 2);
    assert_non_null(strstr(res.err, dir));
    assert_non_null(strstr(res.err, "a `kneeopt simulate` output"));
    assert_null(strstr(res.err, "not a study summary"));
    cli_free(&res);
    struct stat sb;
    assert_int_not_equal(stat(out, &sb), 0); /* nothing written */
    assert_int_equal(remove_tmpdir(tmp), 0);
}

int main(void)
{
    const struct CMUnitTest tests[] = {
        cmocka_unit_test(pose_is_the_solved_geometry),
        cmocka_unit_test(natural_pose_is_the_solved_geometry),
        cmocka_unit_test(report_embeds_the_front_escaped),
        cmocka_unit_test(report_refuses_what_is_not_a_run),
        cmocka_unit_test(report_of_a_large_front),
        cmocka_unit_test(report_of_a_shipped_study),
        cmocka_unit_test(animate_draws_the_design_set),
        cmocka_unit_test(animate_reads_set_as_sweep_does),
        cmocka_unit_test(report_names_a_simulate_directory),
    };
    return cmocka_run_group_tests(tests, NULL, NULL);
}
