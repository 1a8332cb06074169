/*
 * test_plots.c - the static plots read back as XML (issue 11, part 4):
 * units on the axes, the nominal design marked and labelled on front.svg,
 * one marker per row of pareto.csv, a three-objective front drawn as a
 * projection of points with a note, failed frames of a sweep shown as
 * gaps with markers over the whole flexion range, and a 110-case study
 * drawn case by case with a colour bar instead of a cut legend.
 */
#include <setjmp.h>
#include <stdarg.h>
#include <stddef.h>
#include <stdint.h>

#include <cmocka.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include "support/cli_run.h"
#include "support/svg_read.h"

#define DESIGN KO_SOURCE_DIR "/problems/hinge_design.yaml"
#define THESIS KO_SOURCE_DIR "/problems/hinged_thesis.yaml"

static int count_lines(const char *s)
{
    int n = 0;
    for (; s && *s; s++)
        n += *s == '\n';
    return n;
}

static char *in(const char *dir, const char *name)
{
    static char buf[4][256];
    static int k;
    k = (k + 1) % 4;
    snprintf(buf[k], sizeof buf[k], "%s/%s", dir, name);
    return buf[k];
}

static void front_has_units_the_nominal_and_a_marker_per_design(void **state)
{
    (void)state;
    char dir[64];
    make_tmpdir(dir, sizeof dir);
    cli_result r = cli_run("optimize", DESIGN, "-o", dir, "--budget", "256",
                           "--set", "flexion.step=1", "--no-curves", "-q",
                           NULL);
    assert_int_equal(r.status, 0);
    cli_free(&r);
    char *pareto = slurp_file(in(dir, "pareto.csv"));
    const int rows = count_lines(pareto) - 1;
    assert_true(rows >= 2);
    svg_doc d = svg_read(in(dir, "front.svg"));
    assert_true(d.ok);
    /* ma_eff is in cm and Fr in N (the hinged model's output units) */
    assert_non_null(svg_text(&d, NULL, "ma_eff_mean (cm, maximise)"));
    assert_non_null(svg_text(&d, NULL, "Fr_max (N, minimise)"));
    assert_int_equal(svg_markers(&d, "Pareto front"), rows);
    assert_int_equal(svg_lines(&d, "Pareto front"), 1); /* two objectives */
    assert_int_equal(svg_markers(&d, "nominal design"), 1);
    assert_non_null(svg_text(&d, "annotation", "nominal design"));
    /* the --set values are in the title */
    assert_non_null(svg_text(&d, NULL, "hinge_design (flexion.step=1): "));
    assert_null(svg_text(&d, "note", "projection"));
    svg_free(&d);
    free(pareto);
    assert_int_equal(remove_tmpdir(dir), 0);
}

static void a_three_objective_front_is_points_with_a_note(void **state)
{
    (void)state;
    char dir[64];
    int line;
    make_tmpdir(dir, sizeof dir);
    char *text = slurp_file(DESIGN);
    char *base = edit_line(text, "base: ", "base: " KO_SOURCE_DIR
                           "/problems/hinged_thesis.yaml", &line);
    char *three = edit_line(
        base, "    - {name: Fr_max,",
        "+    - {name: alpha_max, quantity: alpha, aggregate: max, sense: "
        "minimize}",
        &line);
    assert_true(line > 0);
    write_file(in(dir, "three.yaml"), three);
    cli_result r = cli_run("optimize", in(dir, "three.yaml"), "-o",
                           in(dir, "out"), "--budget", "256", "--set",
                           "flexion.step=1", "--no-curves", "-q", NULL);
    assert_int_equal(r.status, 0);
    cli_free(&r);
    char *pareto = slurp_file(in(dir, "out/pareto.csv"));
    assert_true(csv_column(pareto, "alpha_max") > 0);
    const int rows = count_lines(pareto) - 1;
    assert_true(rows >= 3);
    svg_doc d = svg_read(in(dir, "out/front.svg"));
    assert_true(d.ok);
    assert_int_equal(svg_markers(&d, "Pareto front"), rows);
    assert_int_equal(svg_lines(&d, "Pareto front"), 0); /* no zig-zag */
    const svg_el *note = svg_text(&d, "note", "projection");
    assert_non_null(note);
    if (note)
        assert_non_null(strstr(note->text, "3 objectives"));
    if (note)
        assert_non_null(strstr(note->text, "better in alpha_max"));
    assert_non_null(svg_text(&d, "annotation", "nominal design"));
    svg_free(&d);
    free(pareto);
    free(text);
    free(base);
    free(three);
    assert_int_equal(remove_tmpdir(dir), 0);
}

