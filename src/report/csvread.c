/* csvread.c - a streaming reader of kneeopt's CSV files (see csvread.h). */
#include "report/csvread.h"
#include "kneeopt/status.h"

#include <errno.h>
#include <fcntl.h>
#include <math.h>
#include <stdlib.h>
#include <string.h>
#include <sys/stat.h>
#include <unistd.h>

#define MAX_RECORD (1u << 20)

int ko_csvr_open(ko_csvr *r, const char *path, char *err, size_t errlen)
{
    memset(r, 0, sizeof *r);
    r->path = path;
    int fd = open(path, O_RDONLY | O_NONBLOCK);
    if (fd < 0) {
        snprintf(err, errlen, "%s: cannot open: %s", path, strerror(errno));
        return KO_ERR_IO;
    }
    struct stat sb;
    if (fstat(fd, &sb) != 0 || !S_ISREG(sb.st_mode)) {
        snprintf(err, errlen, "%s: not a regular file", path);
        close(fd);
        return KO_ERR_IO;
    }
    int fl = fcntl(fd, F_GETFL);
    if (fl >= 0)
        fcntl(fd, F_SETFL, fl & ~O_NONBLOCK);
    r->fp = fdopen(fd, "r");
    if (!r->fp) {
        snprintf(err, errlen, "%s: cannot open: %s", path, strerror(errno));
        close(fd);
        return KO_ERR_IO;
    }
    return KO_OK;
}

void ko_csvr_close(ko_csvr *r)
{
    if (r->fp)
        fclose(r->fp);
    free(r->f);
    free(r->buf);
    free(r->off);
    memset(r, 0, sizeof *r);
}

void ko_csvr_header_free(char **h, size_t nh)
{
    for (size_t i = 0; h && i < nh; i++)
        free(h[i]);
    free(h);
}

int ko_csvr_header(ko_csvr *r, char ***h, size_t *nh, char *err,
                   size_t errlen)
{
    *h = NULL;
    *nh = 0;
    int got = ko_csvr_next(r, err, errlen);
    if (got <= 0) {
        if (got == 0)
            snprintf(err, errlen, "%s: empty file (no header)", r->path);
        return KO_ERR_PARSE;
    }
    char **c = calloc(r->nf, sizeof *c);
    if (!c)
        return KO_ERR_NOMEM;
    for (size_t i = 0; i < r->nf; i++)
        if (!(c[i] = strdup(r->f[i]))) {
            ko_csvr_header_free(c, r->nf);
            return KO_ERR_NOMEM;
        }
    *h = c;
    *nh = r->nf;
    return KO_OK;
}

static int put(ko_csvr *r, char c)
{
    if (r->len + 1 >= r->cap) {
        size_t nc = r->cap ? 2 * r->cap : 256;
        char *nb = realloc(r->buf, nc);
        if (!nb)
            return -1;
        r->buf = nb;
        r->cap = nc;
    }
    r->buf[r->len++] = c;
    return 0;
}

static int field_end(ko_csvr *r)
{
    if (put(r, '\0'))
        return -1;
    if (r->nf == r->capf) {
        size_t nc = r->capf ? 2 * r->capf : 32;
        size_t *no = realloc(r->off, nc * sizeof *no);
        if (!no)
            return -1;
        r->off = no;
        char **nf = realloc(r->f, nc * sizeof *nf);
        if (!nf)
            return -1;
        r->f = nf;
        r->capf = nc;
    }
    r->nf++;
    return 0;
}

int ko_csvr_next(ko_csvr *r, char *err, size_t errlen)
{
    int c, quoted = 0, any = 0;
    size_t start = 0;
    r->nf = 0;
    r->len = 0;
    r->line++;
    int startline = r->line;
    for (;;) {
        c = getc(r->fp);
        if (c == EOF) {
            if (ferror(r->fp)) {
                snprintf(err, errlen, "%s: read error", r->path);
                return -1;
            }
            if (!any)
                return 0;
            if (quoted) {
                snprintf(err, errlen, "%s:%d: a quoted field is not closed",
                         r->path, startline);
                return -1;
            }
            break;
        }
        any = 1;
        if (r->len > MAX_RECORD) {
            snprintf(err, errlen, "%s:%d: a record longer than %u bytes",
                     r->path, startline, MAX_RECORD);
            return -1;
        }
        if (quoted) {
            if (c == '"') {
                int d = getc(r->fp);
                if (d == '"') {
                    if (put(r, '"'))
                        goto nomem;
                    continue;
                }
                quoted = 0;
                if (d == EOF)
                    continue;
                c = d;
            } else {
                if (c == '\n')
                    r->line++;
                if (put(r, (char)c))
                    goto nomem;
                continue;
            }
        }
        if (c == '"' && r->len == start) {
            quoted = 1;
        } else if (c == ',') {
            size_t s = start;
            if (field_end(r))
                goto nomem;
            r->off[r->nf - 1] = s;
            start = r->len;
        } else if (c == '\n') {
            break;
        } else if (c == '\r') {
            /* dropped before "\n" */
        } else if (put(r, (char)c)) {
            goto nomem;
        }
    }
    {
        size_t s = start;
        if (field_end(r))
            goto nomem;
        r->off[r->nf - 1] = s;
    }
    for (size_t i = 0; i < r->nf; i++)
        r->f[i] = r->buf + r->off[i];
    return 1;
nomem:
    snprintf(err, errlen, "%s: out of memory", r->path);
    return -1;
}

int ko_csvr_col(char *const *h, size_t nh, const char *name)
{
    for (size_t i = 0; i < nh; i++)
        if (!strcmp(h[i], name))
            return (int)i;
    return -1;
}

int ko_csvr_num(const char *s, double *v)
{
    if (!*s) {
        *v = NAN;
        return 0;
    }
    char *end;
    errno = 0;
    *v = strtod(s, &end);
    if (end == s || *end)
        return -1;
    return 0;
}
