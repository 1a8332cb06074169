/*
 * store_text.h - test helpers: read a search's evaluation store
 * (evaluations.bin) as text, and edit it block by block with sound
 * checksums (to test what --resume makes of contents that pass them).
 */
#ifndef KO_TEST_STORE_TEXT_H
#define KO_TEST_STORE_TEXT_H

#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include "kneeopt/status.h"
#include "search/store.h"

/* The store of dir as lines, as the text log had them: the fingerprint
 * and the CSV column line, "row INDEX" for each design, and the rounds'
 * marker lines.  NULL if there is no store (malloc'd). */
static inline char *store_text(const char *dir)
{
    char p[512], err[512];
    snprintf(p, sizeof p, "%s/" KO_STORE_FILE, dir);
    ko_store_reader *rd;
    if (ko_store_reader_open(p, &rd, err, sizeof err) != KO_OK)
        return NULL;
    char *out = NULL;
    size_t len = 0;
    FILE *m = open_memstream(&out, &len);
    ko_store_block b;
    int torn;
    while (ko_store_read(rd, &b, &torn, err, sizeof err) == 1) {
        if (b.type == KO_STORE_FINGERPRINT || b.type == KO_STORE_MARKER)
            fwrite(b.payload, 1, b.len, m);
        for (uint32_t k = 0; b.type == KO_STORE_ROWS && k < b.rows; k++)
            fprintf(m, "row %llu\n", (unsigned long long)(b.first + k));
    }
    ko_store_reader_close(rd);
    fclose(m);
    return out;
}

/* Lines of store_text(dir) (0 without a store). */
static inline int store_lines(const char *dir)
{
    char *t = store_text(dir);
    int n = 0;
    for (const char *s = t; s && *s; s++)
        n += *s == '\n';
    free(t);
    return n;
}

/* The byte where block `number` of dir's store ends, or -1. */
static inline long long store_block_end(const char *dir, unsigned number)
{
    char p[512], err[512];
    snprintf(p, sizeof p, "%s/" KO_STORE_FILE, dir);
    ko_store_reader *rd;
    long long end = -1;
    if (ko_store_reader_open(p, &rd, err, sizeof err) != KO_OK)
        return -1;
    ko_store_block b;
    int torn;
    while (ko_store_read(rd, &b, &torn, err, sizeof err) == 1)
        if (b.number == number) {
            end = b.end;
            break;
        }
    ko_store_reader_close(rd);
    return end;
}

/* Rewrites dir's store through edit, which sees each block (its payload
 * copied into buf, *len bytes, room for 1 MB) and may change it; returns
 * 0 to keep it, 1 to drop it.  Returns 0 on success. */
typedef int (*store_edit_fn)(ko_store_block *b, unsigned char *buf, size_t *len,
                             void *ctx);
static inline int store_edit(const char *dir, store_edit_fn edit, void *ctx)
{
    char p[512], q[520], err[512];
    snprintf(p, sizeof p, "%s/" KO_STORE_FILE, dir);
    snprintf(q, sizeof q, "%s.new", p);
    ko_store_reader *rd;
    ko_store *w;
    ko_store_layout L = {0};
    ko_store_dict dict = {0};
    if (ko_store_reader_open(p, &rd, err, sizeof err) != KO_OK)
        return -1;
    if (ko_store_open(q, 0, &L, &dict, &w, err, sizeof err) != KO_OK) {
        ko_store_reader_close(rd);
        return -1;
    }
    unsigned char *buf = malloc(1 << 20);
    ko_store_block b;
    int torn, st = 0;
    while (buf && ko_store_read(rd, &b, &torn, err, sizeof err) == 1) {
        size_t len = b.len;
        if (len > (1u << 20)) {
            st = -1;
            break;
        }
        memcpy(buf, b.payload, len);
        if (edit(&b, buf, &len, ctx))
            continue;
        if (ko_store_put(w, b.type, b.first, b.rows, b.csv_len, buf, len) !=
            KO_OK)
            st = -1;
    }
    free(buf);
    ko_store_reader_close(rd);
    if (ko_store_close(w) != KO_OK || st != 0)
        return -1;
    return rename(q, p);
}

#endif