static void failed_frames_are_marked_gaps_over_the_whole_range(void **state)
{
    (void)state;
    char dir[64];
    make_tmpdir(dir, sizeof dir);
    /* a short ligament with a high hinge: the contact point runs off the
     * patellar surface from 83.8 deg on (the last 32 frames) */
    cli_result r = cli_run("sweep", THESIS, "--set", "ligament.length=6.6",
                           "--set", "hinge.y=6.5", "--plot",
                           in(dir, "s.svg"), NULL);
    assert_int_equal(r.status, 1);
    int cc = csv_column(r.out, "converged"), failed = 0;
    for (const char *l = strchr(r.out, '\n') + 1; *l;
         l = strchr(l, '\n') + 1) {
        const char *f = l;
        for (int i = 0; i < cc; i++)
            f = strchr(f, ',') + 1;
        failed += *f == '0';
    }
    assert_true(failed > 0);
    svg_doc d = svg_read(in(dir, "s.svg"));
    assert_true(d.ok);
    /* one run of failed frames: one gap and one cross in each of the
     * three panels, and the legend counts them */
    assert_int_equal(svg_count(&d, "rect", "gap"), 3);
    assert_true(svg_count(&d, "path", "gap-marker") >= 3);
    char want[64];
    snprintf(want, sizeof want, "failed frames (%d)", failed);
    assert_non_null(svg_text(&d, NULL, want));
    /* the flexion axis reaches the end of the sweep (90 deg) in every
     * panel, not the last solved frame */
    assert_int_equal(svg_texts_equal(&d, "90"), 3);
    /* units on every axis */
    assert_int_equal(svg_texts_equal(&d, "knee flexion theta (deg)"), 3);
    assert_int_equal(svg_texts_equal(&d, "force (N)"), 1);
    assert_int_equal(svg_texts_equal(&d, "moment arm (cm)"), 1);
    assert_int_equal(svg_texts_equal(&d, "alpha (deg)"), 1);
    svg_free(&d);
    cli_free(&r);
    /* a sweep whose every frame fails (the ligament far too long: the
     * contact point is off the patellar surface from 0 deg on) has no
     * finite point, and still shows its gap over 0-90 deg, the cross and
     * the count, not just "no data" */
    r = cli_run("sweep", THESIS, "--set", "ligament.length=100", "--plot",
                in(dir, "all.svg"), NULL);
    assert_int_equal(r.status, 1);
    assert_int_equal(count_lines(r.out), 452);
    d = svg_read(in(dir, "all.svg"));
    assert_true(d.ok);
    assert_int_equal(svg_count(&d, "rect", "gap"), 3);
    /* a cross at the foot of each panel and one in each legend */
    assert_int_equal(svg_count(&d, "path", "gap-marker"), 3 + 3);
    assert_non_null(svg_text(&d, NULL, "failed frames (451)"));
    assert_int_equal(svg_texts_equal(&d, "0"), 3);
    assert_int_equal(svg_texts_equal(&d, "90"), 3);
    assert_int_equal(svg_texts_equal(&d, "no data"), 3);
    svg_free(&d);
    cli_free(&r);
    /* a sweep without failures has no gap */
    r = cli_run("sweep", THESIS, "-q", "--plot", in(dir, "ok.svg"), NULL);
    assert_int_equal(r.status, 0);
    d = svg_read(in(dir, "ok.svg"));
    assert_true(d.ok);
    assert_int_equal(svg_count(&d, NULL, "gap"), 0);
    assert_int_equal(svg_count(&d, NULL, "gap-marker"), 0);
    svg_free(&d);
    cli_free(&r);
    assert_int_equal(remove_tmpdir(dir), 0);
}

