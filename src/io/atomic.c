/*
 * io/atomic.c - write-to-temporary-then-rename output files.
 *
 * The sequence fflush -> ferror -> fsync -> fclose -> rename -> fsync(dir)
 * is the usual recipe for crash-safe replacement on POSIX file systems
 * (see e.g. the rename(2) and fsync(2) man pages): the data must reach the
 * disk before the rename makes it visible, otherwise a crash can leave an
 * empty file under the final name.
 */
#include "io/atomic.h"

#include "kneeopt/status.h"

#include <errno.h>
#include <fcntl.h>
#include <stdarg.h>
#include <stdlib.h>
#include <string.h>
#include <sys/stat.h>
#include <sys/types.h>
#include <unistd.h>

struct ko_afile {
    FILE *fp;   /* stream on the temporary */
    char *path; /* destination (owned copy) */
    char *tmp;  /* temporary file name (owned) */
    int direct; /* 1: the destination is a device or pipe (/dev/null,
                   /dev/stdout, a FIFO), written in place: renaming a
                   temporary onto it would replace the device node */
};

static void set_err(char *err, size_t errlen, const char *fmt, ...)
{
    va_list ap;

    if (!err || errlen == 0)
        return;
    va_start(ap, fmt);
    vsnprintf(err, errlen, fmt, ap);
    va_end(ap);
}

static char *dup_str(const char *s)
{
    size_t n = strlen(s) + 1;
    char *d = malloc(n);

    if (d)
        memcpy(d, s, n);
    return d;
}

/*
 * The process umask.  umask(2) can only be read by setting it, which races
 * with other threads creating files, so read Linux's /proc/self/status
 * (since 4.7) and fall back to the common default 022 elsewhere.
 */
static mode_t current_umask(void)
{
    FILE *fp = fopen("/proc/self/status", "r");
    char line[256];
    unsigned int mask = 022;

    if (!fp)
        return (mode_t)mask;
    while (fgets(line, sizeof line, fp)) {
        if (strncmp(line, "Umask:", 6) == 0) {
            if (sscanf(line + 6, "%o", &mask) != 1)
                mask = 022;
            break;
        }
    }
    fclose(fp);
    return (mode_t)(mask & 0777);
}

/*
 * mkstemp() creates the temporary with mode 0600; give the final file the
 * mode a plain fopen() would have given it (or keep an existing file's).
 */
static void set_final_mode(int fd, const char *path)
{
    struct stat st;
    mode_t mode;

    if (stat(path, &st) == 0 && S_ISREG(st.st_mode))
        mode = st.st_mode & 07777;
    else
        mode = (mode_t)0666 & ~current_umask();
    /* Failure (e.g. a file system without modes) only affects permissions. */
    (void)fchmod(fd, mode);
}

static void afile_free(ko_afile *f)
{
    free(f->path);
    free(f->tmp);
    free(f);
}

int ko_afile_open(const char *path, ko_afile **out, char *err, size_t errlen)
{
    static const char suffix[] = ".tmp.XXXXXX";
    ko_afile *f = NULL;
    size_t len;
    int fd = -1;

    if (out)
        *out = NULL;
    if (!path || !*path || !out) {
        set_err(err, errlen, "ko_afile_open: %s",
                !out ? "NULL output handle" : "empty file name");
        return KO_ERR_ARG;
    }
    len = strlen(path);
    f = calloc(1, sizeof *f);
    if (!f)
        goto nomem;
    {
        struct stat sb;
        if (stat(path, &sb) == 0 && !S_ISREG(sb.st_mode) &&
            !S_ISDIR(sb.st_mode)) {
            f->direct = 1;
            f->path = dup_str(path);
            if (!f->path)
                goto nomem;
            f->fp = fopen(path, "w");
            if (!f->fp) {
                int e = errno;
                set_err(err, errlen, "cannot open '%s' for writing: %s", path,
                        strerror(e));
                afile_free(f);
                return KO_ERR_IO;
            }
            *out = f;
            return KO_OK;
        }
        /* A symbolic link to a file (or to nothing yet): the rename below
         * would replace the link by a regular file and leave its target
         * unwritten (run as root, `-o /dev/stdout > file` replaced
         * /dev/stdout's link).  Writing the target instead would follow
         * links out of the run directories whose writers promise to stay
         * inside them, and through /proc/self/fd rename over a shell's
         * redirected file; so refuse, naming the way out. */
        if (lstat(path, &sb) == 0 && S_ISLNK(sb.st_mode)) {
            set_err(err, errlen,
                    "cannot write '%s': it is a symbolic link (outputs are "
                    "written to a temporary renamed onto the name, which would "
                    "replace the link and leave its target unwritten); give "
                    "the target's own path (or '-' where the option takes "
                    "standard output)",
                    path);
            afile_free(f);
            return KO_ERR_IO;
        }
    }
    f->path = dup_str(path);
    f->tmp = malloc(len + sizeof suffix);
    if (!f->path || !f->tmp)
        goto nomem;
    memcpy(f->tmp, path, len);
    memcpy(f->tmp + len, suffix, sizeof suffix);

    fd = mkstemp(f->tmp);
    if (fd < 0) {
        int e = errno;
        set_err(err, errlen, "cannot create '%s': %s", path, strerror(e));
        afile_free(f);
        return KO_ERR_IO;
    }
    set_final_mode(fd, path);
    f->fp = fdopen(fd, "w");
    if (!f->fp) {
        int e = errno;
        close(fd);
        unlink(f->tmp);
        set_err(err, errlen, "cannot open '%s' for writing: %s", path,
                strerror(e));
        afile_free(f);
        return KO_ERR_IO;
    }
    *out = f;
    return KO_OK;

nomem:
    set_err(err, errlen, "cannot create '%s': out of memory", path);
    if (f)
        afile_free(f);
    return KO_ERR_NOMEM;
}

