/*
 * test_readers.c - regressions of issue 9, item 6: readers without limits
 * or traps.  What broke:
 *   - the CSV table reader read 511-byte pieces, so a comment longer than
 *     510 characters ending in "45,20" became a data row (Fr at 45 deg of
 *     natural_yz 208.6 -> 171.5 N, exit 0), and every line number after a
 *     long line was one too high, and a table path longer than 511 bytes
 *     was cut (so another file could have been read);
 *   - a problem or table file that is /dev/zero never returned (or ate
 *     memory), a FIFO blocked for ever, and no file had a size cap;
 *   - the duplicate-key check of a mapping was quadratic (80,000 keys: 17
 *     s, 58 s at the top level with a base file);
 *   - a study reserved the frames of all its cases up front, with no cap
 *     (100 cases x 900,001 frames: 26 GB);
 *   - `help problem` built its rows in fixed 512-byte buffers, which cut
 *     the longest;
 *   - JSON strings copied bytes >= 0x80 as they were, so run.json and
 *     `evaluate --json` were not UTF-8 (nor JSON) for a non-UTF-8 path.
 * Device and FIFO cases run in a child process with a memory limit and an
 * alarm, so that a regression fails the test instead of the machine.
 */
#include <setjmp.h>
#include <stdarg.h>
#include <stddef.h>
#include <stdint.h>
#include <cmocka.h>

#include <signal.h>
#include <sys/resource.h>
#include <sys/stat.h>
#include <sys/wait.h>

#include "support/cli_run.h"

#include "io/json.h"
#include "io/ydoc.h"
#include "kneeopt/model.h"
#include "kneeopt/problem.h"
#include "kneeopt/status.h"
#include "kneeopt/study.h"

#define NATURAL KO_SOURCE_DIR "/problems/natural_yz.yaml"
#define TABLE KO_SOURCE_DIR "/problems/data/tf_contact_default.csv"
#define THESIS KO_SOURCE_DIR "/problems/hinged_thesis.yaml"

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

#define assert_contains(hay, needle)                                           \
    do {                                                                       \
        if (!strstr((hay), (needle)))                                          \
            fail_msg("\"%s\" does not contain \"%s\"", (hay), (needle));       \
    } while (0)

/* The shipped table with `extra` inserted after the line "40,50.30";
 * returns the path, and in *line the number of the inserted line. */
static const char *table_with(const char *name, const char *extra, int *line)
{
    static char path[512];
    char *t = slurp_file(TABLE);
    assert_non_null(t);
    char *ins = malloc(strlen(extra) + 2);
    sprintf(ins, "+%s", extra);
    char *e = edit_line(t, "40,50.30", ins, line);
    assert_int_not_equal(*line, 0);
    snprintf(path, sizeof path, "%s/%s", tmpdir, name);
    write_file(path, e);
    free(e);
    free(ins);
    free(t);
    return path;
}

static char *sweep_csv(const char *table)
{
    char set[600];
    snprintf(set, sizeof set, "tibiofemoral_contact.table=%s", table);
    cli_result r = cli_run("sweep", NATURAL, "--set", set, "-q", NULL);
    if (r.status != 0)
        fail_msg("sweep with %s: %d: %s", table, r.status, r.err);
    free(r.err);
    return r.out;
}

static void long_table_comment_stays_a_comment(void **state)
{
    (void)state;
    /* 509 x's put "45,20" exactly where the old 512-byte buffer split */
    char comment[600];
    snprintf(comment, sizeof comment, "# %0509d45,20", 0);
    memset(comment + 2, 'x', 509);
    int line;
    const char *p = table_with("long_comment.csv", comment, &line);
    char *want = sweep_csv(TABLE), *got = sweep_csv(p);
    assert_string_equal(got, want); /* the comment changed nothing */
    free(want);
    free(got);
    /* and a comment of 100,000 characters is one line too */
    char *huge = malloc(100003);
    huge[0] = '#';
    memset(huge + 1, 'y', 100000);
    strcpy(huge + 100001, "9");
    p = table_with("huge_comment.csv", huge, &line);
    want = sweep_csv(TABLE);
    got = sweep_csv(p);
    assert_string_equal(got, want);
    free(want);
    free(got);
    free(huge);
}

