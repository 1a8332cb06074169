/*
 * test_io_output.c - atomic output files, the CSV writer and SVG plots.
 *
 * Every test that touches the file system works in its own fresh
 * directory under /tmp (setup/teardown).  The SVG checks parse the output
 * minimally (root element, balanced tags, escaped text) rather than
 * comparing bytes, so that layout tweaks do not break them.
 */
#ifndef _POSIX_C_SOURCE
#define _POSIX_C_SOURCE 200809L
#endif

/* cmocka.h needs these first (clang-format would sort it to the top) */
/* clang-format off */
#include <stdarg.h>
#include <stddef.h>
#include <stdint.h>
#include <setjmp.h>
#include <cmocka.h>
/* clang-format on */

#include <ctype.h>
#include <dirent.h>
#include <errno.h>
#include <float.h>
#include <math.h>
#include <signal.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <sys/resource.h>
#include <sys/stat.h>
#include <unistd.h>

#include "io/atomic.h"
#include "io/csv.h"
#include "plot/svgplot.h"

/* The plot structs grew fields at their end (annotation, cval, faint;
 * note, gaps, cbar_label); these tests fill the first ones positionally
 * and leave the new ones zero, which is what they mean. */
#pragma GCC diagnostic ignored "-Wmissing-field-initializers"
#include "kneeopt/status.h"

/* ------------------------------------------------------------ helpers */

typedef struct scratch {
    char dir[64];
    char path[512]; /* scratch for building paths */
} scratch;

static const char *in_dir(scratch *s, const char *name)
{
    snprintf(s->path, sizeof s->path, "%s/%s", s->dir, name);
    return s->path;
}

static void rm_rf(const char *path)
{
    struct stat st;
    DIR *d;
    struct dirent *e;
    char sub[1024];

    if (lstat(path, &st) != 0)
        return;
    if (S_ISDIR(st.st_mode)) {
        d = opendir(path);
        if (d) {
            while ((e = readdir(d)) != NULL) {
                if (!strcmp(e->d_name, ".") || !strcmp(e->d_name, ".."))
                    continue;
                snprintf(sub, sizeof sub, "%s/%s", path, e->d_name);
                rm_rf(sub);
            }
            closedir(d);
        }
        rmdir(path);
    } else {
        unlink(path);
    }
}

static int setup_dir(void **state)
{
    scratch *s = calloc(1, sizeof *s);

    if (!s)
        return -1;
    strcpy(s->dir, "/tmp/ko_io_test.XXXXXX");
    if (!mkdtemp(s->dir)) {
        free(s);
        return -1;
    }
    *state = s;
    return 0;
}

static int teardown_dir(void **state)
{
    scratch *s = *state;

    rm_rf(s->dir);
    free(s);
    return 0;
}

/* Whole file as a NUL-terminated string (caller frees), NULL if absent. */
static char *slurp(const char *path, size_t *len)
{
    FILE *fp = fopen(path, "rb");
    char *buf = NULL;
    long n;

    if (!fp)
        return NULL;
    if (fseek(fp, 0, SEEK_END) == 0 && (n = ftell(fp)) >= 0 &&
        fseek(fp, 0, SEEK_SET) == 0) {
        buf = malloc((size_t)n + 1);
        if (buf && fread(buf, 1, (size_t)n, fp) != (size_t)n) {
            free(buf);
            buf = NULL;
        }
        if (buf) {
            buf[n] = '\0';
            if (len)
                *len = (size_t)n;
        }
    }
    fclose(fp);
    return buf;
}

static int exists(const char *path)
{
    struct stat st;
    return stat(path, &st) == 0;
}

/* Number of directory entries whose name contains ".tmp." */
static int count_temps(const char *dir)
{
    DIR *d = opendir(dir);
    struct dirent *e;
    int n = 0;

    if (!d)
        return -1;
    while ((e = readdir(d)) != NULL)
        if (strstr(e->d_name, ".tmp."))
            n++;
    closedir(d);
    return n;
}

static int count_entries(const char *dir)
{
    DIR *d = opendir(dir);
    struct dirent *e;
    int n = 0;

    if (!d)
        return -1;
    while ((e = readdir(d)) != NULL)
        if (strcmp(e->d_name, ".") && strcmp(e->d_name, ".."))
            n++;
    closedir(d);
    return n;
}

static void write_file(const char *path, const char *text)
{
    FILE *fp = fopen(path, "w");
    assert_non_null(fp);
    fputs(text, fp);
    assert_int_equal(fclose(fp), 0);
}

static size_t count_str(const char *hay, const char *needle)
{
    size_t n = 0, k = strlen(needle);
    const char *p = hay;

    while ((p = strstr(p, needle)) != NULL) {
        n++;
        p += k;
    }
    return n;
}

static int contains_ci(const char *hay, const char *needle)
{
    size_t k = strlen(needle);

    for (; *hay; hay++) {
        size_t i;
        for (i = 0; i < k; i++)
            if (tolower((unsigned char)hay[i]) !=
                tolower((unsigned char)needle[i]))
                break;
        if (i == k)
            return 1;
    }
    return 0;
}

/* CSV written to a memory stream, returned as a string (caller frees). */
typedef struct memout {
    char *buf;
    size_t len;
    FILE *fp;
} memout;

static void mem_open(memout *m)
{
    m->buf = NULL;
    m->len = 0;
    m->fp = open_memstream(&m->buf, &m->len);
    assert_non_null(m->fp);
}

static char *mem_close(memout *m)
{
    assert_int_equal(fclose(m->fp), 0);
    return m->buf;
}

/*
 * Minimal well-formedness check of an SVG document: starts with <svg,
 * ends with </svg>, tags balanced and properly nested, attribute values
 * quoted, and '&' only as one of the entities the writer uses, '<' and '>'
 * never raw in text or attribute values.  Returns NULL if fine, else a
 * static description of the first problem.
 */