FILE *ko_afile_stream(ko_afile *f)
{
    return f ? f->fp : NULL;
}

/* Best effort: make the rename itself durable by syncing the directory. */
static void sync_parent_dir(const char *path)
{
    const char *slash = strrchr(path, '/');
    char *dir;
    int fd;

    if (!slash) {
        dir = dup_str(".");
    } else {
        size_t n = (slash == path) ? 1 : (size_t)(slash - path);
        dir = malloc(n + 1);
        if (dir) {
            memcpy(dir, path, n);
            dir[n] = '\0';
        }
    }
    if (!dir)
        return;
    fd = open(dir, O_RDONLY | O_DIRECTORY);
    if (fd >= 0) {
        (void)fsync(fd);
        close(fd);
    }
    free(dir);
}

int ko_afile_commit(ko_afile *f, char *err, size_t errlen)
{
    int status = KO_OK;

    if (!f) {
        set_err(err, errlen, "ko_afile_commit: NULL file");
        return KO_ERR_ARG;
    }
    if (f->direct) {
        int bad = fflush(f->fp) != 0 || ferror(f->fp);
        if (fclose(f->fp) != 0)
            bad = 1;
        if (bad)
            set_err(err, errlen, "cannot write '%s': %s", f->path,
                    strerror(errno));
        afile_free(f);
        return bad ? KO_ERR_IO : KO_OK;
    }
    /* Only the first failure is reported; later steps still clean up. */
    if (fflush(f->fp) != 0) {
        set_err(err, errlen, "cannot write '%s': %s", f->path, strerror(errno));
        status = KO_ERR_IO;
    } else if (ferror(f->fp)) {
        /* errno of the failed write is long gone; say what we know. */
        set_err(err, errlen,
                "cannot write '%s': a write failed (disk full or I/O error)",
                f->path);
        status = KO_ERR_IO;
    } else if (fsync(fileno(f->fp)) != 0 && errno != EINVAL) {
        /* EINVAL: the file type cannot be synced, nothing to lose. */
        set_err(err, errlen, "cannot sync '%s': %s", f->path, strerror(errno));
        status = KO_ERR_IO;
    }
    if (fclose(f->fp) != 0 && status == KO_OK) {
        set_err(err, errlen, "cannot close '%s': %s", f->path, strerror(errno));
        status = KO_ERR_IO;
    }
    f->fp = NULL;
    if (status == KO_OK && rename(f->tmp, f->path) != 0) {
        set_err(err, errlen, "cannot rename '%s' to '%s': %s", f->tmp, f->path,
                strerror(errno));
        status = KO_ERR_IO;
    }
    if (status != KO_OK)
        unlink(f->tmp);
    else
        sync_parent_dir(f->path);
    afile_free(f);
    return status;
}

void ko_afile_abort(ko_afile *f)
{
    if (!f)
        return;
    if (f->fp)
        fclose(f->fp);
    if (!f->direct)
        unlink(f->tmp);
    afile_free(f);
}

/* Makes sure one path prefix `p` is a directory, creating it if absent. */
static int ensure_dir(const char *p, char *err, size_t errlen)
{
    struct stat st;

    if (stat(p, &st) == 0) {
        if (S_ISDIR(st.st_mode))
            return KO_OK;
        set_err(err, errlen, "cannot create directory '%s': %s", p,
                strerror(ENOTDIR));
        return KO_ERR_IO;
    }
    if (errno != ENOENT) {
        set_err(err, errlen, "cannot create directory '%s': %s", p,
                strerror(errno));
        return KO_ERR_IO;
    }
    if (mkdir(p, 0777) == 0)
        return KO_OK;
    /* Another process may have created it between stat and mkdir. */
    if (errno == EEXIST && stat(p, &st) == 0 && S_ISDIR(st.st_mode))
        return KO_OK;
    set_err(err, errlen, "cannot create directory '%s': %s", p,
            strerror(errno));
    return KO_ERR_IO;
}

int ko_mkdir_p(const char *dir, char *err, size_t errlen)
{
    char *buf;
    char *p;
    size_t len;
    int status = KO_OK;

    if (!dir || !*dir) {
        set_err(err, errlen, "ko_mkdir_p: empty directory name");
        return KO_ERR_ARG;
    }
    buf = dup_str(dir);
    if (!buf) {
        set_err(err, errlen, "cannot create directory '%s': out of memory",
                dir);
        return KO_ERR_NOMEM;
    }
    len = strlen(buf);
    while (len > 1 && buf[len - 1] == '/')
        buf[--len] = '\0';

    /* Walk the prefixes "a", "a/b", "a/b/c"; the root "/" always exists. */
    for (p = buf + 1;; p++) {
        char c = *p;
        if (c != '/' && c != '\0')
            continue;
        *p = '\0';
        status = ensure_dir(buf, err, errlen);
        *p = c;
        if (status != KO_OK && c != '\0' && err && errlen > 0) {
            /* a parent failed: name the directory that was asked for */
            char why[512];
            snprintf(why, sizeof why, "%s", err);
            set_err(err, errlen, "cannot create output directory '%s' (%s)",
                    dir, why);
        }
        if (status != KO_OK || c == '\0')
            break;
        while (p[1] == '/')
            p++;
    }
    if (status == KO_OK && access(buf, W_OK | X_OK) != 0) {
        set_err(err, errlen, "directory '%s' is not writable: %s", buf,
                strerror(errno));
        status = KO_ERR_IO;
    }
    free(buf);
    return status;
}