static void table_line_numbers_count_long_lines_once(void **state)
{
    (void)state;
    char *t = slurp_file(TABLE), *e1, *e2;
    char comment[1200];
    int line, bad;
    comment[0] = '+';
    comment[1] = '#';
    memset(comment + 2, 'z', 1100);
    comment[1102] = '\0';
    e1 = edit_line(t, "40,50.30", comment, &line);
    e2 = edit_line(e1, "50,46.92", "+oops", &bad);
    char path[512], set[600], where[600];
    snprintf(path, sizeof path, "%s/bad_after_long.csv", tmpdir);
    write_file(path, e2);
    snprintf(set, sizeof set, "tibiofemoral_contact.table=%s", path);
    cli_result r = cli_run("sweep", NATURAL, "--set", set, NULL);
    assert_int_equal(r.status, 2);
    snprintf(where, sizeof where, "%s:%d: expected two numbers", path, bad);
    assert_contains(r.err, where);
    cli_free(&r);
    free(t);
    free(e1);
    free(e2);
}

static void table_with_a_nul_byte_is_refused_at_its_line(void **state)
{
    (void)state;
    char path[512], set[600], where[600];
    snprintf(path, sizeof path, "%s/nul.csv", tmpdir);
    FILE *f = fopen(path, "wb");
    fputs("theta_deg,percent\n0,72\n10,65", f);
    fputc('\0', f);
    fputs("\n20,59\n30,54\n40,50\n", f);
    fclose(f);
    snprintf(set, sizeof set, "tibiofemoral_contact.table=%s", path);
    cli_result r = cli_run("sweep", NATURAL, "--set", set, NULL);
    assert_int_equal(r.status, 2);
    snprintf(where, sizeof where, "%s:3: contains a NUL byte", path);
    assert_contains(r.err, where);
    cli_free(&r);
}

/* A table path longer than the params keep is refused, not cut (a cut
 * name could open another file). */
static void overlong_table_path_is_refused_not_cut(void **state)
{
    (void)state;
    char set[2000];
    snprintf(set, sizeof set, "tibiofemoral_contact.table=%s", TABLE);
    /* "/./" repeated: the same file, by a name of 1000 bytes or more */
    char *p = strstr(set, "/problems/");
    memmove(p + 900, p, strlen(p) + 1);
    for (int i = 0; i < 900; i += 2)
        memcpy(p + i, "/.", 2);
    cli_result r = cli_run("sweep", NATURAL, "--set", set, NULL);
    assert_int_equal(r.status, 2);
    assert_contains(r.err, "--set tibiofemoral_contact.table: the table's "
                           "path is");
    assert_contains(r.err, "at most 511 are supported");
    cli_free(&r);
}

#if defined(__has_feature)
#if __has_feature(address_sanitizer)
#define KO_CLANG_ASAN 1
#endif
#endif
#ifndef KO_CLANG_ASAN
#define KO_CLANG_ASAN 0
#endif

/* Runs `kneeopt ARGS...` (NULL-terminated) in a child with 1 GB of address
 * space and 30 s; returns its exit status, or 1000 + the signal that ended
 * it, and its standard error in errbuf. */