static const char *xml_problem(const char *s)
{
    const char *stack[64];
    size_t lens[64];
    size_t depth = 0, roots = 0;
    const char *p = s;
    static const char *const ents[] = {"&amp;", "&lt;", "&gt;", "&quot;",
                                       "&#39;"};

    while (isspace((unsigned char)*p))
        p++;
    if (strncmp(p, "<svg", 4) != 0)
        return "does not start with <svg";
    while (*p) {
        if (*p == '&') {
            size_t i, ok = 0;
            for (i = 0; i < sizeof ents / sizeof ents[0]; i++)
                ok |= strncmp(p, ents[i], strlen(ents[i])) == 0;
            if (!ok)
                return "bare '&' in text";
            p++;
        } else if (*p == '>') {
            return "raw '>' in text";
        } else if (*p == '<') {
            const char *name;
            size_t nlen;
            int closing = p[1] == '/';
            p += closing ? 2 : 1;
            name = p;
            while (isalnum((unsigned char)*p) || *p == '-' || *p == ':' ||
                   *p == '_')
                p++;
            nlen = (size_t)(p - name);
            if (nlen == 0)
                return "tag without a name";
            /* attributes up to '>' with quoted values */
            while (*p && *p != '>') {
                if (*p == '"') {
                    for (p++; *p && *p != '"'; p++) {
                        if (*p == '<' || *p == '>')
                            return "raw '<' or '>' in an attribute";
                        if (*p == '&') {
                            size_t i, ok = 0;
                            for (i = 0; i < sizeof ents / sizeof ents[0]; i++)
                                ok |= strncmp(p, ents[i], strlen(ents[i])) == 0;
                            if (!ok)
                                return "bare '&' in an attribute";
                        }
                    }
                    if (!*p)
                        return "unterminated attribute value";
                } else if (*p == '<') {
                    return "'<' inside a tag";
                }
                p++;
            }
            if (!*p)
                return "unterminated tag";
            if (closing) {
                if (depth == 0)
                    return "closing tag without opening tag";
                depth--;
                if (lens[depth] != nlen ||
                    strncmp(stack[depth], name, nlen) != 0)
                    return "mismatched closing tag";
            } else if (p[-1] != '/') {
                if (depth == 0 && ++roots > 1)
                    return "more than one root element";
                if (depth == 64)
                    return "nested too deeply";
                stack[depth] = name;
                lens[depth] = nlen;
                depth++;
            } else if (depth == 0) {
                return "self-closing root";
            }
            p++; /* past '>' */
            if (depth == 0) {
                while (isspace((unsigned char)*p))
                    p++;
                if (*p)
                    return "content after the root element";
                if (nlen != 3 || strncmp(name, "svg", 3) != 0)
                    return "does not end with </svg>";
            }
        } else {
            p++;
        }
    }
    return depth == 0 ? NULL : "unclosed tags at the end";
}

static void assert_svg_ok(const char *svg)
{
    const char *why = xml_problem(svg);

    if (why)
        fail_msg("SVG not well-formed: %s", why);
    /* no stray non-finite numbers anywhere */
    assert_false(contains_ci(svg, "nan"));
    assert_false(contains_ci(svg, "inf"));
}

/*
 * Number of occurrences of `what` in the d attribute of the first
 * <path class="line" ...> of svg, or -1 if there is none.
 */
static int count_in_first_line(const char *svg, const char *what)
{
    const char *p = strstr(svg, "class=\"line\"");
    const char *d, *e;
    size_t k = strlen(what);
    int n = 0;

    if (!p)
        return -1;
    d = strstr(p, " d=\"");
    if (!d)
        return -1;
    d += 4;
    e = strchr(d, '"');
    for (; d + k <= e; d++)
        n += strncmp(d, what, k) == 0;
    return n;
}

/* ------------------------------------------------------------ CSV */

static void csv_quotes_only_fields_that_need_it(void **state)
{
    memout m;
    ko_csv c;
    char *out;

    (void)state;
    mem_open(&m);
    ko_csv_init(&c, m.fp, 0);
    ko_csv_row_begin(&c);
    assert_int_equal(ko_csv_field_str(&c, "plain"), KO_OK);
    assert_int_equal(ko_csv_field_str(&c, "a,b"), KO_OK);
    assert_int_equal(ko_csv_field_str(&c, "say \"hi\""), KO_OK);
    assert_int_equal(ko_csv_field_str(&c, "two\nlines"), KO_OK);
    assert_int_equal(ko_csv_field_str(&c, "cr\rhere"), KO_OK);
    assert_int_equal(ko_csv_field_str(&c, "with space"), KO_OK);
    assert_int_equal(ko_csv_field_str(&c, NULL), KO_OK);
    assert_int_equal(ko_csv_field_str(&c, ""), KO_OK);
    assert_int_equal(ko_csv_row_end(&c), KO_OK);
    out = mem_close(&m);
    assert_string_equal(out, "plain,\"a,b\",\"say \"\"hi\"\"\",\"two\nlines\","
                             "\"cr\rhere\",with space,,\n");
    assert_int_equal(c.status, KO_OK);
    free(out);
}

static void csv_nan_is_empty_and_inf_is_text(void **state)
{
    memout m;
    ko_csv c;
    char *out;

    (void)state;
    mem_open(&m);
    ko_csv_init(&c, m.fp, 0);
    ko_csv_row_begin(&c);
    ko_csv_field_num(&c, 1.5, 0);
    ko_csv_field_num(&c, NAN, 0);
    ko_csv_field_num(&c, HUGE_VAL, 0);
    ko_csv_field_num(&c, -HUGE_VAL, 0);
    ko_csv_field_int(&c, -42);
    ko_csv_field_num(&c, NAN, 0); /* trailing empty field */
    ko_csv_row_end(&c);
    out = mem_close(&m);
    assert_string_equal(out, "1.5,,inf,-inf,-42,\n");
    /* strtod reads the infinities back */
    assert_true(isinf(strtod("inf", NULL)) && strtod("-inf", NULL) < 0);
    free(out);
}

static void csv_17_digits_round_trip_exactly(void **state)
{
    const double v[] = {0.1,
                        1.0 / 3.0,
                        3.141592653589793,
                        -2.718281828459045e-7,
                        DBL_MIN,
                        DBL_MAX,
                        4.9406564584124654e-324, /* smallest denormal */
                        -0.0,
                        1e300,
                        123456789.12345679,
                        1.0000000000000002, /* nextafter(1, 2) */
                        -9007199254740993.0};
    size_t i;

    (void)state;
    for (i = 0; i < sizeof v / sizeof v[0]; i++) {
        memout m;
        char *out, *end;
        double back;
        mem_open(&m);
        assert_int_equal(ko_csv_num(m.fp, v[i], KO_CSV_DIGITS_EXACT), KO_OK);
        out = mem_close(&m);
        back = strtod(out, &end);
        assert_true(*end == '\0');
        if (memcmp(&back, &v[i], sizeof back) != 0)
            fail_msg("%.17g printed as '%s' reads back as %.17g", v[i], out,
                     back);
        free(out);
    }
}

static void csv_digits_set_significant_figures(void **state)
{
    memout m;
    ko_csv c;
    char *out;

    (void)state;
    mem_open(&m);
    ko_csv_init(&c, m.fp, 4);
    ko_csv_row_begin(&c);
    ko_csv_field_num(&c, 3.14159265, 0); /* writer default: 4 */
    ko_csv_field_num(&c, 3.14159265, 2); /* per field */
    ko_csv_field_num(&c, 1234567.0, 0);  /* %g switches to exponent */
    ko_csv_field_num(&c, 0.5, 99);       /* clamped to 17 */
    ko_csv_row_end(&c);
    out = mem_close(&m);
    assert_string_equal(out, "3.142,3.1,1.235e+06,0.5\n");
    free(out);
}

