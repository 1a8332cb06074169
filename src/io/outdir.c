/*
 * io/outdir.c - the output directory's lock and its leftovers.
 *
 * flock(2) rather than fcntl(2) record locks: a record lock belongs to the
 * process and is dropped when ANY descriptor of the file is closed (so a
 * library that opens the file again would lose it), and a flock lock is
 * not.  flock is BSD and Linux, not POSIX, hence _DEFAULT_SOURCE.
 */
#define _DEFAULT_SOURCE
#include "io/outdir.h"

#include "kneeopt/status.h"

#include <dirent.h>
#include <errno.h>
#include <fcntl.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <sys/file.h>
#include <sys/stat.h>
#include <time.h>
#include <unistd.h>

struct ko_outdir_lock {
    int fd;
    char *path;
};

/* The holder's process id as its lock file says, or 0 when it has not
 * written it yet.  The holder writes it right after it takes the lock, so
 * an empty file is read again for a little while. */
static long holder_pid(int fd)
{
    for (int attempt = 0; attempt < 100; attempt++) {
        char buf[32];
        ssize_t n = pread(fd, buf, sizeof buf - 1, 0);
        if (n > 0 && buf[n - 1] == '\n') {
            buf[n] = '\0';
            return strtol(buf, NULL, 10);
        }
        struct timespec ts = {0, 2000000}; /* 2 ms */
        nanosleep(&ts, NULL);
    }
    return 0;
}

int ko_outdir_lock_take(const char *dir, ko_outdir_lock **out, char *err,
                        size_t errlen)
{
    *out = NULL;
    size_t n = strlen(dir) + sizeof "/" KO_OUTDIR_LOCK_NAME;
    char *path = malloc(n);
    if (!path)
        return KO_ERR_NOMEM;
    snprintf(path, n, "%s/%s", dir, KO_OUTDIR_LOCK_NAME);
    /* A holder removes the file when it lets go; a process that opened it
     * just before would then lock a file no longer in the directory, so
     * the lock counts only if the file locked is still the one named. */
    for (int attempt = 0; attempt < 100; attempt++) {
        int fd = open(path, O_RDWR | O_CREAT | O_CLOEXEC | O_NOFOLLOW, 0666);
        if (fd < 0) {
            snprintf(err, errlen, "cannot create the lock file %s: %s", path,
                     strerror(errno));
            free(path);
            return KO_ERR_IO;
        }
        if (flock(fd, LOCK_EX | LOCK_NB) != 0) {
            int e = errno;
            long pid = e == EWOULDBLOCK ? holder_pid(fd) : 0;
            close(fd);
            if (e != EWOULDBLOCK) {
                snprintf(err, errlen, "cannot lock %s: %s", path, strerror(e));
                free(path);
                return KO_ERR_IO;
            }
            char who[48] = "another process", id[24] = "PID";
            if (pid > 0) {
                snprintf(who, sizeof who, "process %ld", pid);
                snprintf(id, sizeof id, "%ld", pid);
            }
            snprintf(err, errlen,
                     "%s is in use: %s is writing to it (it holds %s); wait "
                     "for it to end, or stop it (kill -INT %s), then run "
                     "again",
                     dir, who, path, id);
            free(path);
            return KO_ERR_INPUT;
        }
        struct stat held, named;
        if (fstat(fd, &held) != 0 || stat(path, &named) != 0 ||
            held.st_dev != named.st_dev || held.st_ino != named.st_ino) {
            close(fd);
            continue;
        }
        char buf[32];
        int len = snprintf(buf, sizeof buf, "%ld\n", (long)getpid());
        if (ftruncate(fd, 0) != 0 || pwrite(fd, buf, (size_t)len, 0) != len) {
            snprintf(err, errlen, "cannot write the lock file %s: %s", path,
                     strerror(errno));
            close(fd);
            free(path);
            return KO_ERR_IO;
        }
        ko_outdir_lock *l = malloc(sizeof *l);
        if (!l) {
            close(fd);
            free(path);
            return KO_ERR_NOMEM;
        }
        l->fd = fd;
        l->path = path;
        *out = l;
        return KO_OK;
    }
    snprintf(err, errlen, "cannot lock %s: it keeps being replaced", path);
    free(path);
    return KO_ERR_IO;
}

void ko_outdir_lock_release(ko_outdir_lock *l)
{
    if (!l)
        return;
    /* removed while still held: see ko_outdir_lock_take */
    unlink(l->path);
    close(l->fd);
    free(l->path);
    free(l);
}

/* "NAME.tmp.XXXXXX" as mkstemp completes ko_afile_open's template. */
static int is_temporary(const char *name)
{
    size_t n = strlen(name);
    if (n < 12 || strncmp(name + n - 11, ".tmp.", 5) != 0)
        return 0;
    for (size_t i = n - 6; i < n; i++)
        if (!((name[i] >= 'a' && name[i] <= 'z') ||
              (name[i] >= 'A' && name[i] <= 'Z') ||
              (name[i] >= '0' && name[i] <= '9')))
            return 0;
    return 1;
}

static int remove_in(const char *dir)
{
    DIR *d = opendir(dir);
    int removed = 0;
    if (!d)
        return 0;
    size_t dl = strlen(dir);
    struct dirent *e;
    while ((e = readdir(d)) != NULL) {
        if (!is_temporary(e->d_name))
            continue;
        size_t n = dl + strlen(e->d_name) + 2;
        char *p = malloc(n);
        struct stat sb;
        if (!p)
            break;
        snprintf(p, n, "%s/%s", dir, e->d_name);
        if (lstat(p, &sb) == 0 && S_ISREG(sb.st_mode) && unlink(p) == 0)
            removed++;
        free(p);
    }
    closedir(d);
    return removed;
}

int ko_outdir_remove_orphans(const char *dir, const char *sub)
{
    int n = remove_in(dir);
    if (sub) {
        size_t len = strlen(dir) + strlen(sub) + 2;
        char *p = malloc(len);
        if (p) {
            snprintf(p, len, "%s/%s", dir, sub);
            n += remove_in(p);
            free(p);
        }
    }
    return n;
}

const char *ko_file_kind(unsigned mode)
{
    if (S_ISLNK(mode))
        return "a symbolic link";
    if (S_ISDIR(mode))
        return "a directory";
    if (S_ISFIFO(mode))
        return "a FIFO";
    if (S_ISCHR(mode) || S_ISBLK(mode))
        return "a device";
    if (S_ISSOCK(mode))
        return "a socket";
    return "not a regular file";
}

int ko_file_starts_with(const char *path, const char *head)
{
    struct stat sb;
    char got[64];
    size_t n = strlen(head);
    if (n > sizeof got || lstat(path, &sb) != 0 || !S_ISREG(sb.st_mode))
        return 0;
    FILE *f = fopen(path, "r");
    int ok = f && fread(got, 1, n, f) == n && !memcmp(got, head, n);
    if (f)
        fclose(f);
    return ok;
}

int ko_same_file(const char *a, const char *b)
{
    struct stat sa, sb;
    return a && b && stat(a, &sa) == 0 && stat(b, &sb) == 0 &&
           sa.st_dev == sb.st_dev && sa.st_ino == sb.st_ino;
}