static int guarded_run(char *errbuf, size_t len, const char *arg0, ...)
{
    const char *argv[16] = {"kneeopt"};
    int argc = 1;
    va_list ap;
    va_start(ap, arg0);
    for (const char *a = arg0; a && argc < 15; a = va_arg(ap, const char *))
        argv[argc++] = a;
    va_end(ap);
    argv[argc] = NULL;
    char efile[512];
    snprintf(efile, sizeof efile, "%s/guarded.err", tmpdir);
    fflush(NULL);
    pid_t pid = fork();
    assert_true(pid >= 0);
    if (pid == 0) {
#if !defined(__SANITIZE_ADDRESS__) && !KO_CLANG_ASAN
        /* (AddressSanitizer reserves terabytes of address space; gcc
         * says so with __SANITIZE_ADDRESS__, clang with __has_feature) */
        struct rlimit rl = {1u << 30, 1u << 30};
        setrlimit(RLIMIT_AS, &rl);
#endif
        alarm(30);
        FILE *o = fopen("/dev/null", "w"), *e = fopen(efile, "w");
        int rc = ko_cli_main(argc, (char *const *)argv, o, e);
        fclose(e);
        _exit(rc);
    }
    int ws = 0;
    waitpid(pid, &ws, 0);
    char *t = slurp_file(efile);
    snprintf(errbuf, len, "%s", t ? t : "");
    free(t);
    return WIFEXITED(ws) ? WEXITSTATUS(ws) : 1000 + WTERMSIG(ws);
}

static int guarded_sweep(const char *problem, const char *set, char *errbuf,
                         size_t len)
{
    if (set)
        return guarded_run(errbuf, len, "sweep", problem, "--set", set, NULL);
    return guarded_run(errbuf, len, "sweep", problem, NULL);
}

static void device_problem_and_table_are_refused_at_once(void **state)
{
    (void)state;
    char err[2048];
    int rc = guarded_sweep("/dev/zero", NULL, err, sizeof err);
    if (rc != 2)
        fail_msg("sweep /dev/zero: %d: %s", rc, err);
    assert_contains(err, "/dev/zero: is a device; a problem file must be a "
                         "regular file");
    rc = guarded_sweep(NATURAL, "tibiofemoral_contact.table=/dev/zero", err,
                       sizeof err);
    if (rc != 2)
        fail_msg("table /dev/zero: %d: %s", rc, err);
    assert_contains(err, "tibiofemoral_contact.table: '/dev/zero' is a "
                         "device; a table must be a regular file");
}

static void fifo_problem_and_table_are_refused_without_blocking(void **state)
{
    (void)state;
    char fifo[512], set[600], err[2048];
    snprintf(fifo, sizeof fifo, "%s/fifo", tmpdir);
    assert_int_equal(mkfifo(fifo, 0600), 0);
    int rc = guarded_sweep(fifo, NULL, err, sizeof err);
    if (rc != 2)
        fail_msg("sweep FIFO: %d: %s", rc, err);
    assert_contains(err, "is a FIFO; a problem file must be a regular file");
    snprintf(set, sizeof set, "tibiofemoral_contact.table=%s", fifo);
    rc = guarded_sweep(NATURAL, set, err, sizeof err);
    if (rc != 2)
        fail_msg("table FIFO: %d: %s", rc, err);
    assert_contains(err, "is a FIFO; a table must be a regular file");
    /* and a directory */
    rc = guarded_sweep(tmpdir, NULL, err, sizeof err);
    assert_int_equal(rc, 2);
    assert_contains(err, "is a directory; a problem file must be");
}

/* A sparse file of n bytes (no disk space used). */
static void sparse_file(const char *path, off_t n)
{
    FILE *f = fopen(path, "wb");
    assert_non_null(f);
    assert_int_equal(ftruncate(fileno(f), n), 0);
    fclose(f);
}

static void oversized_files_are_refused_with_the_cap(void **state)
{
    (void)state;
    char path[512], set[600], want[300];
    snprintf(path, sizeof path, "%s/huge.yaml", tmpdir);
    sparse_file(path, (off_t)KO_MAX_PROBLEM_FILE_BYTES + 1);
    cli_result r = cli_run("sweep", path, NULL);
    assert_int_equal(r.status, 2);
    snprintf(want, sizeof want,
             "has %u bytes; a problem file may have at most %u (16 MiB)",
             KO_MAX_PROBLEM_FILE_BYTES + 1, KO_MAX_PROBLEM_FILE_BYTES);
    assert_contains(r.err, want);
    cli_free(&r);

    snprintf(path, sizeof path, "%s/huge.csv", tmpdir);
    sparse_file(path, (off_t)KO_MAX_TABLE_FILE_BYTES + 1);
    snprintf(set, sizeof set, "tibiofemoral_contact.table=%s", path);
    r = cli_run("sweep", NATURAL, "--set", set, NULL);
    assert_int_equal(r.status, 2);
    snprintf(want, sizeof want, "a table may have at most %u (1 MiB)",
             KO_MAX_TABLE_FILE_BYTES);
    assert_contains(r.err, want);
    cli_free(&r);
}

