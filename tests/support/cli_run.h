/*
 * cli_run.h - test helpers: run kneeopt commands in-process, and make
 * problem files by editing the shipped ones line by line.
 */
#ifndef KO_TEST_CLI_RUN_H
#define KO_TEST_CLI_RUN_H

#include <stdarg.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <unistd.h>

#include "cli/cli.h"

typedef struct cli_result {
    int status;
    char *out; /* standard output, NUL-terminated (owned) */
    char *err; /* standard error */
} cli_result;

static inline char *slurp_stream(FILE *f)
{
    long n;
    fflush(f);
    fseek(f, 0, SEEK_END);
    n = ftell(f);
    rewind(f);
    char *s = malloc((size_t)n + 1);
    size_t got = fread(s, 1, (size_t)n, f);
    s[got] = '\0';
    return s;
}

/* Runs `kneeopt ARGS...` (NULL-terminated) in this process. */
static inline cli_result cli_run(const char *arg0, ...)
{
    const char *argv[64];
    int argc = 0;
    va_list ap;
    argv[argc++] = "kneeopt";
    va_start(ap, arg0);
    for (const char *a = arg0; a && argc < 63; a = va_arg(ap, const char *))
        argv[argc++] = a;
    va_end(ap);
    argv[argc] = NULL;
    FILE *o = tmpfile(), *e = tmpfile();
    cli_result r;
    r.status = ko_cli_main(argc, (char *const *)argv, o, e);
    r.out = slurp_stream(o);
    r.err = slurp_stream(e);
    fclose(o);
    fclose(e);
    return r;
}

static inline void cli_free(cli_result *r)
{
    free(r->out);
    free(r->err);
}

/* Column index of a name in a CSV header line, or -1. */
static inline int csv_column(const char *header, const char *name)
{
    int col = 0;
    size_t len = strlen(name);
    for (const char *s = header; *s && *s != '\n'; col++) {
        size_t f = strcspn(s, ",\n");
        if (f == len && !strncmp(s, name, len))
            return col;
        s += f;
        if (*s == ',')
            s++;
    }
    return -1;
}

/* 1 when text is a whole CSV file: it starts with `first_field,`, ends
 * with a newline, and every line has as many commas as the header (the
 * files checked have no quoted fields); 0 otherwise. */
static inline int csv_is_whole(const char *text, const char *first_field)
{
    size_t len = strlen(text), ff = strlen(first_field);
    if (len == 0 || text[len - 1] != '\n' || strncmp(text, first_field, ff) ||
        text[ff] != ',')
        return 0;
    int commas = -1, c = 0;
    for (const char *q = text; *q; q++) {
        if (*q == ',')
            c++;
        if (*q == '\n') {
            if (commas < 0)
                commas = c;
            if (c != commas)
                return 0;
            c = 0;
        }
    }
    return 1;
}

static inline char *slurp_file(const char *path)
{
    FILE *f = fopen(path, "rb");
    if (!f)
        return NULL;
    char *s = slurp_stream(f);
    fclose(f);
    return s;
}

/* Writes text to a new file in dir; returns its path (static buffer per
 * call site is not reentrant: the caller copies it). */
static inline void write_file(const char *path, const char *text)
{
    FILE *f = fopen(path, "wb");
    fputs(text, f);
    fclose(f);
}

/* A fresh temporary directory. */
static inline void make_tmpdir(char *buf, size_t len)
{
    snprintf(buf, len, "/tmp/kneeopt_test_XXXXXX");
    if (!mkdtemp(buf))
        buf[0] = '\0';
}

/* Removes a directory made by make_tmpdir and all it holds; 0 on success. */
static inline int remove_tmpdir(const char *dir)
{
    char cmd[300];
    if (!dir[0])
        return 0;
    snprintf(cmd, sizeof cmd, "rm -rf '%s'", dir);
    return system(cmd) == 0 ? 0 : -1;
}

/*
 * Line-based edit of a text: the first line that starts with `match`
 * (after leading spaces are kept as part of the line) is replaced by
 * `repl` (NULL deletes it; a repl starting with "+" is inserted after the
 * line instead).  Returns a new string and the 1-based number of the line
 * edited (the inserted line's number for "+").
 */
static inline char *edit_line(const char *text, const char *match, const char *repl,
                       int *lineno)
{
    size_t cap = strlen(text) + (repl ? strlen(repl) : 0) + 16;
    char *out = malloc(cap), *w = out;
    const char *p = text;
    int line = 1, done = 0;
    *lineno = 0;
    while (*p) {
        const char *nl = strchr(p, '\n');
        size_t len = nl ? (size_t)(nl - p + 1) : strlen(p);
        if (!done && strncmp(p, match, strlen(match)) == 0) {
            done = 1;
            if (repl && repl[0] == '+') {
                memcpy(w, p, len);
                w += len;
                w += sprintf(w, "%s\n", repl + 1);
                *lineno = line + 1;
                line++;
            } else if (repl) {
                w += sprintf(w, "%s\n", repl);
                *lineno = line;
            } else {
                *lineno = line;
            }
        } else {
            memcpy(w, p, len);
            w += len;
        }
        p += len;
        line++;
    }
    *w = '\0';
    return out;
}

#endif
