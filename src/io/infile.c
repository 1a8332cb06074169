/* io/infile.c - input files read whole, regular files only, with a cap. */
#include "io/infile.h"
#include "io/outdir.h"

#include "kneeopt/status.h"

#include <errno.h>
#include <fcntl.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <sys/stat.h>
#include <unistd.h>

/* "has N bytes; WHAT may have at most MAX (M MiB)". */
static int too_big(unsigned long long n, int more, size_t max, const char *what,
                   char *why, size_t whylen)
{
    snprintf(why, whylen, "has %s%llu bytes; %s may have at most %zu (%zu MiB)",
             more ? "more than " : "", n, what, max, max >> 20);
    return KO_ERR_IO;
}

static int refuse(mode_t m, const char *what, char *why, size_t whylen)
{
    snprintf(why, whylen, "is %s; %s must be a regular file", ko_file_kind(m), what);
    return KO_ERR_IO;
}

int ko_infile_read(const char *path, size_t max, const char *what, char **text,
                   size_t *len, int *errnum, const char **verb, char *why,
                   size_t whylen)
{
    struct stat st;
    char *buf = NULL;
    size_t n = 0, cap;
    int fd, rc = KO_OK;

    *text = NULL;
    *len = 0;
    *errnum = 0;
    *verb = "open";
    if (whylen)
        why[0] = '\0';
    /* Look before opening: opening some devices has effects of its own,
     * and opening a FIFO for reading waits for a writer. */
    if (stat(path, &st) != 0) {
        *errnum = errno;
        return KO_ERR_IO;
    }
    if (!S_ISREG(st.st_mode))
        return refuse(st.st_mode, what, why, whylen);
    if ((unsigned long long)st.st_size > max)
        return too_big((unsigned long long)st.st_size, 0, max, what, why,
                       whylen);
    /* The name may have been replaced since: open without blocking and
     * check what was opened. */
    fd = open(path, O_RDONLY | O_NONBLOCK | O_NOCTTY | O_CLOEXEC);
    if (fd < 0) {
        *errnum = errno;
        return KO_ERR_IO;
    }
    if (fstat(fd, &st) != 0) {
        *errnum = errno;
        *verb = "read";
        close(fd);
        return KO_ERR_IO;
    }
    if (!S_ISREG(st.st_mode)) {
        close(fd);
        return refuse(st.st_mode, what, why, whylen);
    }
    /* The size is a first guess: the file may grow (or be a /proc file
     * that reports 0), so read to the end, but never past the cap. */
    cap = (size_t)st.st_size < max ? (size_t)st.st_size + 1 : max + 1;
    if (cap < 4096)
        cap = max + 1 < 4096 ? max + 1 : 4096;
    buf = malloc(cap + 1);
    if (!buf) {
        close(fd);
        return KO_ERR_NOMEM;
    }
    for (;;) {
        if (n == cap) {
            if (cap > max) {
                rc = too_big(max, 1, max, what, why, whylen);
                break;
            }
            size_t nc = cap > max / 2 ? max + 1 : 2 * cap;
            char *p = realloc(buf, nc + 1);
            if (!p) {
                rc = KO_ERR_NOMEM;
                break;
            }
            buf = p;
            cap = nc;
        }
        ssize_t got = read(fd, buf + n, cap - n);
        if (got < 0 && errno == EINTR)
            continue;
        if (got < 0) {
            *errnum = errno;
            *verb = "read";
            rc = KO_ERR_IO;
            break;
        }
        if (got == 0)
            break;
        n += (size_t)got;
        if (n > max) {
            rc = too_big(max, 1, max, what, why, whylen);
            break;
        }
    }
    close(fd);
    if (rc != KO_OK) {
        free(buf);
        return rc;
    }
    buf[n] = '\0';
    *text = buf;
    *len = n;
    return KO_OK;
}

void ko_lines_init(ko_lines *l, const char *text, size_t len)
{
    l->p = text;
    l->end = text + len;
    l->lineno = 0;
}

int ko_lines_next(ko_lines *l, const char **line, size_t *n)
{
    if (l->p >= l->end)
        return 0;
    const char *nl = memchr(l->p, '\n', (size_t)(l->end - l->p));
    const char *stop = nl ? nl : l->end;
    *line = l->p;
    *n = (size_t)(stop - l->p);
    if (*n > 0 && (*line)[*n - 1] == '\r')
        (*n)--;
    l->p = nl ? nl + 1 : l->end;
    l->lineno++;
    return 1;
}