/* A mapping of many keys: the duplicate is found, with both lines (the
 * hashed check must agree with the old linear one), and a base file of
 * many keys merges. */
static void many_keys_duplicate_found_and_merged(void **state)
{
    (void)state;
    const int nkeys = 100000;
    char path[512], base[512], err[512];
    snprintf(path, sizeof path, "%s/many.yaml", tmpdir);
    FILE *f = fopen(path, "w");
    fprintf(f, "junk:\n");
    for (int i = 0; i < nkeys; i++)
        fprintf(f, "  k%d: %d\n", i, i);
    fprintf(f, "  k4711: again\n");
    fclose(f);
    ko_ydoc *doc = NULL;
    assert_int_equal(ko_ydoc_load(path, &doc, err, sizeof err), KO_ERR_PARSE);
    char want[200];
    snprintf(want, sizeof want,
             "many.yaml:%d:3: duplicate key 'junk.k4711' (first defined at "
             "line %d)",
             nkeys + 2, 4711 + 2);
    assert_contains(err, want);

    /* base of many keys, and a file overriding every other one and adding
     * as many */
    snprintf(base, sizeof base, "%s/many_base.yaml", tmpdir);
    f = fopen(base, "w");
    for (int i = 0; i < nkeys; i++)
        fprintf(f, "k%d: %d\n", i, i);
    fclose(f);
    f = fopen(path, "w");
    fprintf(f, "base: many_base.yaml\n");
    for (int i = 0; i < 2 * nkeys; i += 2)
        fprintf(f, "k%d: -%d\n", i, i);
    fclose(f);
    assert_int_equal(ko_ydoc_load(path, &doc, err, sizeof err), KO_OK);
    const ko_ynode *root = ko_ydoc_root(doc);
    assert_int_equal(root->n, nkeys + nkeys / 2);
    assert_string_equal(ko_ynode_get(root, "k4")->value, "-4");
    assert_string_equal(ko_ynode_get(root, "k5")->value, "5");
    assert_string_equal(ko_ynode_get(root, "k199998")->value, "-199998");
    assert_string_equal(root->keys[nkeys], "k100000"); /* appended in order */
    ko_ydoc_destroy(doc);
}

/* A study whose frames would not fit is refused before anything is
 * reserved, at the line of study.vary (it reserved 26 GB for 100 cases of
 * 900,001 frames, and under a 1 GB limit failed as "out of memory"). */
static void oversized_study_is_refused_before_reserving(void **state)
{
    (void)state;
    char err[2048], dir[512];
    snprintf(dir, sizeof dir, "%s/study", tmpdir);
    /* 110 cases x 90,001 frames: about 3 GB */
    int rc = guarded_run(err, sizeof err, "study",
                         KO_SOURCE_DIR "/problems/thesis_os.yaml", "--set",
                         "flexion.step=0.001", "-o", dir, NULL);
    if (rc != 2)
        fail_msg("study: %d: %s", rc, err);
    assert_contains(err, "/problems/thesis_os.yaml:21: study.vary: 110 "
                         "cases x 90001 frames would keep");
    assert_contains(err, "may take at most 2 GiB");
    ko_problem *p = NULL;
    const char *set = "flexion.step=0.001";
    assert_int_equal(ko_problem_load(KO_SOURCE_DIR "/problems/thesis_os.yaml",
                                     &set, 1, &p, err, sizeof err),
                     KO_OK);
    assert_true(ko_study_bytes(p) > KO_STUDY_MAX_BYTES);
    ko_study_result *r = (ko_study_result *)&r;
    assert_int_equal(ko_study_run(p, 1, NULL, NULL, &r), KO_ERR_RANGE);
    assert_null(r);
    ko_problem_destroy(p);
    /* and the shipped study is far below the cap */
    assert_int_equal(ko_problem_load(KO_SOURCE_DIR "/problems/thesis_os.yaml",
                                     NULL, 0, &p, err, sizeof err),
                     KO_OK);
    assert_true(ko_study_bytes(p) < KO_STUDY_MAX_BYTES / 100);
    ko_problem_destroy(p);
}

