/*
 * fuzz_common.h - the workspace the fuzz targets read their inputs in.
 *
 * A problem file names other files by relative paths (`base:`, a contact
 * table), so each input is written to a file in a temporary directory that
 * also holds links to every file of problems/: a corpus file is read as if
 * it sat in problems/ ("base: hinged_thesis.yaml",
 * "table: data/tf_contact_default.csv").  tests/fuzz/cli_contract.sh lays
 * out the same directory for the real executable.
 *
 * Inputs above FUZZ_MAX_INPUT bytes are skipped: the loaders' handling of
 * large files, very long lines and device files is tested by ordinary
 * tests (tests/test_readers.c), which a fuzzer would not reach.
 */
#ifndef KO_FUZZ_COMMON_H
#define KO_FUZZ_COMMON_H

#include <dirent.h>
#include <ftw.h>
#include <sys/stat.h>
#include <stdint.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <unistd.h>

#define FUZZ_MAX_INPUT (64 * 1024)

static char fuzz_ws[256]; /* the workspace directory */

static int fuzz_rm_entry(const char *path, const struct stat *st, int flag,
                         struct FTW *ftw)
{
    (void)st;
    (void)flag;
    (void)ftw;
    return remove(path) == 0 ? 0 : -1;
}

/* Removes a directory tree (no shell: the targets run thousands of times
 * a second); a missing one is fine. */
static void fuzz_rm_tree(const char *dir)
{
    nftw(dir, fuzz_rm_entry, 16, FTW_DEPTH | FTW_PHYS);
}

static void fuzz_ws_remove(void)
{
    if (fuzz_ws[0])
        fuzz_rm_tree(fuzz_ws);
}

/* Creates the workspace with links to KO_SOURCE_DIR/problems/ (*.yaml and
 * data/); aborts on failure, since no input could be read without it. */
static void fuzz_ws_create(void)
{
    /* TMPDIR, else /dev/shm: a search syncs its outputs to disk, which
     * costs nothing on a tmpfs and tens of milliseconds on a real disk */
    const char *tmp = getenv("TMPDIR");
    if ((!tmp || !*tmp) && access("/dev/shm", W_OK) == 0)
        tmp = "/dev/shm";
    snprintf(fuzz_ws, sizeof fuzz_ws, "%s/kneeopt-fuzz-XXXXXX",
             tmp && *tmp ? tmp : "/tmp");
    if (!mkdtemp(fuzz_ws)) {
        perror("fuzz: mkdtemp");
        abort();
    }
    atexit(fuzz_ws_remove);
    DIR *d = opendir(KO_SOURCE_DIR "/problems");
    if (!d) {
        perror("fuzz: " KO_SOURCE_DIR "/problems");
        abort();
    }
    struct dirent *e;
    while ((e = readdir(d)) != NULL) {
        if (e->d_name[0] == '.')
            continue;
        char from[1024], to[1024];
        snprintf(from, sizeof from, "%s/problems/%s", KO_SOURCE_DIR, e->d_name);
        snprintf(to, sizeof to, "%s/%s", fuzz_ws, e->d_name);
        if (symlink(from, to) != 0) {
            perror("fuzz: symlink");
            abort();
        }
    }
    closedir(d);
}

/* Writes data to WORKSPACE/name; returns the path (static storage). */
static const char *fuzz_ws_write(const char *name, const uint8_t *data,
                                 size_t size)
{
    static char path[512];
    snprintf(path, sizeof path, "%s/%s", fuzz_ws, name);
    FILE *f = fopen(path, "wb");
    if (!f || fwrite(data, 1, size, f) != size || fclose(f) != 0) {
        perror(path);
        abort();
    }
    return path;
}

/* The contract of every reader: an input it refuses gets a message, and a
 * message that says where: it names one of the nnames strings (the file
 * read, the workspace, a --set value) or --set.  A violation is a
 * finding: abort, so that libFuzzer keeps the input. */
static void fuzz_check_error(int st, const char *err, const char *const *names,
                             size_t nnames)
{
    if (st >= 0) {
        fprintf(stderr, "fuzz: status %d is not an error\n", st);
        abort();
    }
    if (!err[0]) {
        fprintf(stderr, "fuzz: status %d without a message\n", st);
        abort();
    }
    if (strstr(err, "--set"))
        return;
    for (size_t i = 0; i < nnames; i++)
        if (names[i][0] && strstr(err, names[i]))
            return;
    fprintf(stderr, "fuzz: the message names no file and no --set: %s\n", err);
    abort();
}

#endif