static void csv_row_of_one_empty_field_is_not_a_blank_line(void **state)
{
    memout m;
    ko_csv c;
    const double col[] = {1.0, NAN, 3.0};
    const char *const head[] = {"strain"};
    char *out;
    size_t i;

    (void)state;
    mem_open(&m);
    ko_csv_init(&c, m.fp, 0);
    assert_int_equal(ko_csv_row_strs(&c, head, 1), KO_OK);
    for (i = 0; i < 3; i++)
        assert_int_equal(ko_csv_row_nums(&c, &col[i], 1), KO_OK);
    out = mem_close(&m);
    /* pandas skips blank lines: the NaN row must not be one */
    assert_string_equal(out, "strain\n1\n\"\"\n3\n");
    free(out);
}

static void csv_row_helpers_write_header_and_numbers(void **state)
{
    memout m;
    ko_csv c;
    const char *const head[] = {"theta (deg)", "F, N", NULL};
    const double row[] = {30.0, -0.25, NAN};
    char *out;

    (void)state;
    mem_open(&m);
    ko_csv_init(&c, m.fp, 0);
    assert_int_equal(ko_csv_row_strs(&c, head, 3), KO_OK);
    assert_int_equal(ko_csv_row_nums(&c, row, 3), KO_OK);
    assert_int_equal(ko_csv_row_end(&c), KO_OK); /* an empty row */
    out = mem_close(&m);
    assert_string_equal(out, "theta (deg),\"F, N\",\n30,-0.25,\n\n");
    free(out);
}

static void csv_reports_stream_write_errors(void **state)
{
    FILE *ro = fopen("/dev/null", "r"); /* writes to it fail */
    ko_csv c;

    (void)state;
    assert_non_null(ro);
    ko_csv_init(&c, ro, 0);
    ko_csv_row_begin(&c);
    assert_int_equal(ko_csv_field_str(&c, "x"), KO_ERR_IO);
    ko_csv_field_num(&c, 1.0, 0);
    assert_int_equal(c.status, KO_ERR_IO); /* sticky */
    assert_int_equal(ko_csv_num(ro, 2.0, 17), KO_ERR_IO);
    assert_int_equal(ko_csv_str(ro, "a,b"), KO_ERR_IO);
    fclose(ro);
}

/* ------------------------------------------------------------ atomic */

static void afile_commit_creates_file_and_leaves_no_temp(void **state)
{
    scratch *s = *state;
    ko_afile *f = NULL;
    char err[256] = "", path[512], *text;

    snprintf(path, sizeof path, "%s", in_dir(s, "out.csv"));
    assert_int_equal(ko_afile_open(path, &f, err, sizeof err), KO_OK);
    assert_non_null(f);
    fputs("a,b\n1,2\n", ko_afile_stream(f));
    /* nothing visible under the final name before the commit */
    assert_false(exists(path));
    assert_int_equal(count_temps(s->dir), 1);
    assert_int_equal(ko_afile_commit(f, err, sizeof err), KO_OK);
    text = slurp(path, NULL);
    assert_non_null(text);
    assert_string_equal(text, "a,b\n1,2\n");
    assert_int_equal(count_temps(s->dir), 0);
    assert_int_equal(count_entries(s->dir), 1);
    free(text);
}

static void afile_commit_replaces_existing_file(void **state)
{
    scratch *s = *state;
    ko_afile *f = NULL;
    char path[512], *text;

    snprintf(path, sizeof path, "%s", in_dir(s, "r.txt"));
    write_file(path, "old content that is longer\n");
    assert_int_equal(ko_afile_open(path, &f, NULL, 0), KO_OK);
    fputs("new\n", ko_afile_stream(f));
    text = slurp(path, NULL);
    assert_string_equal(text, "old content that is longer\n");
    free(text);
    assert_int_equal(ko_afile_commit(f, NULL, 0), KO_OK);
    text = slurp(path, NULL);
    assert_string_equal(text, "new\n");
    free(text);
}

static void afile_new_file_gets_umask_mode_not_0600(void **state)
{
    scratch *s = *state;
    ko_afile *f = NULL;
    struct stat st;
    mode_t old = umask(027);

    assert_int_equal(ko_afile_open(in_dir(s, "m.txt"), &f, NULL, 0), KO_OK);
    fputs("x", ko_afile_stream(f));
    assert_int_equal(ko_afile_commit(f, NULL, 0), KO_OK);
    umask(old);
    assert_int_equal(stat(in_dir(s, "m.txt"), &st), 0);
    assert_int_equal(st.st_mode & 0777, 0640);
}

static void afile_abort_leaves_no_file_and_no_temp(void **state)
{
    scratch *s = *state;
    ko_afile *f = NULL;
    char path[512];

    snprintf(path, sizeof path, "%s", in_dir(s, "gone.csv"));
    assert_int_equal(ko_afile_open(path, &f, NULL, 0), KO_OK);
    fputs("partial", ko_afile_stream(f));
    ko_afile_abort(f);
    ko_afile_abort(NULL); /* no-op */
    assert_false(exists(path));
    assert_int_equal(count_entries(s->dir), 0);
}

static void afile_open_in_missing_directory_names_path(void **state)
{
    scratch *s = *state;
    ko_afile *f = (ko_afile *)&f; /* any non-NULL: must be reset to NULL */
    char err[512] = "", path[512];

    snprintf(path, sizeof path, "%s", in_dir(s, "missing/out.csv"));
    assert_int_equal(ko_afile_open(path, &f, err, sizeof err), KO_ERR_IO);
    assert_null(f);
    assert_non_null(strstr(err, path));
    assert_non_null(strstr(err, strerror(ENOENT)));
}

static void afile_open_below_regular_file_names_path(void **state)
{
    scratch *s = *state;
    ko_afile *f = NULL;
    char err[512] = "", path[512];

    /* tests run as root: a file used as a directory is unwritable anyway */
    write_file(in_dir(s, "file.txt"), "x");
    snprintf(path, sizeof path, "%s", in_dir(s, "file.txt/sub/out.csv"));
    assert_int_equal(ko_afile_open(path, &f, err, sizeof err), KO_ERR_IO);
    assert_null(f);
    assert_non_null(strstr(err, path));
    assert_non_null(strstr(err, strerror(ENOTDIR)));
}

/* An output path that is a symbolic link to a file, or a dangling one, is
 * refused and both the link and its target are left as they were: the
 * rename onto the name used to replace the link by a regular file and
 * leave the target unwritten.  A link to a device is written through, in
 * place, as the device itself is. */