/* Every row of `kneeopt help problem` is whole: each parameter's meaning
 * appears complete on its key's line, which ends the table row (the rows
 * were built in 512-byte buffers, and the longest was cut). */
static void help_problem_rows_are_whole(void **state)
{
    (void)state;
    cli_result r = cli_run("help", "problem", NULL);
    assert_int_equal(r.status, 0);
    size_t checked = 0;
    for (const ko_model_class *const *c = ko_model_classes(); *c; c++) {
        char sect[128];
        snprintf(sect, sizeof sect, "\n## Model `%s`", (*c)->name);
        const char *from = strstr(r.out, sect); /* keys repeat per model */
        assert_non_null(from);
        for (size_t k = 0; k < (*c)->nparams; k++) {
            const ko_param_desc *d = &(*c)->params[k];
            char head[300];
            snprintf(head, sizeof head, "\n| `%s` |", d->path);
            const char *line = strstr(from, head);
            assert_non_null(line);
            line++;
            size_t n = strcspn(line, "\n");
            char *one = malloc(n + 1);
            memcpy(one, line, n);
            one[n] = '\0';
            assert_contains(one, d->doc);
            assert_true(n > 2 && !strcmp(one + n - 2, " |"));
            if (d->kind == KO_PARAM_TABLE)
                assert_contains(one, "strictly increasing, the second from");
            free(one);
            checked++;
        }
    }
    assert_true(checked > 20);
    cli_free(&r);
}

/* An independent check that s[0..n) is UTF-8: decode each sequence to its
 * code point and require the shortest form, no surrogates, <= U+10FFFF. */
static int valid_utf8(const unsigned char *s, size_t n)
{
    size_t i = 0;
    while (i < n) {
        unsigned c = s[i], k, cp;
        if (c < 0x80) {
            i++;
            continue;
        }
        if ((c & 0xE0) == 0xC0)
            k = 1, cp = c & 0x1F;
        else if ((c & 0xF0) == 0xE0)
            k = 2, cp = c & 0x0F;
        else if ((c & 0xF8) == 0xF0)
            k = 3, cp = c & 0x07;
        else
            return 0;
        for (unsigned j = 1; j <= k; j++) {
            if (i + j >= n || (s[i + j] & 0xC0) != 0x80)
                return 0;
            cp = cp << 6 | (s[i + j] & 0x3F);
        }
        unsigned minv = k == 1 ? 0x80 : k == 2 ? 0x800 : 0x10000;
        if (cp < minv || cp > 0x10FFFF || (cp >= 0xD800 && cp <= 0xDFFF))
            return 0;
        i += k + 1;
    }
    return 1;
}

static char *json_of(const char *s)
{
    FILE *f = tmpfile();
    ko_json_str(f, s);
    char *t = slurp_stream(f);
    fclose(f);
    return t;
}

