/*
 * test_store.c - the evaluation store (evaluations.bin): values kept bit
 * for bit, every block and row checked on --resume, the repair of a
 * damaged store, and its size on the hinged design problem.
 *
 * Regressions (issue 9, items 2 and 5): the text log was trusted blindly
 * (an objective edited to `abc` read as 0 and put a dominated design on
 * the front, exit 0; a flipped feasible flag passed; a malformed line in
 * the middle silently dropped the valid lines after it; the fingerprint
 * had no program version), and it took about 230 bytes a design, with
 * evaluations.csv a second full copy written at the end.
 */
#include <setjmp.h>
#include <stdarg.h>
#include <stddef.h>
#include <stdint.h>
/* cmocka needs the four headers above first. */
#include <cmocka.h>

#include <math.h>
#include <sys/stat.h>

#include "kneeopt/version.h"
#include "support/cli_run.h"
#include "support/store_text.h"

#define DESIGN KO_SOURCE_DIR "/problems/hinge_design.yaml"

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

static char *read_in(const char *dir, const char *name)
{
    char p[512];
    snprintf(p, sizeof p, "%s/%s", dir, name);
    return slurp_file(p);
}

static long long file_size(const char *dir, const char *name)
{
    char p[512];
    struct stat sb;
    snprintf(p, sizeof p, "%s/%s", dir, name);
    return stat(p, &sb) == 0 ? (long long)sb.st_size : -1;
}

/* A Sobol run of the hinged design problem into dir. */
static int sample(const char *dir, const char *budget, const char *extra)
{
    cli_result r = cli_run("optimize", DESIGN, "-o", dir, "-q", "--no-curves",
                           "--budget", budget, "--threads", "2", extra, NULL);
    int st = r.status;
    cli_free(&r);
    return st;
}

static cli_result resume(const char *dir, const char *budget, const char *extra)
{
    return cli_run("optimize", DESIGN, "-o", dir, "-q", "--no-curves",
                   "--budget", budget, "--threads", "2", "--resume", extra,
                   NULL);
}

static void assert_same_file(const char *d1, const char *d2, const char *name)
{
    char *a = read_in(d1, name), *b = read_in(d2, name);
    assert_non_null(a);
    assert_non_null(b);
    assert_string_equal(a, b);
    free(a);
    free(b);
}

/* Values of every kind come back bit for bit: whole numbers, floats,
 * doubles, NaN, -0, infinities; reasons, frames and details too. */
static void store_keeps_every_value_bit_for_bit(void **state)
{
    (void)state;
    char p[400], err[512];
    snprintf(p, sizeof p, "%s/roundtrip.bin", tmpdir);
    ko_store_layout L = {3, 2, 4, 1, 451};
    ko_store_dict dict = {0}, back = {0};
    ko_store *w;
    assert_int_equal(ko_store_open(p, 0, &L, &dict, &w, err, sizeof err),
                     KO_OK);
    enum { N = 200 };
    static double v[N * 3];
    static ko_design_eval e[N];
    uint64_t x = 12345;
    const double special[] = {0.0,
                              -0.0,
                              1.0,
                              -451.0,
                              0.5,
                              0.1,
                              1e300,
                              -1e-300,
                              INFINITY,
                              -INFINITY,
                              4503599627370497.0,
                              3.0e9};
    for (int i = 0; i < N; i++) {
        memset(&e[i], 0, sizeof e[i]);
        for (int j = 0; j < 3; j++) {
            x = x * 6364136223846793005ULL + 1442695040888963407ULL;
            v[i * 3 + j] = (double)(x >> 11) * 0x1p-53 * 10.0 - 5.0;
        }
        e[i].feasible = i % 3 != 0;
        e[i].reason = e[i].feasible ? KO_DREASON_OK : 1 + i % 6;
        e[i].nconverged = (size_t)(i * 7) % 452;
        for (int j = 0; j < 2; j++)
            e[i].obj[j] = e[i].feasible ? special[(i + j) % 12] : NAN;
        if (e[i].feasible && !isfinite(e[i].obj[0]))
            e[i].obj[0] = 2.5;
        if (e[i].feasible && !isfinite(e[i].obj[1]))
            e[i].obj[1] = -7.25;
        for (int j = 0; j < 4; j++)
            e[i].cons[j] = j == 3 ? NAN : special[(i * 3 + j) % 12];
        /* a margin at its cap, now and then undefined: "as before" */
        e[i].cons[2] = i % 4 == 1 ? NAN : 0.001;
        if (!e[i].feasible)
            snprintf(e[i].detail, sizeof e[i].detail, "why %d", i % 5);
    }
    assert_int_equal(ko_store_put_rows(w, 0, N / 2, v, e, KO_STORE_NO_CSV),
                     KO_OK);
    assert_int_equal(
        ko_store_put_rows(w, N / 2, N / 2, v + 3 * (N / 2), e + N / 2, 77),
        KO_OK);
    assert_int_equal(ko_store_close(w), KO_OK);
    assert_int_equal(dict.n, 5); /* each text once */

    ko_store_reader *rd;
    assert_int_equal(ko_store_reader_open(p, &rd, err, sizeof err), KO_OK);
    ko_store_block b;
    int torn, i = 0;
    while (ko_store_read(rd, &b, &torn, err, sizeof err) == 1) {
        if (b.type == KO_STORE_DETAIL) {
            assert_int_equal(ko_store_texts(&b, &back), KO_OK);
            continue;
        }
        assert_int_equal(b.type, KO_STORE_ROWS);
        ko_store_cursor pos;
        ko_store_cursor_init(&pos);
        for (uint32_t k = 0; k < b.rows; k++, i++) {
            double got[3];
            ko_design_eval g;
            char why[128];
            assert_int_equal(
                ko_store_row(&b, &pos, &L, &back, got, &g, why, sizeof why),
                KO_OK);
            assert_memory_equal(got, v + 3 * i, sizeof got);
            assert_memory_equal(g.obj, e[i].obj, 2 * sizeof(double));
            assert_memory_equal(g.cons, e[i].cons, 4 * sizeof(double));
            assert_int_equal(g.feasible, e[i].feasible);
            assert_int_equal(g.reason, e[i].reason);
            assert_int_equal(g.nconverged, e[i].nconverged);
            assert_string_equal(g.detail, e[i].detail);
        }
        assert_int_equal(pos.pos, b.len);
    }
    assert_false(torn);
    assert_int_equal(i, N);
    ko_store_reader_close(rd);
    ko_store_dict_free(&dict);
    ko_store_dict_free(&back);
}