static void a_110_case_study_draws_every_case(void **state)
{
    (void)state;
    char dir[64];
    make_tmpdir(dir, sizeof dir);
    cli_result r = cli_run("study", KO_SOURCE_DIR "/problems/thesis_os.yaml",
                           "-o", in(dir, "os"), "-q", "--threads", "2", NULL);
    assert_int_equal(r.status, 0);
    cli_free(&r);
    char *sum = slurp_file(in(dir, "os/summary.csv"));
    const int cases = count_lines(sum) - 1;
    assert_int_equal(cases, 110);
    svg_doc d = svg_read(in(dir, "os/curves.svg"));
    assert_true(d.ok);
    /* every case a line in each of the three panels; no cut legend */
    assert_int_equal(svg_lines(&d, NULL), 3 * cases);
    assert_null(svg_text(&d, NULL, "more"));
    /* instead, a colour bar of the first key, with its unit, per panel */
    assert_int_equal(svg_count(&d, "rect", "cbar"), 3);
    assert_int_equal(svg_count(&d, "text", "cbar-label"), 3);
    assert_non_null(svg_text(&d, "cbar-label", "tubercle.length (cm)"));
    assert_non_null(svg_text(&d, "note", "110 cases"));
    /* bounded: a few elements a case, not a legend row per case */
    assert_true(d.n < 3 * cases + 400);
    svg_free(&d);
    /* the heat maps' axes carry the keys' units */
    d = svg_read(in(dir, "os/heatmap_ma_eff.svg"));
    assert_true(d.ok);
    assert_true(svg_texts_equal(&d, "ligament.length (cm)") >= 1);
    assert_true(svg_texts_equal(&d, "tubercle.length (cm)") >= 1);
    svg_free(&d);
    free(sum);
    /* a two-key study whose first key has one value: coloured by the
     * second, which varies (by the first, all 13 cases were one colour) */
    write_file(in(dir, "one_x.yaml"),
               "base: " KO_SOURCE_DIR "/problems/hinged_thesis.yaml\n"
               "flexion: {start: 0, stop: 90, step: 10}\n"
               "study:\n"
               "  name: one hinge, 13 ligaments\n"
               "  vary:\n"
               "    - {key: hinge.x, values: [3.4]}\n"
               "    - key: ligament.length\n"
               "      offsets: {start: -0.3, stop: 0.3, count: 13}\n");
    r = cli_run("study", in(dir, "one_x.yaml"), "-o", in(dir, "one_x"), "-q",
                NULL);
    assert_int_equal(r.status, 0);
    cli_free(&r);
    d = svg_read(in(dir, "one_x/curves.svg"));
    assert_true(d.ok);
    assert_int_equal(svg_count(&d, "rect", "cbar"), 3);
    assert_non_null(svg_text(&d, "cbar-label", "ligament.length (cm)"));
    assert_null(svg_text(&d, "cbar-label", "hinge.x"));
    assert_non_null(
        svg_text(&d, "note", "13 cases by colour of ligament.length, 1 of "
                             "hinge.x each"));
    /* no summary_angles, so no heat maps for the note to point to */
    assert_null(svg_text(&d, "note", "heat maps"));
    svg_free(&d);
    /* a small study keeps a legend entry per case, the nominal one first */
    r = cli_run("study", KO_SOURCE_DIR "/problems/thesis_hinge_ap.yaml", "-o",
                in(dir, "ap"), "-q", NULL);
    assert_int_equal(r.status, 0);
    cli_free(&r);
    d = svg_read(in(dir, "ap/curves.svg"));
    assert_true(d.ok);
    assert_int_equal(svg_count(&d, "rect", "cbar"), 0);
    assert_null(svg_text(&d, NULL, "more"));
    assert_int_equal(svg_lines(&d, NULL), 3 * 7);
    svg_free(&d);
    assert_int_equal(remove_tmpdir(dir), 0);
}

int main(void)
{
    const struct CMUnitTest tests[] = {
        cmocka_unit_test(front_has_units_the_nominal_and_a_marker_per_design),
        cmocka_unit_test(a_three_objective_front_is_points_with_a_note),
        cmocka_unit_test(failed_frames_are_marked_gaps_over_the_whole_range),
        cmocka_unit_test(a_110_case_study_draws_every_case),
    };
    return cmocka_run_group_tests(tests, NULL, NULL);
}