static void afile_refuses_a_symbolic_link_and_leaves_it(void **state)
{
    scratch *s = *state;
    ko_afile *f = (ko_afile *)&f;
    char err[1024] = "", target[512], link[512], dangling[512], dev[512];
    struct stat st;

    snprintf(target, sizeof target, "%s", in_dir(s, "target.csv"));
    snprintf(link, sizeof link, "%s", in_dir(s, "link.csv"));
    snprintf(dangling, sizeof dangling, "%s", in_dir(s, "dangling.csv"));
    snprintf(dev, sizeof dev, "%s", in_dir(s, "null"));
    write_file(target, "kept\n");
    assert_int_equal(symlink("target.csv", link), 0);
    assert_int_equal(symlink("nowhere.csv", dangling), 0);
    assert_int_equal(symlink("/dev/null", dev), 0);

    assert_int_equal(ko_afile_open(link, &f, err, sizeof err), KO_ERR_IO);
    assert_null(f);
    assert_non_null(strstr(err, link));
    assert_non_null(strstr(err, "symbolic link"));
    assert_int_equal(lstat(link, &st), 0);
    assert_true(S_ISLNK(st.st_mode));
    char *text = slurp(target, NULL);
    assert_string_equal(text, "kept\n");
    free(text);

    f = (ko_afile *)&f;
    assert_int_equal(ko_afile_open(dangling, &f, err, sizeof err), KO_ERR_IO);
    assert_null(f);
    assert_int_equal(lstat(dangling, &st), 0);
    assert_true(S_ISLNK(st.st_mode));
    assert_false(exists(in_dir(s, "nowhere.csv")));
    assert_int_equal(count_temps(s->dir), 0);

    assert_int_equal(ko_afile_open(dev, &f, err, sizeof err), KO_OK);
    fputs("discarded\n", ko_afile_stream(f));
    assert_int_equal(ko_afile_commit(f, err, sizeof err), KO_OK);
    assert_int_equal(lstat(dev, &st), 0);
    assert_true(S_ISLNK(st.st_mode));
}

static void afile_rejects_bad_arguments(void **state)
{
    ko_afile *f = NULL;
    char err[128] = "";

    (void)state;
    assert_int_equal(ko_afile_open(NULL, &f, err, sizeof err), KO_ERR_ARG);
    assert_int_equal(ko_afile_open("", &f, err, sizeof err), KO_ERR_ARG);
    assert_int_equal(ko_afile_open("/tmp/x", NULL, err, sizeof err),
                     KO_ERR_ARG);
    assert_int_equal(ko_afile_commit(NULL, err, sizeof err), KO_ERR_ARG);
    assert_null(ko_afile_stream(NULL));
    assert_true(strlen(err) > 0);
}

/* A full disk, simulated with a file-size limit (writes fail with EFBIG). */
static void afile_commit_reports_failed_writes_and_removes_temp(void **state)
{
    scratch *s = *state;
    ko_afile *f = NULL;
    char err[512] = "", path[512], block[1024];
    struct rlimit old, lim;
    void (*oldsig)(int);
    int i, st;

    snprintf(path, sizeof path, "%s", in_dir(s, "big.csv"));
    memset(block, 'x', sizeof block);
    assert_int_equal(getrlimit(RLIMIT_FSIZE, &old), 0);
    assert_int_equal(ko_afile_open(path, &f, err, sizeof err), KO_OK);
    oldsig = signal(SIGXFSZ, SIG_IGN);
    lim = old;
    lim.rlim_cur = 4096;
    assert_int_equal(setrlimit(RLIMIT_FSIZE, &lim), 0);
    for (i = 0; i < 64; i++)
        fwrite(block, 1, sizeof block, ko_afile_stream(f));
    st = ko_afile_commit(f, err, sizeof err);
    setrlimit(RLIMIT_FSIZE, &old);
    signal(SIGXFSZ, oldsig);
    assert_int_equal(st, KO_ERR_IO);
    assert_non_null(strstr(err, path));
    assert_false(exists(path));
    assert_int_equal(count_entries(s->dir), 0);
}

static void afile_commit_refuses_stream_with_error_flag(void **state)
{
    scratch *s = *state;
    ko_afile *f = NULL;
    char err[512] = "", path[512];

    snprintf(path, sizeof path, "%s", in_dir(s, "e.csv"));
    assert_int_equal(ko_afile_open(path, &f, err, sizeof err), KO_OK);
    fputs("data\n", ko_afile_stream(f));
    /* reading a write-only stream fails and sets its error indicator */
    (void)fgetc(ko_afile_stream(f));
    assert_true(ferror(ko_afile_stream(f)));
    assert_int_equal(ko_afile_commit(f, err, sizeof err), KO_ERR_IO);
    assert_non_null(strstr(err, path));
    assert_false(exists(path));
    assert_int_equal(count_entries(s->dir), 0);
}

static void afile_commit_onto_directory_fails_and_removes_temp(void **state)
{
    scratch *s = *state;
    ko_afile *f = NULL;
    char err[512] = "", path[512];

    snprintf(path, sizeof path, "%s", in_dir(s, "adir"));
    assert_int_equal(mkdir(path, 0777), 0);
    assert_int_equal(ko_afile_open(path, &f, err, sizeof err), KO_OK);
    fputs("x", ko_afile_stream(f));
    assert_int_equal(ko_afile_commit(f, err, sizeof err), KO_ERR_IO);
    assert_non_null(strstr(err, path));
    assert_int_equal(count_temps(s->dir), 0);
    assert_int_equal(count_entries(path), 0); /* still an empty directory */
}

static void mkdir_p_creates_nested_directories(void **state)
{
    scratch *s = *state;
    char err[512] = "", path[512];
    struct stat st;

    snprintf(path, sizeof path, "%s", in_dir(s, "a/b//c/d/"));
    assert_int_equal(ko_mkdir_p(path, err, sizeof err), KO_OK);
    assert_int_equal(stat(in_dir(s, "a/b/c/d"), &st), 0);
    assert_true(S_ISDIR(st.st_mode));
    /* existing is fine */
    assert_int_equal(ko_mkdir_p(path, err, sizeof err), KO_OK);
    assert_int_equal(ko_mkdir_p(s->dir, err, sizeof err), KO_OK);
    assert_int_equal(ko_mkdir_p("/", err, sizeof err), KO_OK);
    /* and files can then be written there */
    write_file(in_dir(s, "a/b/c/d/f.txt"), "ok");
}

static void mkdir_p_fails_on_file_in_the_way(void **state)
{
    scratch *s = *state;
    char err[512] = "", path[512], file[512];

    snprintf(file, sizeof file, "%s", in_dir(s, "file.txt"));
    write_file(file, "x");
    snprintf(path, sizeof path, "%s", in_dir(s, "file.txt/sub/deeper"));
    assert_int_equal(ko_mkdir_p(path, err, sizeof err), KO_ERR_IO);
    assert_non_null(strstr(err, file));
    assert_non_null(strstr(err, strerror(ENOTDIR)));
    /* the path itself being a file is an error too */
    err[0] = '\0';
    assert_int_equal(ko_mkdir_p(file, err, sizeof err), KO_ERR_IO);
    assert_non_null(strstr(err, file));
    assert_non_null(strstr(err, strerror(ENOTDIR)));
    assert_int_equal(ko_mkdir_p("", err, sizeof err), KO_ERR_ARG);
    assert_int_equal(ko_mkdir_p(NULL, err, sizeof err), KO_ERR_ARG);
}

/* ------------------------------------------------------------ SVG plots */