/* Flips one byte of the block `number` of dir's store. */
static void flip_byte_of_block(const char *dir, unsigned number)
{
    long long end = store_block_end(dir, number),
              start = store_block_end(dir, number - 1);
    assert_true(start > 0 && end > start + 60);
    char p[400];
    snprintf(p, sizeof p, "%s/" KO_STORE_FILE, dir);
    FILE *f = fopen(p, "r+b");
    assert_non_null(f);
    long long at = start + KO_STORE_HEADER_BYTES + 20;
    fseek(f, (long)at, SEEK_SET);
    int c = fgetc(f);
    fseek(f, (long)at, SEEK_SET);
    fputc(c ^ 0x10, f);
    fclose(f);
}

/* Regression: an edited number in the middle of the log was read as 0
 * (exit 0), and a malformed line dropped the valid ones after it.  Now a
 * damaged block before the end stops the resume with exit 2 naming the
 * file and the block, and --resume --truncate-damaged repairs it: the
 * designs after the damage are evaluated again and the run ends as an
 * uninterrupted one. */
static void
a_damaged_block_stops_the_resume_and_the_repair_restores_it(void **state)
{
    (void)state;
    char full[300], bad[300];
    snprintf(full, sizeof full, "%s/full", tmpdir);
    snprintf(bad, sizeof bad, "%s/damaged", tmpdir);
    assert_int_equal(sample(full, "3000", NULL), 0);
    assert_int_equal(sample(bad, "3000", NULL), 0);
    int nblocks = 0;
    while (store_block_end(bad, (unsigned)nblocks) > 0)
        nblocks++;
    assert_true(nblocks >= 6); /* fingerprint, then texts and rows */
    flip_byte_of_block(bad, (unsigned)nblocks / 2);

    cli_result r = resume(bad, "3000", NULL);
    assert_int_equal(r.status, 2);
    assert_non_null(strstr(r.err, KO_STORE_FILE));
    assert_non_null(strstr(r.err, "block"));
    assert_non_null(strstr(r.err, "damaged"));
    assert_non_null(strstr(r.err, "--truncate-damaged"));
    cli_free(&r);
    /* refused: the outputs are still the whole run's */
    assert_same_file(full, bad, "pareto.csv");

    r = resume(bad, "3000", "--truncate-damaged");
    assert_int_equal(r.status, 0);
    cli_free(&r);
    assert_same_file(full, bad, "pareto.csv");
    assert_same_file(full, bad, "evaluations.csv");
    char *rj = read_in(bad, "run.json");
    assert_non_null(strstr(rj, "\"resumed_from\": "));
    assert_null(strstr(rj, "\"resumed_from\": 0,"));
    assert_null(strstr(rj, "\"resumed_from\": 3000,"));
    free(rj);
    /* and the repaired store resumes cleanly */
    r = resume(bad, "3000", NULL);
    assert_int_equal(r.status, 0);
    cli_free(&r);

    /* --truncate-damaged without --resume is a usage error */
    r = cli_run("optimize", DESIGN, "-o", bad, "--truncate-damaged", NULL);
    assert_int_equal(r.status, 2);
    assert_non_null(strstr(r.err, "--resume"));
    cli_free(&r);
}