static void json_strings_are_utf8_whatever_the_bytes(void **state)
{
    (void)state;
    static const struct {
        const char *in, *out;
    } cases[] = {
        {"plain", "\"plain\""},
        {"q\"b\\", "\"q\\\"b\\\\\""},
        {"a\xff"
         "b",
         "\"a\\ufffdb\""},                             /* not UTF-8 */
        {"caf\xc3\xa9", "\"caf\xc3\xa9\""},            /* U+00E9 kept */
        {"\xf0\x9f\x98\x80", "\"\xf0\x9f\x98\x80\""},  /* U+1F600 kept */
        {"\xc0\xaf", "\"\\ufffd\\ufffd\""},            /* overlong '/' */
        {"\xed\xa0\x80", "\"\\ufffd\\ufffd\\ufffd\""}, /* a surrogate */
        {"\xf4\x90\x80\x80", "\"\\ufffd\\ufffd\\ufffd\\ufffd\""}, /* > 10FFFF */
        {"end\xe2\x82", "\"end\\ufffd\\ufffd\""}, /* cut short */
        {"\x80x", "\"\\ufffdx\""},                /* stray tail */
        {"\x01\n\t\x7f", "\"\\u0001\\n\\t\\u007f\""},
    };
    for (size_t i = 0; i < sizeof cases / sizeof cases[0]; i++) {
        char *t = json_of(cases[i].in);
        assert_string_equal(t, cases[i].out);
        assert_true(valid_utf8((const unsigned char *)t, strlen(t)));
        free(t);
    }
    /* every byte value, in every position of a short window */
    unsigned char buf[4] = {0};
    for (unsigned a = 1; a < 256; a++)
        for (unsigned b = 0; b < 256; b += 3) {
            buf[0] = (unsigned char)a;
            buf[1] = (unsigned char)b;
            buf[2] = b ? 0xA9 : 0;
            char *t = json_of((const char *)buf);
            if (!valid_utf8((const unsigned char *)t, strlen(t)))
                fail_msg("bytes %02x %02x: '%s' is not UTF-8", a, b, t);
            for (const char *c = t; *c; c++)
                assert_false((unsigned char)*c < 0x20); /* no raw control */
            free(t);
        }
}

/* A problem file whose name is not UTF-8: `evaluate --json` and the
 * run.json of a search are UTF-8 all the same. */
static void json_outputs_are_utf8_for_a_latin1_path(void **state)
{
    (void)state;
    char path[512], dir[512], rj[600];
    snprintf(path, sizeof path, "%s/d\xe9sign\xff.yaml", tmpdir);
    char *t = slurp_file(KO_SOURCE_DIR "/problems/hinge_design.yaml");
    /* the base file is named relative to the copy's directory */
    char *e = edit_line(t, "base: hinged_thesis.yaml",
                        "base: " KO_SOURCE_DIR "/problems/hinged_thesis.yaml",
                        &(int){0});
    write_file(path, e);
    cli_result r = cli_run("evaluate", path, "--json", NULL);
    assert_int_equal(r.status, 0);
    assert_true(valid_utf8((const unsigned char *)r.out, strlen(r.out)));
    assert_non_null(strstr(r.out, "d\\ufffdsign\\ufffd.yaml"));
    cli_free(&r);
    snprintf(dir, sizeof dir, "%s/run", tmpdir);
    r = cli_run("optimize", path, "-o", dir, "--budget", "4", "-q",
                "--no-curves", NULL);
    assert_int_equal(r.status, 0);
    cli_free(&r);
    snprintf(rj, sizeof rj, "%s/run.json", dir);
    char *j = slurp_file(rj);
    assert_non_null(j);
    assert_true(valid_utf8((const unsigned char *)j, strlen(j)));
    assert_non_null(strstr(j, "d\\ufffdsign\\ufffd.yaml"));
    free(j);
    free(e);
    free(t);
}

int main(void)
{
    const struct CMUnitTest tests[] = {
        cmocka_unit_test(long_table_comment_stays_a_comment),
        cmocka_unit_test(table_line_numbers_count_long_lines_once),
        cmocka_unit_test(table_with_a_nul_byte_is_refused_at_its_line),
        cmocka_unit_test(overlong_table_path_is_refused_not_cut),
        cmocka_unit_test(device_problem_and_table_are_refused_at_once),
        cmocka_unit_test(fifo_problem_and_table_are_refused_without_blocking),
        cmocka_unit_test(oversized_files_are_refused_with_the_cap),
        cmocka_unit_test(many_keys_duplicate_found_and_merged),
        cmocka_unit_test(oversized_study_is_refused_before_reserving),
        cmocka_unit_test(help_problem_rows_are_whole),
        cmocka_unit_test(json_strings_are_utf8_whatever_the_bytes),
        cmocka_unit_test(json_outputs_are_utf8_for_a_latin1_path),
    };
    return cmocka_run_group_tests(tests, setup, teardown);
}