static void svg_plot_is_well_formed_and_escapes_text(void **state)
{
    scratch *s = *state;
    const double x[] = {0, 10, 20, 30}, y[] = {1, 3, 2, 5};
    static const char longlab[] =
        "a legend label much too long to fit beside the plot even on two "
        "lines, so that its end is cut off";
    ko_plot_series ser[3] = {{"a&b <c> \"d\"", x, y, 4, KO_PLOT_LINE, 0},
                             {"nominal", x, y, 4, KO_PLOT_LINE_MARKERS, 1},
                             {longlab, x, y, 4, KO_PLOT_MARKERS, 0}};
    ko_plot_panel pan = {"T&C <panel>", "flexion \"deg\"", "y<0>", ser, 3};
    char err[256] = "", *svg;

    assert_int_equal(ko_svg_plot(in_dir(s, "p.svg"), "Fig & <1>", &pan, 1, 1,
                                 err, sizeof err),
                     KO_OK);
    svg = slurp(in_dir(s, "p.svg"), NULL);
    assert_non_null(svg);
    assert_svg_ok(svg);
    assert_non_null(strstr(svg, "a&amp;b &lt;c&gt; &quot;d&quot;"));
    assert_non_null(strstr(svg, "T&amp;C &lt;panel&gt;"));
    assert_non_null(strstr(svg, "flexion &quot;deg&quot;"));
    assert_non_null(strstr(svg, "y&lt;0&gt;"));
    assert_non_null(strstr(svg, "Fig &amp; &lt;1&gt;"));
    assert_non_null(strstr(svg, ">nominal<"));
    assert_null(strstr(svg, "<c>"));
    /* a too long label wraps once, then ends in an ellipsis (the whole
     * label stays in the data-series attribute, for scripts) */
    assert_null(strstr(svg, "cut off<"));
    assert_non_null(strstr(svg, "data-series=\"a legend label much too long "
                                "to fit beside the plot even on two lines, so "
                                "that its end is cut off\""));
    assert_non_null(strstr(svg, ">a legend label"));
    assert_non_null(strstr(svg, "\xE2\x80\xA6</tspan></text>"));
    assert_int_equal(count_temps(s->dir), 0);
    free(svg);
}

static void svg_plot_sanitizes_invalid_utf8_and_control_chars(void **state)
{
    scratch *s = *state;
    const double x[] = {0, 1}, y[] = {0, 1};
    ko_plot_series ser = {
        "bad\xff\xfe utf8\x01 ok \xc2\xb0", x, y, 2, KO_PLOT_LINE, 0};
    ko_plot_panel pan = {"t", "x", "y", &ser, 1};
    char *svg;

    assert_int_equal(ko_svg_plot(in_dir(s, "u.svg"), NULL, &pan, 1, 1, NULL, 0),
                     KO_OK);
    svg = slurp(in_dir(s, "u.svg"), NULL);
    assert_svg_ok(svg);
    assert_null(strchr(svg, '\x01'));
    assert_null(strstr(svg, "\xff"));
    assert_non_null(
        strstr(svg, "bad\xEF\xBF\xBD\xEF\xBF\xBD utf8  ok \xc2\xb0"));
    free(svg);
}

static void svg_plot_nan_breaks_line_and_never_prints_nan(void **state)
{
    scratch *s = *state;
    const double x[] = {0, 1, 2, NAN, 4, 5, HUGE_VAL};
    const double y[] = {1, 2, NAN, 4, 5, 6, 7};
    ko_plot_series ser = {NULL, x, y, 7, KO_PLOT_LINE_MARKERS, 0};
    ko_plot_panel pan = {"gaps", "x", "y", &ser, 1};
    char *svg;

    assert_int_equal(ko_svg_plot(in_dir(s, "g.svg"), NULL, &pan, 1, 1, NULL, 0),
                     KO_OK);
    svg = slurp(in_dir(s, "g.svg"), NULL);
    assert_svg_ok(svg);
    /* points 0-1, then 4-5: two subpaths */
    assert_int_equal(count_in_first_line(svg, "M"), 2);
    /* one marker per finite point: 4 */
    assert_int_equal(count_str(svg, "<circle"), 4);
    free(svg);
}

static void svg_plot_isolated_point_is_drawn_as_a_dot(void **state)
{
    scratch *s = *state;
    const double x[] = {0, 1, 2, 3, 4}, y[] = {1, NAN, 2, NAN, 3};
    ko_plot_series ser = {"dots", x, y, 5, KO_PLOT_LINE, 0};
    ko_plot_panel pan = {NULL, NULL, NULL, &ser, 1};
    char *svg;

    assert_int_equal(ko_svg_plot(in_dir(s, "d.svg"), NULL, &pan, 1, 1, NULL, 0),
                     KO_OK);
    svg = slurp(in_dir(s, "d.svg"), NULL);
    assert_svg_ok(svg);
    assert_int_equal(count_in_first_line(svg, "M"), 3);
    assert_int_equal(count_in_first_line(svg, "h0"), 3);
    free(svg);
}

static void svg_plot_constant_series_gets_a_finite_range(void **state)
{
    scratch *s = *state;
    const double x[] = {7, 7, 7}, y[] = {2.5, 2.5, 2.5};
    const double z[] = {0, 0};
    ko_plot_series a = {NULL, x, y, 3, KO_PLOT_LINE_MARKERS, 0};
    ko_plot_series b = {NULL, x, z, 2, KO_PLOT_LINE, 0};
    ko_plot_panel pan[2] = {{"c", "x", "y", &a, 1}, {"z", "x", "y", &b, 1}};
    char *svg;

    assert_int_equal(ko_svg_plot(in_dir(s, "c.svg"), NULL, pan, 2, 2, NULL, 0),
                     KO_OK);
    svg = slurp(in_dir(s, "c.svg"), NULL);
    assert_svg_ok(svg);
    /* ticks around the constants: 2.5 is labelled, and 7 on x */
    assert_non_null(strstr(svg, ">2.5<"));
    assert_non_null(strstr(svg, ">7.0<"));
    assert_int_equal(count_str(svg, "<circle"), 3);
    free(svg);
}

static void svg_plot_without_data_says_no_data(void **state)
{
    scratch *s = *state;
    const double x[] = {NAN, NAN}, y[] = {1, 2};
    ko_plot_series nanser = {"all missing", x, y, 2, KO_PLOT_LINE, 0};
    ko_plot_series empty = {"empty", NULL, NULL, 0, KO_PLOT_MARKERS, 0};
    ko_plot_panel pan[3] = {{"none", "x", "y", NULL, 0},
                            {"missing", "x", "y", &nanser, 1},
                            {"empty", "x", "y", &empty, 1}};
    char *svg;

    assert_int_equal(
        ko_svg_plot(in_dir(s, "n.svg"), "nothing", pan, 3, 0, NULL, 0), KO_OK);
    svg = slurp(in_dir(s, "n.svg"), NULL);
    assert_svg_ok(svg);
    assert_int_equal(count_str(svg, ">no data<"), 3);
    assert_int_equal(count_str(svg, "<rect x=\""), 3 + 1); /* frames + bg */
    free(svg);
}

