/*
 * test_shipped.c - the studies shipped under results/ are what this build
 * makes with the command in each one's README.
 *
 * Regression: after the predictor's weights changed (issue 12), the case
 * files of results/thesis_hinge_ap and results/thesis_joint_line still
 * held the achieved residuals of the build before, and no test noticed.
 * The other checks of these numbers (against the thesis) are in
 * test_thesis_hinged.c and test_thesis_natural.c; this one keeps the
 * files a reader opens true to the code.  Every cell must be the same
 * text, except `residual` (the residual reached, which the last bits of
 * a change move): there both must be at most the 1e-9 tolerance.
 */
#include <setjmp.h>
#include <stdarg.h>
#include <stddef.h>
#include <stdint.h>
/* cmocka needs the four headers above first. */
#include <cmocka.h>

#include <dirent.h>
#include <stdlib.h>
#include <string.h>

#include "support/cli_run.h"

#define SRC KO_SOURCE_DIR

/* The next comma-separated field of *s (no quoting in these files),
 * cut in place; NULL at the end of the line. */
static char *field(char **s)
{
    if (!*s)
        return NULL;
    char *f = *s, *c = strchr(f, ',');
    if (c) {
        *c = '\0';
        *s = c + 1;
    } else {
        *s = NULL;
    }
    return f;
}

/* The next line of *s, cut in place; NULL past the end. */
static char *next_line(char **s)
{
    if (!*s)
        return NULL;
    char *l = *s, *nl = strchr(l, '\n');
    if (nl) {
        *nl = '\0';
        *s = nl + 1;
    } else {
        *s = NULL;
    }
    return l;
}

/* Compares two CSV texts cell by cell; returns the number of cells that
 * differ (printing the first few), -1 if the shapes differ. */
static int compare_csv(const char *name, char *a, char *b)
{
    char *la, *lb, *sa = a, *sb = b;
    char *header[64];
    int ncol = 0, row = 0, bad = 0, rescol = -1;
    for (;;) {
        la = next_line(&sa);
        lb = next_line(&sb);
        if (!la || !lb)
            return la == lb ? bad : -1;
        if (!*la && !*lb && !sa && !sb)
            return bad;
        char *pa = la, *pb = lb, *fa, *fb;
        for (int c = 0;; c++) {
            fa = field(&pa);
            fb = field(&pb);
            if (!fa || !fb) {
                if (fa != fb)
                    return -1;
                break;
            }
            if (row == 0) {
                if (c < 64)
                    header[ncol++] = fa;
                if (!strcmp(fa, "residual"))
                    rescol = c;
            }
            int same = !strcmp(fa, fb);
            if (!same && c == rescol && row > 0)
                same = atof(fa) <= 1e-9 && atof(fb) <= 1e-9;
            if (!same && bad++ < 5)
                print_error("%s:%d: %s: shipped '%s', this build '%s'\n", name,
                            row + 1, c < ncol ? header[c] : "?", fa, fb);
        }
        row++;
    }
}

static void study_is_reproduced(const char *study)
{
    char dir[64], cmdfile[256];
    make_tmpdir(dir, sizeof dir);
    snprintf(cmdfile, sizeof cmdfile, SRC "/problems/%s.yaml", study);
    cli_result r =
        cli_run("study", cmdfile, "-o", dir, "--quiet", "--no-plot", NULL);
    assert_int_equal(r.status, 0);
    cli_free(&r);

    char ship[256];
    snprintf(ship, sizeof ship, SRC "/results/%s", study);
    DIR *d = opendir(ship);
    assert_non_null(d);
    struct dirent *e;
    int files = 0;
    while ((e = readdir(d)) != NULL) {
        size_t n = strlen(e->d_name);
        if (n < 5 || strcmp(e->d_name + n - 4, ".csv") != 0)
            continue;
        char pa[512], pb[512];
        snprintf(pa, sizeof pa, "%s/%s", ship, e->d_name);
        snprintf(pb, sizeof pb, "%s/%s", dir, e->d_name);
        char *a = slurp_file(pa), *b = slurp_file(pb);
        if (!b)
            fail_msg("%s: this build wrote no %s", study, e->d_name);
        assert_non_null(a);
        int bad = compare_csv(pa, a, b);
        if (bad != 0)
            fail_msg("%s differs from what `kneeopt study problems/%s.yaml` "
                     "writes (%d cells%s): regenerate it with the command in "
                     "its README",
                     pa, study, bad, bad < 0 ? ", or its shape" : "");
        free(a);
        free(b);
        files++;
    }
    closedir(d);
    assert_true(files >= 2); /* summary.csv and at least one case */
    assert_int_equal(remove_tmpdir(dir), 0);
}

static void hinge_ap_study_is_reproduced(void **state)
{
    (void)state;
    study_is_reproduced("thesis_hinge_ap");
}

static void joint_line_study_is_reproduced(void **state)
{
    (void)state;
    study_is_reproduced("thesis_joint_line");
}

static void os_study_is_reproduced(void **state)
{
    (void)state;
    study_is_reproduced("thesis_os");
}

int main(void)
{
    const struct CMUnitTest tests[] = {
        cmocka_unit_test(hinge_ap_study_is_reproduced),
        cmocka_unit_test(joint_line_study_is_reproduced),
        cmocka_unit_test(os_study_is_reproduced),
    };
    return cmocka_run_group_tests(tests, NULL, NULL);
}
