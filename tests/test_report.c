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
#include "search/store.h"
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

/* A search of a copy of hinge_design.yaml (2-deg frames) whose name and
 * output directory hold characters that must be escaped in HTML: budget
 * designs of algorithm (NULL: Sobol). */
static void make_run_set(run_dir *r, const char *budget, const char *algorithm,
                         const char *set);

static void make_run_of(run_dir *r, const char *budget, const char *algorithm)
{
    make_run_set(r, budget, algorithm, NULL);
}

/* As make_run_of, the problem loaded with --set SET (NULL: none). */
static void make_run_set(run_dir *r, const char *budget, const char *algorithm,
                         const char *set)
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
                             budget, "--quiet", "--algorithm",
                             algorithm ? algorithm : "sobol",
                             set ? "--set" : NULL, set, NULL);
    assert_int_equal(res.status, 0);
    cli_free(&res);
}

/* The small search most tests report: 120 Sobol designs. */
static void make_run(run_dir *r)
{
    make_run_of(r, "120", NULL);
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

/* Regression: a search run with --set was reported from its problem
 * file without the overrides: a warning that the problem had changed,
 * and every Pareto design swept again on the file's own frames.
 * run.json now lists the run's "sets" and the report applies them: here
 * flexion.step=3 makes 31 frames (0..90 deg) where the file's step of 2
 * deg makes 46, so each curve must have 31 points, with no warning. */
static void report_applies_the_runs_set_options(void **state)
{
    (void)state;
    run_dir r;
    make_run_set(&r, "40", NULL, "flexion.step=3");
    char out[320], rj[320];
    snprintf(out, sizeof out, "%s/report.html", r.tmp);
    snprintf(rj, sizeof rj, "%s/run.json", r.dir);
    char *run = slurp_file(rj);
    assert_non_null(run);
    assert_non_null(strstr(run, "\"sets\": [\"flexion.step=3\"]"));
    cli_result res = cli_run("report", r.dir, "-o", out, "--quiet", NULL);
    assert_int_equal(res.status, 0);
    assert_string_equal(res.err, "");
    cli_free(&res);
    char *html = slurp_file(out);
    assert_non_null(html);
    char *data = data_block(html);
    assert_non_null(data);
    const char *c = strstr(data, "\"c\":[[");
    assert_non_null(c);
    size_t points = 1;
    for (c += 6; *c && *c != ']'; c++)
        points += *c == ',';
    assert_int_equal(points, 31);
    /* an item that is not a string is a damaged record, exit 2 */
    int line = 0;
    char *bad = edit_line(run, "  \"sets\":", "  \"sets\": [3],", &line);
    assert_int_not_equal(line, 0);
    write_file(rj, bad);
    res = cli_run("report", r.dir, "-o", out, "--quiet", NULL);
    assert_int_equal(res.status, 2);
    assert_non_null(strstr(res.err, "\"sets\" item 1 is not a string"));
    cli_free(&res);
    free(bad);
    /* nor is a "sets" that is not an array (it was read as no --set:
     * the report swept the file's own frames, exit 0) */
    bad = edit_line(run, "  \"sets\":", "  \"sets\": \"flexion.step=3\",",
                    &line);
    assert_int_not_equal(line, 0);
    write_file(rj, bad);
    res = cli_run("report", r.dir, "-o", out, "--quiet", NULL);
    assert_int_equal(res.status, 2);
    assert_non_null(strstr(res.err, "\"sets\" is not an array of strings"));
    cli_free(&res);
    free(bad);
    free(run);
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

/* ------------------------------------------------------------ the store */

/* A search of 5000 Sobol designs, its evaluations.csv kept: more than the
 * 1,500 feasible designs the cloud draws, so the sample is strided. */
static int store_setup(void **state)
{
    run_dir *r = calloc(1, sizeof *r);
    if (!r)
        return -1;
    make_run_of(r, "5000", NULL);
    *state = r;
    return 0;
}

static int store_teardown(void **state)
{
    run_dir *r = *state;
    int st = remove_tmpdir(r->tmp);
    free(r);
    return st;
}

static unsigned char *read_bin(const char *path, size_t *len)
{
    FILE *f = fopen(path, "rb");
    *len = 0;
    if (!f)
        return NULL;
    fseek(f, 0, SEEK_END);
    long n = ftell(f);
    rewind(f);
    unsigned char *b = malloc((size_t)n + 1);
    *len = b ? fread(b, 1, (size_t)n, f) : 0;
    fclose(f);
    return b;
}

static void write_bin(const char *path, const unsigned char *b, size_t len)
{
    FILE *f = fopen(path, "wb");
    assert_non_null(f);
    assert_int_equal(fwrite(b, 1, len, f), len);
    fclose(f);
}

static uint32_t le32(const unsigned char *p)
{
    return (uint32_t)p[0] | (uint32_t)p[1] << 8 | (uint32_t)p[2] << 16 |
           (uint32_t)p[3] << 24;
}

/* The blocks of a store, read here from the layout store.h documents (a
 * 40-byte header: "KOS1", type, ..., payload length at byte 8, rows at
 * 12, first at 16; the payload; an 8-byte checksum), not by its reader. */
typedef struct blk {
    size_t off;
    int type;
    uint32_t rows;
    uint32_t first; /* (the low word: these runs are small) */
} blk;

static size_t blocks_of(const unsigned char *b, size_t len, blk *out,
                        size_t max)
{
    size_t n = 0;
    for (size_t off = 0; off + 48 <= len && n < max;) {
        assert_memory_equal(b + off, "KOS1", 4);
        out[n].off = off;
        out[n].type = b[off + 4];
        out[n].rows = le32(b + off + 12);
        out[n].first = le32(b + off + 16);
        n++;
        off += 48 + le32(b + off + 8);
    }
    return n;
}

/* The page's data block of `kneeopt report DIR` (exit status 0), and its
 * standard error in *err (malloc'd) if not NULL. */
static char *report_data(const run_dir *r, const char *name, char **err)
{
    char out[320];
    snprintf(out, sizeof out, "%s/%s", r->tmp, name);
    cli_result res = cli_run("report", r->dir, "-o", out, NULL);
    if (res.status != 0)
        fprintf(stderr, "%s", res.err);
    assert_int_equal(res.status, 0);
    if (err)
        *err = strdup(res.err);
    cli_free(&res);
    char *html = slurp_file(out);
    assert_non_null(html);
    char *data = data_block(html);
    assert_non_null(data);
    free(html);
    return data;
}

/* The value of key in the data block, as its text (malloc'd). */
static char *value_of(const char *data, const char *key)
{
    size_t b, e;
    if (ko_jscan_get(data, strlen(data), key, &b, &e) != 0)
        return NULL;
    return strndup(data + b, e - b);
}

/* Row k of a cloud array of arrays of numbers ("[[..],[..]]"): its value
 * j, NaN if there is none. */
static double cloud_value(const char *arr, size_t k, int j)
{
    const char *s = arr + 1;
    for (size_t i = 0; i < k && s; i++)
        s = strchr(s + 1, '[');
    if (!s || *s != '[')
        return NAN;
    s++;
    for (int i = 0; i < j && s; i++)
        s = strchr(s, ',') ? strchr(s, ',') + 1 : NULL;
    return s ? strtod(s, NULL) : NAN;
}

/* Without evaluations.csv (a budget above 1,000,000 or --no-csv keeps
 * none) the report reads evaluations.bin, and draws what it drew from the
 * CSV: the same cloud points, counts and variables (the Sobol designs
 * made again from their index).  The counts and the sample are also
 * checked against this test's own reading of evaluations.csv: every row
 * counted, feasible row k * s drawn as the k-th point, s = ceil(n / 1500). */
static void report_reads_the_store_as_the_csv(void **state)
{
    run_dir *r = *state;
    char csvp[320], moved[320];
    snprintf(csvp, sizeof csvp, "%s/evaluations.csv", r->dir);
    snprintf(moved, sizeof moved, "%s/evaluations.csv.away", r->tmp);
    char *csv = slurp_file(csvp);
    assert_non_null(csv);
    int fcol = csv_column(csv, "feasible"), xcol = csv_column(csv, "hinge.x");
    assert_true(fcol > 0 && xcol > 0);
    size_t rows = 0, nfeas = 0, cap = 8192;
    double *fx = malloc(cap * sizeof *fx); /* hinge.x of the feasible rows */
    assert_non_null(fx);
    for (const char *l = strchr(csv, '\n') + 1; *l; l = strchr(l, '\n') + 1) {
        const char *f = l, *x = NULL;
        for (int c = 0; c < fcol; c++, f = strchr(f, ',') + 1)
            if (c == xcol)
                x = f;
        rows++;
        if (*f == '1') {
            assert_true(nfeas < cap);
            fx[nfeas++] = strtod(x, NULL);
        }
    }
    assert_int_equal(rows, 5000);
    assert_true(nfeas > 1500); /* or the sample is not strided */
    const size_t stride = (nfeas + 1499) / 1500;

    char *a = report_data(r, "a.html", NULL);
    assert_int_equal(rename(csvp, moved), 0);
    char *berr = NULL;
    char *b = report_data(r, "b.html", &berr);
    assert_int_equal(rename(moved, csvp), 0);
    assert_null(strstr(berr, "warning")); /* the store is sound */
    char *sa = value_of(a, "cloud_source"), *sb = value_of(b, "cloud_source");
    assert_string_equal(sa, "\"evaluations.csv\"");
    assert_string_equal(sb, "\"evaluations.bin\"");
    char *ca = value_of(a, "cloud"), *cb = value_of(b, "cloud");
    assert_non_null(ca);
    assert_non_null(cb);
    assert_string_equal(ca, cb); /* points, details, counts: byte for byte */
    char head[96];
    snprintf(head, sizeof head,
             "{\"rows\":5000,\"feasible_rows\":%zu,\"variables\":true,", nfeas);
    assert_true(strncmp(cb, head, strlen(head)) == 0);
    char *feas = value_of(cb, "feasible");
    assert_non_null(feas);
    size_t drawn = array_len(cb, "feasible");
    assert_int_equal(drawn, (nfeas + stride - 1) / stride);
    /* the k-th point is feasible row k * stride (6 significant digits) */
    for (size_t k = 0; k < drawn; k += drawn / 7) {
        double want = fx[k * stride], got = cloud_value(feas, k, 0);
        assert_true(fabs(got - want) <= 1e-5 * fabs(want));
    }
    /* the counts per reason sum to the infeasible rows */
    char *counts = value_of(cb, "counts");
    assert_non_null(counts);
    size_t sum = 0;
    for (const char *c = strchr(counts, ':'); c; c = strchr(c + 1, ':'))
        sum += strtoul(c + 1, NULL, 10);
    assert_int_equal(sum, rows - nfeas);
    free(counts);
    free(feas);
    free(ca);
    free(cb);
    free(sa);
    free(sb);
    free(berr);
    free(a);
    free(b);
    free(fx);
    free(csv);
}

/* A damaged store: a damaged block before the end stops the report with
 * exit 2 naming the file, the block and its byte offset; a last block
 * cut short (a run killed while writing) is the end of the store, as for
 * --resume, and the report draws the designs before it and says so; an
 * empty file, random bytes and a header claiming a huge block are
 * refused; a store of another run than run.json's is refused. */
static void report_of_a_damaged_or_torn_store(void **state)
{
    run_dir *r = *state;
    char csvp[320], moved[320], binp[320], runp[320], out[320];
    snprintf(csvp, sizeof csvp, "%s/evaluations.csv", r->dir);
    snprintf(moved, sizeof moved, "%s/evaluations.csv.away", r->tmp);
    snprintf(binp, sizeof binp, "%s/evaluations.bin", r->dir);
    snprintf(runp, sizeof runp, "%s/run.json", r->dir);
    snprintf(out, sizeof out, "%s/c.html", r->tmp);
    assert_int_equal(rename(csvp, moved), 0);
    size_t len;
    unsigned char *orig = read_bin(binp, &len), *bad = malloc(len + 1);
    assert_non_null(orig);
    assert_non_null(bad);
    blk bl[256];
    size_t nb = blocks_of(orig, len, bl, 256);
    assert_true(nb >= 5 && nb < 256);
    size_t last = nb - 1, mid = 0;
    for (size_t k = 2; k < last; k++)
        if (bl[k].type == 'R' && !mid && bl[k].first > 1000)
            mid = k;
    assert_true(mid > 0 && bl[last].type == 'R');
    char want[400];

    /* a byte of a rows block in the middle */
    memcpy(bad, orig, len);
    bad[bl[mid].off + 40 + 5] ^= 0x10;
    write_bin(binp, bad, len);
    cli_result res = cli_run("report", r->dir, "-o", out, NULL);
    assert_int_equal(res.status, 2);
    snprintf(want, sizeof want, "%s: block %zu (at byte %zu of %zu", binp,
             mid, bl[mid].off, len);
    assert_non_null(strstr(res.err, want));
    cli_free(&res);

    /* the last block cut short: the rows before it are drawn */
    write_bin(binp, orig, bl[last].off + 45);
    char *err = NULL;
    char *data = report_data(r, "c.html", &err);
    snprintf(want, sizeof want, "cut short at byte %zu", bl[last].off);
    assert_non_null(strstr(err, want));
    char *cl = value_of(data, "cloud");
    char head[64];
    snprintf(head, sizeof head, "{\"rows\":%u,", (unsigned)bl[last].first);
    assert_true(strncmp(cl, head, strlen(head)) == 0);
    free(cl);
    free(data);
    free(err);

    /* empty, random bytes, a huge block length (its header's checksum
     * made right, so that the length itself is what is refused) */
    write_bin(binp, orig, 0);
    res = cli_run("report", r->dir, "-o", out, NULL);
    assert_int_equal(res.status, 2);
    assert_non_null(strstr(res.err, "evaluations.bin: empty"));
    cli_free(&res);
    uint64_t x = 88172645463325252ULL; /* xorshift64 */
    for (size_t i = 0; i < len; i++) {
        x ^= x << 13;
        x ^= x >> 7;
        x ^= x << 17;
        bad[i] = (unsigned char)x;
    }
    write_bin(binp, bad, len);
    res = cli_run("report", r->dir, "-o", out, NULL);
    assert_int_equal(res.status, 2);
    assert_non_null(strstr(res.err, "block 0 (at byte 0 of"));
    cli_free(&res);
    memcpy(bad, orig, len);
    unsigned char *h = bad + bl[mid].off;
    const uint32_t huge = KO_STORE_MAX_PAYLOAD + 1;
    for (int i = 0; i < 4; i++)
        h[8 + i] = (unsigned char)(huge >> (8 * i));
    uint64_t sum = ko_store_checksum(h, 32);
    for (int i = 0; i < 8; i++)
        h[32 + i] = (unsigned char)(sum >> (8 * i));
    write_bin(binp, bad, len);
    res = cli_run("report", r->dir, "-o", out, NULL);
    assert_int_equal(res.status, 2);
    snprintf(want, sizeof want, "block %zu (at byte %zu of %zu", mid,
             bl[mid].off, len);
    assert_non_null(strstr(res.err, want));
    assert_non_null(strstr(res.err, "unknown type or size"));
    cli_free(&res);
    write_bin(binp, orig, len);

    /* run.json of another run (another seed) beside this store */
    char *run = slurp_file(runp);
    assert_non_null(run);
    char *seed = strstr(run, "\"seed\": 1,");
    assert_non_null(seed);
    char *other = strdup(run);
    other[seed - run + 8] = '7';
    write_file(runp, other);
    res = cli_run("report", r->dir, "-o", out, NULL);
    assert_int_equal(res.status, 2);
    assert_non_null(strstr(res.err, "is not of the run run.json describes: "
                                    "its seed is 1, run.json's 7"));
    cli_free(&res);
    write_file(runp, run);
    free(other);
    free(run);
    assert_int_equal(rename(moved, csvp), 0);
    free(bad);
    free(orig);
}

/* A sampler's designs are made again from the bounds of the problem
 * file: given one whose bounds have changed since the run (hinge.x's
 * interval moved), they would not be the designs evaluated.  They are
 * checked against pareto.csv's (its index and full-precision values):
 * here they differ, so the cloud is drawn with its objectives only and
 * the warning names the design and the variable that differ, where
 * before the report drew every point at a hinge.x the run never tried. */
static void report_of_a_store_with_changed_bounds(void **state)
{
    run_dir *r = *state;
    char csvp[320], moved[320], prob[320], out[320];
    snprintf(csvp, sizeof csvp, "%s/evaluations.csv", r->dir);
    snprintf(moved, sizeof moved, "%s/evaluations.csv.away", r->tmp);
    snprintf(prob, sizeof prob, "%s/moved_bounds.yaml", r->tmp);
    snprintf(out, sizeof out, "%s/d.html", r->tmp);
    char *text = slurp_file(r->problem);
    assert_non_null(text);
    const char *key = "    - {key: hinge.x, lower: 2.95, upper: 3.95}";
    assert_non_null(strstr(text, key)); /* the shipped bounds */
    int line;
    char *moved_text =
        edit_line(text, key, "    - {key: hinge.x, lower: 3.0, upper: 3.5}",
                  &line);
    assert_true(line > 0);
    write_file(prob, moved_text);
    assert_int_equal(rename(csvp, moved), 0);
    cli_result res = cli_run("report", r->dir, "--problem", prob, "-o", out,
                             NULL);
    assert_int_equal(rename(moved, csvp), 0);
    if (res.status != 0)
        fprintf(stderr, "%s", res.err);
    assert_int_equal(res.status, 0);
    assert_non_null(strstr(res.err, "they are not the run's (design "));
    assert_non_null(strstr(res.err, "has hinge.x = "));
    assert_non_null(strstr(res.err, "objectives only"));
    cli_free(&res);
    char *html = slurp_file(out);
    assert_non_null(html);
    char *data = data_block(html);
    assert_non_null(data);
    char *cl = value_of(data, "cloud");
    assert_non_null(cl);
    assert_true(strncmp(cl, "{\"rows\":5000,", 13) == 0);
    assert_non_null(strstr(cl, "\"variables\":false"));
    assert_non_null(strstr(cl, "\"feasible\":[[null,null,null,null,null,"));
    free(cl);
    free(data);
    free(html);
    free(moved_text);
    free(text);
}

/* A store beside the run.json of another run of the same problem and
 * seed but another algorithm (an lhs run's record over this Sobol run's
 * store) is refused, as one of another seed is: before, its rows were
 * drawn as the run's. */
static void report_refuses_a_store_of_another_algorithm(void **state)
{
    run_dir *r = *state;
    char csvp[320], moved[320], runp[320], out[320];
    snprintf(csvp, sizeof csvp, "%s/evaluations.csv", r->dir);
    snprintf(moved, sizeof moved, "%s/evaluations.csv.away", r->tmp);
    snprintf(runp, sizeof runp, "%s/run.json", r->dir);
    snprintf(out, sizeof out, "%s/e.html", r->tmp);
    char *run = slurp_file(runp);
    assert_non_null(run);
    int line;
    char *other = edit_line(run, "  \"algorithm\": \"sobol\",",
                            "  \"algorithm\": \"lhs\",", &line);
    assert_true(line > 0);
    write_file(runp, other);
    assert_int_equal(rename(csvp, moved), 0);
    cli_result res = cli_run("report", r->dir, "-o", out, NULL);
    assert_int_equal(rename(moved, csvp), 0);
    write_file(runp, run);
    assert_int_equal(res.status, 2);
    assert_non_null(strstr(res.err, "is not of the run run.json describes: "
                                    "it was written by algorithm sobol, "
                                    "run.json's is lhs"));
    cli_free(&res);
    free(other);
    free(run);
}

/* An evaluations.bin that is not a regular file (a directory, a link to
 * nothing, a device) is exit status 2 naming it, not a report without
 * the other evaluations as if the run had kept none; before, the page
 * was written with no cloud and exit status 0. */
static void report_refuses_a_store_that_is_no_file(void **state)
{
    run_dir *r = *state;
    char csvp[320], moved[320], binp[320], binaway[320], out[320];
    snprintf(csvp, sizeof csvp, "%s/evaluations.csv", r->dir);
    snprintf(moved, sizeof moved, "%s/evaluations.csv.away", r->tmp);
    snprintf(binp, sizeof binp, "%s/evaluations.bin", r->dir);
    snprintf(binaway, sizeof binaway, "%s/evaluations.bin.away", r->tmp);
    snprintf(out, sizeof out, "%s/f.html", r->tmp);
    assert_int_equal(rename(csvp, moved), 0);
    assert_int_equal(rename(binp, binaway), 0);
    for (int k = 0; k < 3; k++) {
        if (k == 0)
            assert_int_equal(mkdir(binp, 0755), 0);
        else
            assert_int_equal(
                symlink(k == 1 ? "no such store" : "/dev/null", binp), 0);
        cli_result res = cli_run("report", r->dir, "-o", out, NULL);
        assert_int_equal(k == 0 ? rmdir(binp) : unlink(binp), 0);
        assert_int_equal(res.status, 2);
        char want[400];
        snprintf(want, sizeof want, "%s: not a regular file", binp);
        assert_non_null(strstr(res.err, want));
        cli_free(&res);
    }
    assert_int_equal(rename(binaway, binp), 0);
    assert_int_equal(rename(moved, csvp), 0);
}

/* An optimizer's rows keep their design vectors (it cannot make them
 * again): the store's cloud is the CSV's too. */
static void report_reads_an_optimizers_store(void **state)
{
    (void)state;
    run_dir r;
    make_run_of(&r, "300", "nlopt:cobyla");
    char csvp[320];
    snprintf(csvp, sizeof csvp, "%s/evaluations.csv", r.dir);
    char *a = report_data(&r, "a.html", NULL);
    assert_int_equal(unlink(csvp), 0);
    char *b = report_data(&r, "b.html", NULL);
    char *ca = value_of(a, "cloud"), *cb = value_of(b, "cloud");
    assert_non_null(ca);
    assert_non_null(cb);
    assert_string_equal(ca, cb);
    assert_true(strncmp(cb, "{\"rows\":300,", 12) == 0);
    assert_non_null(strstr(cb, "\"variables\":true"));
    free(ca);
    free(cb);
    free(a);
    free(b);
    assert_int_equal(remove_tmpdir(r.tmp), 0);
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
        cmocka_unit_test(report_reads_an_optimizers_store),
        cmocka_unit_test(report_applies_the_runs_set_options),
    };
    const struct CMUnitTest store_tests[] = {
        cmocka_unit_test(report_reads_the_store_as_the_csv),
        cmocka_unit_test(report_of_a_damaged_or_torn_store),
        cmocka_unit_test(report_of_a_store_with_changed_bounds),
        cmocka_unit_test(report_refuses_a_store_of_another_algorithm),
        cmocka_unit_test(report_refuses_a_store_that_is_no_file),
    };
    int failed = cmocka_run_group_tests(tests, NULL, NULL);
    return failed + cmocka_run_group_tests_name("store", store_tests,
                                                store_setup, store_teardown);
}