static void svg_plot_series_beyond_palette_change_dash(void **state)
{
    scratch *s = *state;
    enum { NS = 10 };
    const double x[] = {0, 1}, y[] = {0, 1};
    ko_plot_series ser[NS];
    char *svg;
    ko_plot_panel pan;
    int i;

    for (i = 0; i < NS; i++)
        ser[i] = (ko_plot_series){"s", x, y, 2, KO_PLOT_LINE, 0};
    pan = (ko_plot_panel){"ten", "x", "y", ser, NS};
    assert_int_equal(ko_svg_plot(in_dir(s, "t.svg"), NULL, &pan, 1, 1, NULL, 0),
                     KO_OK);
    svg = slurp(in_dir(s, "t.svg"), NULL);
    assert_svg_ok(svg);
    /* 7 colours: series 7, 8, 9 are dashed, in the plot and the legend */
    assert_int_equal(count_str(svg, "stroke-dasharray"), 2 * 3);
    assert_null(strstr(svg, "stroke-opacity=\"0.5\""));
    free(svg);
}

static void svg_plot_many_series_become_a_band_with_compact_legend(void **state)
{
    scratch *s = *state;
    enum { NS = 40 };
    const double x[] = {0, 1}, y[] = {0, 1};
    ko_plot_series ser[NS];
    char labels[NS][16], *svg;
    ko_plot_panel pan;
    int i;

    for (i = 0; i < NS; i++) {
        snprintf(labels[i], sizeof labels[i], "s%02d", i);
        ser[i] = (ko_plot_series){labels[i], x, y, 2, KO_PLOT_LINE, i == 30};
    }
    pan = (ko_plot_panel){"many", "x", "y", ser, NS};
    assert_int_equal(ko_svg_plot(in_dir(s, "m.svg"), NULL, &pan, 1, 1, NULL, 0),
                     KO_OK);
    svg = slurp(in_dir(s, "m.svg"), NULL);
    assert_svg_ok(svg);
    assert_non_null(strstr(svg, "more</text>"));
    /* the highlighted series is listed even though it comes late */
    assert_non_null(strstr(svg, ">s30<"));
    assert_null(strstr(svg, ">s39<"));
    /* an ensemble: no dashes, the 39 others translucent, one halo */
    assert_null(strstr(svg, "stroke-dasharray"));
    assert_int_equal(count_str(svg, "stroke-opacity=\"0.5\""), NS - 1);
    assert_int_equal(count_str(svg, "class=\"halo\""), 1);
    free(svg);
}

static void svg_plot_long_legend_label_wraps_between_parts(void **state)
{
    scratch *s = *state;
    const double x[] = {0, 1}, y[] = {0, 1};
    ko_plot_series ser = {"hinge_offset = 10.5 (-1.5), scale = 0.9 (-0.1)",
                          x,
                          y,
                          2,
                          KO_PLOT_LINE,
                          0};
    ko_plot_panel pan = {"wrap", "x", "y", &ser, 1};
    char *svg;

    assert_int_equal(ko_svg_plot(in_dir(s, "w.svg"), NULL, &pan, 1, 1, NULL, 0),
                     KO_OK);
    svg = slurp(in_dir(s, "w.svg"), NULL);
    assert_svg_ok(svg);
    /* both parts complete, the second on its own line */
    assert_non_null(strstr(svg, ">hinge_offset = 10.5 (-1.5),<tspan"));
    assert_non_null(strstr(svg, ">scale = 0.9 (-0.1)</tspan>"));
    assert_null(strstr(svg, "\xE2\x80\xA6"));
    free(svg);
}

static void svg_plot_is_deterministic(void **state)
{
    scratch *s = *state;
    const double x[] = {0, 0.5, 1.25, 2}, y[] = {-1e-3, 4e-3, NAN, 1e-2};
    ko_plot_series ser = {"d", x, y, 4, KO_PLOT_LINE_MARKERS, 1};
    ko_plot_panel pan = {"det", "x", "y", &ser, 1};
    char *a, *b;
    size_t la = 0, lb = 0;

    assert_int_equal(ko_svg_plot(in_dir(s, "1.svg"), "t", &pan, 1, 1, NULL, 0),
                     KO_OK);
    assert_int_equal(ko_svg_plot(in_dir(s, "2.svg"), "t", &pan, 1, 1, NULL, 0),
                     KO_OK);
    a = slurp(in_dir(s, "1.svg"), &la);
    b = slurp(in_dir(s, "2.svg"), &lb);
    assert_non_null(a);
    assert_non_null(b);
    assert_int_equal(la, lb);
    assert_memory_equal(a, b, la);
    free(a);
    free(b);
}

static size_t count_of(const char *s, const char *what)
{
    size_t n = 0;
    for (const char *p = s; (p = strstr(p, what)) != NULL; p += strlen(what))
        n++;
    return n;
}

static void svg_plot_gaps_widen_the_axis_and_are_marked(void **state)
{
    scratch *s = *state;
    /* data up to x = 5, then missing up to 10 (failed frames): the axis
     * must reach 10, the gap be shaded once and crossed once */
    const double x[] = {0, 1, 2, 3, 4, 5, 6, 7, 8, 9, 10};
    const double y[] = {1, 2, 3, 4, 5, 6, NAN, NAN, NAN, NAN, NAN};
    const ko_plot_gap gap = {6, 10};
    ko_plot_series ser = {.label = "Fr", .x = x, .y = y, .n = 11};
    ko_plot_panel pan = {.title = "t", .xlabel = "theta (deg)",
                         .ylabel = "Fr (N)", .series = &ser, .nseries = 1,
                         .gaps = &gap, .ngaps = 1,
                         .gap_label = "failed frames (5)"};
    assert_int_equal(ko_svg_plot(in_dir(s, "gap.svg"), NULL, &pan, 1, 1, NULL,
                                 0),
                     KO_OK);
    char *svg = slurp(in_dir(s, "gap.svg"), NULL);
    assert_svg_ok(svg);
    assert_int_equal(count_of(svg, "class=\"gap\""), 1);
    assert_int_equal(count_of(svg, "class=\"gap-marker\""), 2); /* + legend */
    assert_non_null(strstr(svg, ">10</text>"));
    assert_non_null(strstr(svg, ">failed frames (5)</text>"));
    free(svg);
    /* without gaps the same data end the axis near 5 */
    pan.gaps = NULL;
    pan.ngaps = 0;
    assert_int_equal(ko_svg_plot(in_dir(s, "nogap.svg"), NULL, &pan, 1, 1,
                                 NULL, 0),
                     KO_OK);
    svg = slurp(in_dir(s, "nogap.svg"), NULL);
    assert_null(strstr(svg, ">10</text>"));
    assert_null(strstr(svg, "gap"));
    free(svg);
}