/* Rewrites the first row of the first rows block: its flags byte. */
static int flip_feasible(ko_store_block *b, unsigned char *buf, size_t *len,
                         void *ctx)
{
    (void)len;
    int *done = ctx;
    if (b->type == KO_STORE_ROWS && !*done) {
        buf[0] ^= 1; /* the feasible bit, the reason kept */
        *done = 1;
    }
    return 0;
}

/* Replaces the version in the fingerprint with another. */
static int other_version(ko_store_block *b, unsigned char *buf, size_t *len,
                         void *ctx)
{
    (void)ctx;
    if (b->type != KO_STORE_FINGERPRINT)
        return 0;
    char text[4096];
    memcpy(text, buf, *len);
    text[*len] = '\0';
    char *at = strstr(text, "version=" KO_VERSION_STRING " ");
    assert_non_null(at);
    char out[4200];
    snprintf(out, sizeof out, "%.*sversion=0.0.1%s", (int)(at - text), text,
             at + strlen("version=" KO_VERSION_STRING));
    *len = strlen(out);
    memcpy(buf, out, *len);
    return 0;
}

/* Regression: a flipped feasible flag and a garbled header passed.  Even
 * with sound checksums (an edit made with care), a row whose flag
 * contradicts its reason is refused; a store of another kneeopt version
 * is refused too (the fingerprint now holds the version); and a garbled
 * fingerprint fails its checksum. */
static void
rows_that_contradict_themselves_and_other_versions_are_refused(void **state)
{
    (void)state;
    char d[300];
    snprintf(d, sizeof d, "%s/flag", tmpdir);
    assert_int_equal(sample(d, "1000", NULL), 0);
    int done = 0;
    assert_int_equal(store_edit(d, flip_feasible, &done), 0);
    assert_true(done);
    cli_result r = resume(d, "1000", NULL);
    assert_int_equal(r.status, 2);
    assert_non_null(strstr(r.err, KO_STORE_FILE));
    assert_non_null(strstr(r.err, "design 0: feasible flag"));
    cli_free(&r);

    snprintf(d, sizeof d, "%s/version", tmpdir);
    assert_int_equal(sample(d, "1000", NULL), 0);
    assert_int_equal(store_edit(d, other_version, NULL), 0);
    r = resume(d, "1000", NULL);
    assert_int_equal(r.status, 2);
    assert_non_null(strstr(r.err, "another version of kneeopt"));
    assert_non_null(strstr(r.err, "version=0.0.1"));
    cli_free(&r);
    /* --truncate-damaged does not make another run's store this one's */
    r = resume(d, "1000", "--truncate-damaged");
    assert_int_equal(r.status, 2);
    cli_free(&r);

    /* a garbled fingerprint (its text, not its length) is damage too */
    snprintf(d, sizeof d, "%s/garbled", tmpdir);
    assert_int_equal(sample(d, "1000", NULL), 0);
    char p[400];
    snprintf(p, sizeof p, "%s/" KO_STORE_FILE, d);
    FILE *f = fopen(p, "r+b");
    assert_non_null(f);
    fseek(f, KO_STORE_HEADER_BYTES + 3, SEEK_SET);
    fputc('#', f);
    fclose(f);
    r = resume(d, "1000", NULL);
    assert_int_equal(r.status, 2);
    assert_non_null(strstr(r.err, "block 0 "));
    assert_non_null(strstr(r.err, "checksum"));
    cli_free(&r);
}

/* Issue 9, item 5: a night of 2.3e8 designs must fit on disk, at most 50
 * bytes a design for the hinged design problem.  Without evaluations.csv
 * (the default above a budget of 1000000, here --no-csv) the store is
 * all a run keeps per design, and --resume --csv writes the CSV from it,
 * the same bytes as a run that kept it. */