static void svg_plot_colour_bar_spans_viridis_over_the_values(void **state)
{
    scratch *s = *state;
    const double x[] = {0, 1}, y0[] = {0, 1}, y1[] = {1, 2}, y2[] = {2, 3};
    ko_plot_series ser[4] = {
        {.label = "a", .x = x, .y = y0, .n = 2, .cval = 0.5},
        {.label = "b", .x = x, .y = y1, .n = 2, .cval = 1.0},
        {.label = "c", .x = x, .y = y2, .n = 2, .cval = 1.5},
        {.label = "nominal", .x = x, .y = y1, .n = 2, .cval = 99,
         .highlight = 1}};
    ko_plot_panel pan = {.xlabel = "x (cm)", .ylabel = "y (N)", .series = ser,
                         .nseries = 4, .cbar_label = "hinge.x (cm)"};
    assert_int_equal(ko_svg_plot(in_dir(s, "cb.svg"), NULL, &pan, 1, 1, NULL,
                                 0),
                     KO_OK);
    char *svg = slurp(in_dir(s, "cb.svg"), NULL);
    assert_svg_ok(svg);
    /* the lowest value takes viridis's first colour (68, 1, 84), the
     * highest its last (253, 231, 37): van der Walt & Smith's table; the
     * highlighted series is black and left out of the scale (its 99) */
    assert_int_equal(count_of(svg, "stroke=\"#440154\""), 1);
    assert_int_equal(count_of(svg, "stroke=\"#FDE725\""), 1);
    assert_non_null(strstr(svg, "class=\"cbar\""));
    assert_non_null(strstr(svg, ">hinge.x (cm)</text>"));
    assert_non_null(strstr(svg, ">nominal</text>")); /* listed */
    assert_null(strstr(svg, ">a</text>"));           /* the bar stands in */
    assert_null(strstr(svg, ">99</text>"));
    free(svg);
}

static void svg_plot_rejects_null_arrays_and_writes_nothing(void **state)
{
    scratch *s = *state;
    const double x[] = {0, 1};
    ko_plot_series ser[2] = {{"ok", x, x, 2, KO_PLOT_LINE, 0},
                             {"bad", x, NULL, 2, KO_PLOT_LINE, 0}};
    ko_plot_series badstyle = {"st", x, x, 2, (ko_plot_style)7, 0};
    ko_plot_panel pan = {"p", "x", "y", ser, 2};
    ko_plot_panel pan2 = {"p", "x", "y", &badstyle, 1};
    char err[256] = "";

    assert_int_equal(
        ko_svg_plot(in_dir(s, "bad.svg"), NULL, &pan, 1, 1, err, sizeof err),
        KO_ERR_ARG);
    assert_non_null(strstr(err, "panel 0 series 1"));
    assert_int_equal(
        ko_svg_plot(in_dir(s, "bad.svg"), NULL, &pan2, 1, 1, err, sizeof err),
        KO_ERR_ARG);
    assert_int_equal(
        ko_svg_plot(in_dir(s, "bad.svg"), NULL, &pan, 0, 1, err, sizeof err),
        KO_ERR_ARG);
    assert_int_equal(ko_svg_plot(NULL, NULL, &pan, 1, 1, err, sizeof err),
                     KO_ERR_ARG);
    assert_int_equal(count_entries(s->dir), 0);
}

static void svg_plot_into_missing_directory_names_path(void **state)
{
    scratch *s = *state;
    const double x[] = {0, 1};
    ko_plot_series ser = {"ok", x, x, 2, KO_PLOT_LINE, 0};
    ko_plot_panel pan = {"p", "x", "y", &ser, 1};
    char err[512] = "", path[512];

    snprintf(path, sizeof path, "%s", in_dir(s, "nodir/plot.svg"));
    assert_int_equal(ko_svg_plot(path, NULL, &pan, 1, 1, err, sizeof err),
                     KO_ERR_IO);
    assert_non_null(strstr(err, path));
}

/* ------------------------------------------------------------ heat maps */

static void fill_grid(double *x, double *y, double *z, size_t nx, size_t ny,
                      double z0)
{
    size_t i, j;

    for (i = 0; i < nx; i++)
        x[i] = -1.0 + 0.25 * (double)i;
    for (j = 0; j < ny; j++)
        y[j] = 10.0 + 2.0 * (double)j;
    for (j = 0; j < ny; j++)
        for (i = 0; i < nx; i++)
            z[j * nx + i] = z0 + 0.1 * (double)i + 0.01 * (double)j;
}

static void svg_heatmap_writes_one_cell_per_value(void **state)
{
    scratch *s = *state;
    enum { NX = 10, NY = 10 };
    double x[NX], y[NY], z[4][NX * NY];
    ko_heat_panel hp[4];
    char err[256] = "", *svg;
    int a;

    for (a = 0; a < 4; a++) {
        fill_grid(x, y, z[a], NX, NY, (double)a);
        hp[a] = (ko_heat_panel){
            "flexion & co", "dx (mm)", "dy (mm)", NX, NY, x, y, z[a]};
    }
    z[2][17] = NAN;
    z[3][0] = NAN;
    z[3][99] = NAN;
    assert_int_equal(ko_svg_heatmap(in_dir(s, "h.svg"), "Sensitivity", hp, 4, 2,
                                    "peak <strain>", err, sizeof err),
                     KO_OK);
    svg = slurp(in_dir(s, "h.svg"), NULL);
    assert_non_null(svg);
    assert_svg_ok(svg);
    assert_int_equal(count_str(svg, "class=\"cell\""), 4 * NX * NY);
    assert_int_equal(count_str(svg, "fill=\"url(#hatch)\"/>"), 3);
    /* values printed: one text per finite cell */
    assert_int_equal(count_str(svg, "<g class=\"values\""), 4);
    assert_non_null(strstr(svg, "peak &lt;strain&gt;"));
    assert_non_null(strstr(svg, "class=\"colorbar\""));
    assert_non_null(strstr(svg, ">missing<"));
    free(svg);
}

static void svg_heatmap_colour_scale_is_shared_by_panels(void **state)
{
    scratch *s = *state;
    double x[2] = {0, 1}, y[1] = {0};
    double za[2] = {0.0, 1.0}, zb[2] = {10.0, 11.0};
    ko_heat_panel hp[2] = {{"a", "x", "y", 2, 1, x, y, za},
                           {"b", "x", "y", 2, 1, x, y, zb}};
    char *svg;

    assert_int_equal(
        ko_svg_heatmap(in_dir(s, "s.svg"), NULL, hp, 2, 2, "z", NULL, 0),
        KO_OK);
    svg = slurp(in_dir(s, "s.svg"), NULL);
    assert_svg_ok(svg);
    /* viridis ends: only the global min and max cells get them */
    assert_int_equal(count_str(svg, "fill=\"#440154\""), 1);
    assert_int_equal(count_str(svg, "fill=\"#fde725\""), 1);
    free(svg);
}