static void a_night_takes_at_most_50_bytes_a_design(void **state)
{
    (void)state;
    char d[300], dc[300];
    snprintf(d, sizeof d, "%s/night", tmpdir);
    snprintf(dc, sizeof dc, "%s/night_csv", tmpdir);
    assert_int_equal(sample(d, "12000", "--no-csv"), 0);
    assert_int_equal(file_size(d, "evaluations.csv"), -1);
    long long bytes = file_size(d, KO_STORE_FILE);
    print_message("evaluations.bin: %lld bytes, %.1f a design\n", bytes,
                  (double)bytes / 12000.0);
    assert_true(bytes > 0 && bytes <= 50 * 12000);
    /* and what a night pays for each further design: its row (the detail
     * texts are a set that stops growing) */
    char p[400], err[600];
    snprintf(p, sizeof p, "%s/" KO_STORE_FILE, d);
    ko_store_reader *rd;
    ko_store_block b;
    int torn;
    long long rows = 0;
    assert_int_equal(ko_store_reader_open(p, &rd, err, sizeof err), KO_OK);
    while (ko_store_read(rd, &b, &torn, err, sizeof err) == 1)
        if (b.type == KO_STORE_ROWS)
            rows += b.end - b.offset;
    ko_store_reader_close(rd);
    print_message("rows: %.1f bytes a design\n", (double)rows / 12000.0);
    assert_true(rows > 0 && rows <= 42 * 12000);

    cli_result r = resume(d, "12000", "--csv");
    assert_int_equal(r.status, 0);
    cli_free(&r);
    assert_int_equal(sample(dc, "12000", NULL), 0);
    assert_same_file(d, dc, "evaluations.csv");
    assert_same_file(d, dc, "pareto.csv");
    /* resumed with --no-csv, the csv it no longer keeps is removed (it
     * would go stale beside the store) */
    r = resume(d, "12000", "--no-csv");
    assert_int_equal(r.status, 0);
    cli_free(&r);
    assert_int_equal(file_size(d, "evaluations.csv"), -1);
    /* and the summary of the infeasible designs sends the reader to what
     * exists (the report), not to the evaluations.csv it did not write */
    r = cli_run("optimize", DESIGN, "-o", d, "--no-curves", "--budget",
                "12000", "--threads", "2", "--resume", "--no-csv", NULL);
    assert_int_equal(r.status, 0);
    assert_non_null(strstr(r.err, " infeasible: "));
    assert_non_null(strstr(r.err, "shows them"));
    assert_null(strstr(r.err, "columns of"));
    cli_free(&r);
}

/* --resume keeps the evaluations.csv a run left only while it is still
 * the run's own (its header, its last row the store's last design); one
 * changed since -- saved by a spreadsheet with CRLF line ends, a row
 * deleted, the header renamed -- is written again from the store, with a
 * note, where the run appended to whatever stood at the stored length
 * and mixed the edit with its rows.  The reference is a run that was
 * never interrupted. */
static void an_edited_csv_is_written_again_on_resume(void **state)
{
    (void)state;
    char ref[300], d[300], p[400];
    snprintf(ref, sizeof ref, "%s/csv_ref", tmpdir);
    assert_int_equal(sample(ref, "200", NULL), 0);
    char *want = read_in(ref, "evaluations.csv");
    assert_non_null(want);
    for (int edit = 0; edit < 4; edit++) {
        snprintf(d, sizeof d, "%s/csv_edit%d", tmpdir, edit);
        assert_int_equal(sample(d, "100", NULL), 0);
        snprintf(p, sizeof p, "%s/evaluations.csv", d);
        char *t = read_in(d, "evaluations.csv");
        assert_non_null(t);
        size_t n = strlen(t);
        char *e = malloc(2 * n + 1), *o = e;
        assert_non_null(e);
        int line = 0;
        for (const char *c = t; *c; c++) {
            if (edit == 1 && line == 50) { /* row 49 deleted */
                line += *c == '\n';
                continue;
            }
            if (edit == 0 && *c == '\n')
                *o++ = '\r';
            *o++ = *c;
            line += *c == '\n';
        }
        *o = '\0';
        if (edit == 2)
            memcpy(e, "INDEX", 5); /* same length, other header */
        if (edit != 3)             /* 3: untouched, the control */
            write_file(p, e);
        free(e);
        free(t);
        cli_result r = resume(d, "200", NULL);
        assert_int_equal(r.status, 0);
        if (edit == 3)
            assert_null(strstr(r.err, "had been changed"));
        else
            assert_non_null(strstr(r.err, "evaluations.csv had been changed "
                                          "since the run wrote it"));
        cli_free(&r);
        char *got = read_in(d, "evaluations.csv");
        assert_non_null(got);
        assert_string_equal(got, want);
        free(got);
    }
    free(want);
}

int main(void)
{
    const struct CMUnitTest tests[] = {
        cmocka_unit_test(store_keeps_every_value_bit_for_bit),
        cmocka_unit_test(
            a_damaged_block_stops_the_resume_and_the_repair_restores_it),
        cmocka_unit_test(
            rows_that_contradict_themselves_and_other_versions_are_refused),
        cmocka_unit_test(a_night_takes_at_most_50_bytes_a_design),
        cmocka_unit_test(an_edited_csv_is_written_again_on_resume),
    };
    return cmocka_run_group_tests(tests, setup, teardown);
}