static void svg_heatmap_prints_values_only_up_to_12x12(void **state)
{
    scratch *s = *state;
    double x[13], y[13], z[169];
    ko_heat_panel hp;
    char *svg;

    fill_grid(x, y, z, 12, 12, 0.0);
    hp = (ko_heat_panel){"12", "x", "y", 12, 12, x, y, z};
    assert_int_equal(
        ko_svg_heatmap(in_dir(s, "12.svg"), NULL, &hp, 1, 1, NULL, NULL, 0),
        KO_OK);
    fill_grid(x, y, z, 13, 13, 0.0);
    hp = (ko_heat_panel){"13", "x", "y", 13, 13, x, y, z};
    assert_int_equal(
        ko_svg_heatmap(in_dir(s, "13.svg"), NULL, &hp, 1, 1, NULL, NULL, 0),
        KO_OK);
    svg = slurp(in_dir(s, "12.svg"), NULL);
    assert_svg_ok(svg);
    assert_int_equal(count_str(svg, "class=\"cell\""), 144);
    assert_non_null(strstr(svg, "<g class=\"values\""));
    free(svg);
    svg = slurp(in_dir(s, "13.svg"), NULL);
    assert_svg_ok(svg);
    assert_int_equal(count_str(svg, "class=\"cell\""), 169);
    assert_null(strstr(svg, "<g class=\"values\""));
    free(svg);
}

static void svg_heatmap_constant_and_missing_values_are_valid(void **state)
{
    scratch *s = *state;
    double x[3] = {3, 2, 1}, y[2] = {0.5, 0.7}; /* decreasing x is fine */
    double zc[6] = {4, 4, 4, 4, 4, 4};
    double zn[6] = {NAN, NAN, NAN, NAN, NAN, NAN};
    ko_heat_panel hp[3] = {{"const", "x", "y", 3, 2, x, y, zc},
                           {"gone", "x", "y", 3, 2, x, y, zn},
                           {"empty", "x", "y", 0, 0, NULL, NULL, NULL}};
    ko_heat_panel only_nan = {"gone", "x", "y", 3, 2, x, y, zn};
    char *svg;

    assert_int_equal(
        ko_svg_heatmap(in_dir(s, "c.svg"), "t", hp, 3, 3, "z", NULL, 0), KO_OK);
    svg = slurp(in_dir(s, "c.svg"), NULL);
    assert_svg_ok(svg);
    assert_int_equal(count_str(svg, "class=\"cell\""), 12);
    assert_int_equal(count_str(svg, ">no data<"), 2);
    assert_non_null(strstr(svg, ">4.00<")); /* value text of constant */
    free(svg);

    assert_int_equal(
        ko_svg_heatmap(in_dir(s, "n.svg"), NULL, &only_nan, 1, 1, "z", NULL, 0),
        KO_OK);
    svg = slurp(in_dir(s, "n.svg"), NULL);
    assert_svg_ok(svg);
    assert_null(strstr(svg, "class=\"colorbar\"")); /* no scale to show */
    assert_int_equal(count_str(svg, "fill=\"url(#hatch)\"/>"), 6);
    free(svg);
}

static void svg_heatmap_rejects_bad_centres(void **state)
{
    scratch *s = *state;
    double xbad[3] = {0, 2, 1}, xnan[3] = {0, NAN, 2}, y[1] = {0};
    double z[3] = {1, 2, 3};
    ko_heat_panel hp = {"p", "x", "y", 3, 1, xbad, y, z};
    char err[256] = "";

    assert_int_equal(ko_svg_heatmap(in_dir(s, "b.svg"), NULL, &hp, 1, 1, NULL,
                                    err, sizeof err),
                     KO_ERR_INPUT);
    assert_non_null(strstr(err, "panel 0"));
    hp.x = xnan;
    assert_int_equal(ko_svg_heatmap(in_dir(s, "b.svg"), NULL, &hp, 1, 1, NULL,
                                    err, sizeof err),
                     KO_ERR_NONFINITE);
    hp.x = xbad;
    hp.z = NULL;
    assert_int_equal(ko_svg_heatmap(in_dir(s, "b.svg"), NULL, &hp, 1, 1, NULL,
                                    err, sizeof err),
                     KO_ERR_ARG);
    assert_int_equal(count_entries(s->dir), 0);
}

/* ------------------------------------------------------------ main */

#define T(f) cmocka_unit_test_setup_teardown(f, setup_dir, teardown_dir)

int main(void)
{
    const struct CMUnitTest tests[] = {
        cmocka_unit_test(csv_quotes_only_fields_that_need_it),
        cmocka_unit_test(csv_nan_is_empty_and_inf_is_text),
        cmocka_unit_test(csv_17_digits_round_trip_exactly),
        cmocka_unit_test(csv_digits_set_significant_figures),
        cmocka_unit_test(csv_row_of_one_empty_field_is_not_a_blank_line),
        cmocka_unit_test(csv_row_helpers_write_header_and_numbers),
        cmocka_unit_test(csv_reports_stream_write_errors),
        T(afile_commit_creates_file_and_leaves_no_temp),
        T(afile_commit_replaces_existing_file),
        T(afile_new_file_gets_umask_mode_not_0600),
        T(afile_abort_leaves_no_file_and_no_temp),
        T(afile_open_in_missing_directory_names_path),
        T(afile_open_below_regular_file_names_path),
        T(afile_refuses_a_symbolic_link_and_leaves_it),
        cmocka_unit_test(afile_rejects_bad_arguments),
        T(afile_commit_reports_failed_writes_and_removes_temp),
        T(afile_commit_refuses_stream_with_error_flag),
        T(afile_commit_onto_directory_fails_and_removes_temp),
        T(mkdir_p_creates_nested_directories),
        T(mkdir_p_fails_on_file_in_the_way),
        T(svg_plot_is_well_formed_and_escapes_text),
        T(svg_plot_sanitizes_invalid_utf8_and_control_chars),
        T(svg_plot_nan_breaks_line_and_never_prints_nan),
        T(svg_plot_isolated_point_is_drawn_as_a_dot),
        T(svg_plot_constant_series_gets_a_finite_range),
        T(svg_plot_without_data_says_no_data),
        T(svg_plot_series_beyond_palette_change_dash),
        T(svg_plot_many_series_become_a_band_with_compact_legend),
        T(svg_plot_long_legend_label_wraps_between_parts),
        T(svg_plot_is_deterministic),
        T(svg_plot_gaps_widen_the_axis_and_are_marked),
        T(svg_plot_colour_bar_spans_viridis_over_the_values),
        T(svg_plot_rejects_null_arrays_and_writes_nothing),
        T(svg_plot_into_missing_directory_names_path),
        T(svg_heatmap_writes_one_cell_per_value),
        T(svg_heatmap_colour_scale_is_shared_by_panels),
        T(svg_heatmap_prints_values_only_up_to_12x12),
        T(svg_heatmap_constant_and_missing_values_are_valid),
        T(svg_heatmap_rejects_bad_centres),
    };

    return cmocka_run_group_tests(tests, NULL, NULL);
}
