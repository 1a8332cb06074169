/*
 * io/ydoc.c - YAML problem files as a tree of positioned nodes.
 *
 * The tree is built from libyaml's event parser (yaml_parser_parse) rather
 * than its document API (yaml_parser_load): the loader silently accepts
 * duplicate keys and resolves aliases into shared nodes, while the event
 * stream lets us refuse those, extra documents and non-scalar keys at the
 * event where they occur, with that event's mark, and build our own node
 * type in one pass.
 */
#include "io/ydoc.h"
#include "io/infile.h"
#include "kneeopt/problem.h"

#include <ctype.h>
#include <errno.h>
#include <math.h>
#include <stdarg.h>
#include <stdint.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <sys/stat.h>

#include <yaml.h>

#if defined(__GNUC__)
#define KO_PRINTF_(f, a) __attribute__((format(printf, f, a)))
#else
#define KO_PRINTF_(f, a)
#endif

/* File name of nodes made by ko_ydoc_set. */
static const char ko_set_file_[] = "--set";

struct ko_ydoc {
    ko_ynode *root;
    char **files; /* names the nodes point to; files[0] is the top file */
    size_t nfiles;
};

/* ------------------------------------------------------------ strings */

/* A truncating string builder: len counts what would have been written, so
 * a caller can restore a prefix even after truncation. */
typedef struct sbuf {
    char *buf; /* cap bytes, or NULL if cap is 0 */
    size_t cap;
    size_t len;
} sbuf;

static void sb_init(sbuf *sb, char *buf, size_t cap)
{
    sb->buf = cap ? buf : NULL;
    sb->cap = sb->buf ? cap : 0;
    sb->len = 0;
    if (sb->cap)
        sb->buf[0] = '\0';
}

static void sb_vprintf(sbuf *sb, const char *fmt, va_list ap)
{
    int n;

    if (sb->len < sb->cap)
        n = vsnprintf(sb->buf + sb->len, sb->cap - sb->len, fmt, ap);
    else
        n = vsnprintf(NULL, 0, fmt, ap);
    if (n > 0)
        sb->len += (size_t)n;
}

static void sb_printf(sbuf *sb, const char *fmt, ...) KO_PRINTF_(2, 3);
static void sb_printf(sbuf *sb, const char *fmt, ...)
{
    va_list ap;

    va_start(ap, fmt);
    sb_vprintf(sb, fmt, ap);
    va_end(ap);
}

static void sb_truncate(sbuf *sb, size_t len)
{
    sb->len = len;
    if (len < sb->cap)
        sb->buf[len] = '\0';
}

/* Writes a message to the caller's err buffer and returns status, so that
 * error paths read `st = set_err(...); goto fail;`. */
static int set_err(char *err, size_t errlen, int status, const char *fmt, ...)
    KO_PRINTF_(4, 5);
static int set_err(char *err, size_t errlen, int status, const char *fmt, ...)
{
    sbuf sb;
    va_list ap;

    sb_init(&sb, err, errlen);
    va_start(ap, fmt);
    sb_vprintf(&sb, fmt, ap);
    va_end(ap);
    return status;
}

static char *dup_n(const char *s, size_t n)
{
    char *d = malloc(n + 1);

    if (d) {
        memcpy(d, s, n);
        d[n] = '\0';
    }
    return d;
}

static char *dup_str(const char *s)
{
    return dup_n(s, strlen(s));
}

/* ------------------------------------------------------------ nodes */

/* ko_ynode is public and carries no capacity field, so arrays keep the
 * invariant "capacity >= the power of two at or above n": an append needs
 * to grow exactly when n is 0 or a power of two.  Removing entries keeps it.
 * Returns arr, a reallocated array, or NULL (arr untouched) on failure. */
static void *grow_array(void *arr, size_t n, size_t elsize)
{
    size_t cap;

    if (n != 0 && (n & (n - 1)) != 0)
        return arr;
    cap = n == 0 ? 1 : 2 * n;
    if (cap < n || cap > SIZE_MAX / elsize)
        return NULL;
    return realloc(arr, cap * elsize);
}

static ko_ynode *node_new(ko_ynode_kind kind, const char *file, int line,
                          int col)
{
    ko_ynode *node = calloc(1, sizeof *node);

    if (node) {
        node->kind = kind;
        node->file = file;
        node->line = line;
        node->col = col;
    }
    return node;
}

/* Entries may be NULL: a failed merge leaves moved-out slots empty. */
static void node_free(ko_ynode *node)
{
    size_t i;

    if (!node)
        return;
    for (i = 0; i < node->n; i++) {
        node_free(node->items[i]);
        if (node->keys)
            free(node->keys[i]);
    }
    free(node->items);
    free(node->keys);
    free(node->key_lines);
    free(node->value);
    free(node);
}

/* Takes key and child on success only. */
static int map_append(ko_ynode *map, char *key, int key_line, ko_ynode *child)
{
    void *p;

    p = grow_array(map->items, map->n, sizeof *map->items);
    if (!p)
        return KO_ERR_NOMEM;
    map->items = p;
    p = grow_array(map->keys, map->n, sizeof *map->keys);
    if (!p)
        return KO_ERR_NOMEM;
    map->keys = p;
    p = grow_array(map->key_lines, map->n, sizeof *map->key_lines);
    if (!p)
        return KO_ERR_NOMEM;
    map->key_lines = p;
    map->items[map->n] = child;
    map->keys[map->n] = key;
    map->key_lines[map->n] = key_line;
    map->n++;
    return KO_OK;
}

static int seq_append(ko_ynode *seq, ko_ynode *child)
{
    void *p = grow_array(seq->items, seq->n, sizeof *seq->items);

    if (!p)
        return KO_ERR_NOMEM;
    seq->items = p;
    seq->items[seq->n++] = child;
    return KO_OK;
}

/* key need not be NUL-terminated (it may point into a key path). */
static int map_find_n(const ko_ynode *map, const char *key, size_t len,
                      size_t *idx)
{
    size_t i;

    for (i = 0; i < map->n; i++) {
        const char *k = map->keys[i];
        if (k && strncmp(k, key, len) == 0 && k[len] == '\0') {
            *idx = i;
            return 1;
        }
    }
    return 0;
}

static int map_find(const ko_ynode *map, const char *key, size_t *idx)
{
    return map_find_n(map, key, strlen(key), idx);
}

/* An index of a mapping's keys for the duplicate check and for merging,
 * so that a mapping of n keys costs O(n) rather than O(n^2) key
 * comparisons (80,000 keys took 17 s).  Open addressing, slots hold
 * entry index + 1 (0 = empty); small mappings are scanned instead. */
#define KI_MIN_KEYS 16

typedef struct keyindex {
    size_t *slot; /* cap slots, or NULL while the mapping is small */
    size_t cap;   /* a power of two, >= 2 * keys indexed */
} keyindex;

/* FNV-1a, 64-bit. */
static uint64_t key_hash(const char *key, size_t len)
{
    uint64_t h = UINT64_C(14695981039346656037);
    for (size_t i = 0; i < len; i++) {
        h ^= (unsigned char)key[i];
        h *= UINT64_C(1099511628211);
    }
    return h;
}

static void ki_insert(keyindex *ki, const ko_ynode *map, size_t idx)
{
    const char *k = map->keys[idx];
    size_t m = ki->cap - 1, h = (size_t)key_hash(k, strlen(k)) & m;
    while (ki->slot[h])
        h = (h + 1) & m;
    ki->slot[h] = idx + 1;
}

/* Indexes entries 0..map->n-1 afresh (when the mapping has grown). */
static int ki_rebuild(keyindex *ki, const ko_ynode *map)
{
    size_t cap = 64;
    while (cap < 2 * map->n + 2) {
        if (cap > SIZE_MAX / 4 / sizeof *ki->slot)
            return KO_ERR_NOMEM;
        cap *= 2;
    }
    size_t *slot = calloc(cap, sizeof *slot);
    if (!slot)
        return KO_ERR_NOMEM;
    free(ki->slot);
    ki->slot = slot;
    ki->cap = cap;
    for (size_t i = 0; i < map->n; i++)
        if (map->keys[i])
            ki_insert(ki, map, i);
    return KO_OK;
}

/* After map_append: index the new last entry. */
static int ki_added(keyindex *ki, const ko_ynode *map)
{
    if (map->n < KI_MIN_KEYS)
        return KO_OK;
    if (!ki->slot || 2 * map->n + 2 > ki->cap)
        return ki_rebuild(ki, map);
    ki_insert(ki, map, map->n - 1);
    return KO_OK;
}

static int ki_find(const keyindex *ki, const ko_ynode *map, const char *key,
                   size_t *idx)
{
    if (!ki->slot)
        return map_find(map, key, idx);
    size_t len = strlen(key), m = ki->cap - 1;
    for (size_t h = (size_t)key_hash(key, len) & m; ki->slot[h];
         h = (h + 1) & m) {
        const char *k = map->keys[ki->slot[h] - 1];
        if (k && strcmp(k, key) == 0) {
            *idx = ki->slot[h] - 1;
            return 1;
        }
    }
    return 0;
}

static void map_remove(ko_ynode *map, size_t idx)
{
    size_t tail = map->n - idx - 1;

    node_free(map->items[idx]);
    free(map->keys[idx]);
    memmove(map->items + idx, map->items + idx + 1, tail * sizeof *map->items);
    memmove(map->keys + idx, map->keys + idx + 1, tail * sizeof *map->keys);
    memmove(map->key_lines + idx, map->key_lines + idx + 1,
            tail * sizeof *map->key_lines);
    map->n--;
}

static const char *kind_name(ko_ynode_kind kind)
{
    switch (kind) {
    case KO_YNODE_SCALAR:
        return "a scalar";
    case KO_YNODE_SEQ:
        return "a sequence";
    default:
        return "a mapping";
    }
}

/* ------------------------------------------------------------ key paths */

typedef struct ypath {
    const char *p; /* next unread character */
    int at_start;
} ypath;

typedef struct ystep {
    int is_index;
    const char *key; /* not NUL-terminated */
    size_t keylen;
    size_t index;
} ystep;

static void ypath_init(ypath *yp, const char *path)
{
    yp->p = path;
    yp->at_start = 1;
}

/* Grammar: path = [step] {step}; a key step is '.'-prefixed except at the
 * start, an index step is "[digits]".  Returns 1 with *st filled, 0 at the
 * end, -1 if malformed. */
static int ypath_next(ypath *yp, ystep *st)
{
    const char *p = yp->p;

    if (*p == '\0')
        return 0;
    if (!yp->at_start && *p != '[') {
        if (*p != '.')
            return -1;
        p++;
        if (*p == '[')
            return -1; /* "a.[0]": the dot promises a key */
    }
    yp->at_start = 0;
    if (*p == '[') {
        size_t v = 0;
        p++;
        if (!isdigit((unsigned char)*p))
            return -1;
        for (; isdigit((unsigned char)*p); p++) {
            size_t d = (size_t)(*p - '0');
            if (v > (SIZE_MAX - d) / 10)
                return -1;
            v = v * 10 + d;
        }
        if (*p != ']')
            return -1;
        st->is_index = 1;
        st->index = v;
        st->key = NULL;
        st->keylen = 0;
        yp->p = p + 1;
        return 1;
    }
    st->keylen = strcspn(p, ".[]");
    if (st->keylen == 0)
        return -1;
    st->is_index = 0;
    st->key = p;
    st->index = 0;
    yp->p = p + st->keylen;
    return 1;
}

/* Number of steps, or -1 if malformed. */
static long ypath_count(const char *path)
{
    ypath yp;
    ystep st;
    long n = 0;
    int r;

    ypath_init(&yp, path);
    while ((r = ypath_next(&yp, &st)) > 0)
        n++;
    return r < 0 ? -1 : n;
}

static ko_ynode *ystep_apply(const ko_ynode *node, const ystep *st)
{
    size_t idx;

    if (st->is_index) {
        if (node->kind != KO_YNODE_SEQ || st->index >= node->n)
            return NULL;
        return node->items[st->index];
    }
    if (node->kind != KO_YNODE_MAP ||
        !map_find_n(node, st->key, st->keylen, &idx))
        return NULL;
    return node->items[idx];
}

ko_ynode *ko_ynode_get(const ko_ynode *node, const char *path)
{
    ypath yp;
    ystep st;
    int r;

    if (!node || !path)
        return NULL;
    ypath_init(&yp, path);
    while ((r = ypath_next(&yp, &st)) > 0) {
        node = ystep_apply(node, &st);
        if (!node)
            return NULL;
    }
    /* The tree is the caller's to mark; const only promises get won't. */
    return r < 0 ? NULL : (ko_ynode *)node;
}

ko_ynode *ko_ynode_use(ko_ynode *node, const char *path)
{
    ypath yp;
    ystep st;

    if (!node || !path || ypath_count(path) < 0)
        return NULL;
    node->used = 1;
    ypath_init(&yp, path);
    while (ypath_next(&yp, &st) > 0) {
        node = ystep_apply(node, &st);
        if (!node)
            return NULL;
        node->used = 1;
    }
    return node;
}

/* ------------------------------------------------------------ parsing */

/* The chain of keys leading to the node being parsed, on the C stack, so
 * that messages can name the key path without any allocation. */
typedef struct pathlink {
    const struct pathlink *up;
    const char *key; /* NULL for a sequence item */
    size_t index;
} pathlink;

static void path_format(const pathlink *pl, sbuf *sb)
{
    if (!pl)
        return;
    path_format(pl->up, sb);
    if (!pl->key)
        sb_printf(sb, "[%zu]", pl->index);
    else if (sb->len)
        sb_printf(sb, ".%s", pl->key);
    else
        sb_printf(sb, "%s", pl->key);
}

typedef struct pctx {
    yaml_parser_t parser;
    const char *file;
    const char *text; /* the file's bytes, for locating reader errors */
    size_t len;
    char *err;
    size_t errlen;
} pctx;

static int perr(pctx *pc, int status, size_t line, size_t col, const char *fmt,
                ...) KO_PRINTF_(5, 6);
static int perr(pctx *pc, int status, size_t line, size_t col, const char *fmt,
                ...)
{
    sbuf sb;
    va_list ap;

    sb_init(&sb, pc->err, pc->errlen);
    sb_printf(&sb, "%s:%zu:%zu: ", pc->file, line, col);
    va_start(ap, fmt);
    sb_vprintf(&sb, fmt, ap);
    va_end(ap);
    return status;
}

/* Error at an event's mark (libyaml counts from 0). */
#define PERR_AT(pc, mark, ...)                                                 \
    perr((pc), KO_ERR_PARSE, (mark).line + 1, (mark).column + 1, __VA_ARGS__)

static int yaml_failure(pctx *pc)
{
    const yaml_parser_t *p = &pc->parser;
    const char *problem = p->problem ? p->problem : "syntax error";

    if (p->error == YAML_MEMORY_ERROR)
        return perr(pc, KO_ERR_NOMEM, p->mark.line + 1, p->mark.column + 1,
                    "out of memory while parsing");
    /* Reader (encoding) errors carry a byte offset, not a mark: count the
     * lines ourselves (the column is then in bytes). */
    if (p->error == YAML_READER_ERROR) {
        size_t i, line = 1, bol = 0, off = p->problem_offset;
        if (off > pc->len)
            off = pc->len;
        for (i = 0; i < off; i++)
            if (pc->text[i] == '\n') {
                line++;
                bol = i + 1;
            }
        return perr(pc, KO_ERR_PARSE, line, off - bol + 1, "%s (at byte %zu)",
                    problem, p->problem_offset);
    }
    if (p->context)
        return PERR_AT(pc, p->problem_mark, "%s (%s at line %zu)", problem,
                       p->context, p->context_mark.line + 1);
    return PERR_AT(pc, p->problem_mark, "%s", problem);
}

static int next_event(pctx *pc, yaml_event_t *ev)
{
    if (!yaml_parser_parse(&pc->parser, ev))
        return yaml_failure(pc);
    return KO_OK;
}

/* Anchors would only be useful with aliases, and a tag such as !!str would
 * change what a value means while ko_ynode_number ignores it. */
static int check_props(pctx *pc, const yaml_event_t *ev,
                       const yaml_char_t *anchor, const yaml_char_t *tag,
                       const pathlink *where)
{
    char pbuf[256];
    sbuf sb;

    sb_init(&sb, pbuf, sizeof pbuf);
    path_format(where, &sb);
    if (!sb.len)
        sb_printf(&sb, "(top level)");
    if (anchor)
        return PERR_AT(pc, ev->start_mark,
                       "anchor '&%s' at '%s': anchors and aliases are not "
                       "supported",
                       (const char *)anchor, pbuf);
    if (tag)
        return PERR_AT(pc, ev->start_mark,
                       "tag '%s' at '%s': tags are not supported",
                       (const char *)tag, pbuf);
    return KO_OK;
}

/* Copies an event's scalar text, refusing embedded NULs (from "\0"). */
static int scalar_text(pctx *pc, const yaml_event_t *ev, char **out)
{
    const char *v = (const char *)ev->data.scalar.value;
    size_t len = ev->data.scalar.length;

    if (memchr(v, '\0', len))
        return PERR_AT(pc, ev->start_mark, "text contains a NUL character");
    *out = dup_n(v, len);
    return *out ? KO_OK : KO_ERR_NOMEM;
}

static int parse_node(pctx *pc, const yaml_event_t *ev, const pathlink *where,
                      int depth, ko_ynode **out);

static int parse_scalar(pctx *pc, const yaml_event_t *ev, const pathlink *where,
                        ko_ynode **out)
{
    ko_ynode *node;
    int st;

    st =
        check_props(pc, ev, ev->data.scalar.anchor, ev->data.scalar.tag, where);
    if (st)
        return st;
    node = node_new(KO_YNODE_SCALAR, pc->file, (int)ev->start_mark.line + 1,
                    (int)ev->start_mark.column + 1);
    if (!node)
        return KO_ERR_NOMEM;
    st = scalar_text(pc, ev, &node->value);
    if (st) {
        node_free(node);
        return st;
    }
    node->quoted = ev->data.scalar.style != YAML_PLAIN_SCALAR_STYLE &&
                   ev->data.scalar.style != YAML_ANY_SCALAR_STYLE;
    *out = node;
    return KO_OK;
}

static int parse_seq(pctx *pc, const yaml_event_t *start, const pathlink *where,
                     int depth, ko_ynode **out)
{
    ko_ynode *seq, *child = NULL;
    yaml_event_t ev;
    int have_ev = 0, st;
    pathlink link;

    seq = node_new(KO_YNODE_SEQ, pc->file, (int)start->start_mark.line + 1,
                   (int)start->start_mark.column + 1);
    if (!seq)
        return KO_ERR_NOMEM;
    link.up = where;
    link.key = NULL;
    for (;;) {
        st = next_event(pc, &ev);
        if (st)
            goto fail;
        have_ev = 1;
        if (ev.type == YAML_SEQUENCE_END_EVENT)
            break;
        link.index = seq->n;
        st = parse_node(pc, &ev, &link, depth + 1, &child);
        yaml_event_delete(&ev);
        have_ev = 0;
        if (st)
            goto fail;
        st = seq_append(seq, child);
        if (st)
            goto fail;
        child = NULL;
    }
    yaml_event_delete(&ev);
    *out = seq;
    return KO_OK;

fail:
    if (have_ev)
        yaml_event_delete(&ev);
    node_free(child);
    node_free(seq);
    return st;
}

static int parse_map(pctx *pc, const yaml_event_t *start, const pathlink *where,
                     int depth, ko_ynode **out)
{
    ko_ynode *map, *child = NULL;
    yaml_event_t kev, vev;
    int have_k = 0, have_v = 0, key_line, st;
    char *key = NULL;
    char pbuf[256];
    sbuf sb;
    pathlink link;
    size_t idx;
    keyindex ki = {NULL, 0};

    map = node_new(KO_YNODE_MAP, pc->file, (int)start->start_mark.line + 1,
                   (int)start->start_mark.column + 1);
    if (!map)
        return KO_ERR_NOMEM;
    for (;;) {
        st = next_event(pc, &kev);
        if (st)
            goto fail;
        have_k = 1;
        if (kev.type == YAML_MAPPING_END_EVENT)
            break;
        if (kev.type != YAML_SCALAR_EVENT) {
            /* An alias key gets the alias message, from parse_node. */
            if (kev.type == YAML_ALIAS_EVENT) {
                st = parse_node(pc, &kev, where, depth + 1, &child);
                goto fail;
            }
            sb_init(&sb, pbuf, sizeof pbuf);
            path_format(where, &sb);
            st = PERR_AT(pc, kev.start_mark,
                         "%s used as a key in '%s': keys must be scalars",
                         kev.type == YAML_SEQUENCE_START_EVENT ? "a sequence"
                                                               : "a mapping",
                         sb.len ? pbuf : "(top level)");
            goto fail;
        }
        link.up = where;
        link.key = (const char *)kev.data.scalar.value;
        link.index = 0;
        st = check_props(pc, &kev, kev.data.scalar.anchor, kev.data.scalar.tag,
                         &link);
        if (st)
            goto fail;
        st = scalar_text(pc, &kev, &key);
        if (st)
            goto fail;
        if (ki_find(&ki, map, key, &idx)) {
            sb_init(&sb, pbuf, sizeof pbuf);
            path_format(&link, &sb);
            st = PERR_AT(pc, kev.start_mark,
                         "duplicate key '%s' (first defined at line %d)", pbuf,
                         map->key_lines[idx]);
            goto fail;
        }
        key_line = (int)kev.start_mark.line + 1;
        yaml_event_delete(&kev);
        have_k = 0;
        link.key = key; /* the event's copy is gone */

        st = next_event(pc, &vev);
        if (st)
            goto fail;
        have_v = 1;
        st = parse_node(pc, &vev, &link, depth + 1, &child);
        yaml_event_delete(&vev);
        have_v = 0;
        if (st)
            goto fail;
        st = map_append(map, key, key_line, child);
        if (st)
            goto fail;
        key = NULL;
        child = NULL;
        if ((st = ki_added(&ki, map)))
            goto fail;
    }
    yaml_event_delete(&kev);
    free(ki.slot);
    *out = map;
    return KO_OK;

fail:
    if (have_k)
        yaml_event_delete(&kev);
    if (have_v)
        yaml_event_delete(&vev);
    free(ki.slot);
    free(key);
    node_free(child);
    node_free(map);
    return st;
}

static int parse_node(pctx *pc, const yaml_event_t *ev, const pathlink *where,
                      int depth, ko_ynode **out)
{
    char pbuf[256];
    sbuf sb;
    int st;

    switch (ev->type) {
    case YAML_SCALAR_EVENT:
        return parse_scalar(pc, ev, where, out);
    case YAML_ALIAS_EVENT:
        sb_init(&sb, pbuf, sizeof pbuf);
        path_format(where, &sb);
        if (!sb.len)
            sb_printf(&sb, "(top level)");
        return PERR_AT(pc, ev->start_mark,
                       "alias '*%s' at '%s': anchors and aliases are not "
                       "supported",
                       (const char *)ev->data.alias.anchor, pbuf);
    case YAML_SEQUENCE_START_EVENT:
    case YAML_MAPPING_START_EVENT:
        if (depth >= KO_YDOC_MAX_NESTING)
            return PERR_AT(pc, ev->start_mark, "nested deeper than %d levels",
                           KO_YDOC_MAX_NESTING);
        if (ev->type == YAML_SEQUENCE_START_EVENT) {
            st = check_props(pc, ev, ev->data.sequence_start.anchor,
                             ev->data.sequence_start.tag, where);
            return st ? st : parse_seq(pc, ev, where, depth, out);
        }
        st = check_props(pc, ev, ev->data.mapping_start.anchor,
                         ev->data.mapping_start.tag, where);
        return st ? st : parse_map(pc, ev, where, depth, out);
    default:
        /* libyaml's grammar makes this unreachable. */
        return PERR_AT(pc, ev->start_mark, "unexpected YAML event %d",
                       (int)ev->type);
    }
}

/* Reads one stream holding one document whose root is a mapping. */
static int parse_stream(pctx *pc, ko_ynode **out)
{
    yaml_event_t ev;
    ko_ynode *root = NULL;
    int st, have_ev = 0;

    /* STREAM-START */
    st = next_event(pc, &ev);
    if (st)
        return st;
    yaml_event_delete(&ev);

    st = next_event(pc, &ev);
    if (st)
        return st;
    have_ev = 1;
    if (ev.type != YAML_DOCUMENT_START_EVENT) {
        st = perr(pc, KO_ERR_PARSE, 1, 1,
                  "the file is empty: expected a mapping of keys at the top "
                  "level");
        goto fail;
    }
    yaml_event_delete(&ev);
    have_ev = 0;

    st = next_event(pc, &ev);
    if (st)
        goto fail;
    have_ev = 1;
    st = parse_node(pc, &ev, NULL, 0, &root);
    if (st)
        goto fail;
    if (root->kind != KO_YNODE_MAP) {
        int empty = root->kind == KO_YNODE_SCALAR && !root->quoted &&
                    root->value[0] == '\0';
        st = PERR_AT(pc, ev.start_mark,
                     "%s: expected a mapping of keys at the top level",
                     empty                        ? "the document is empty"
                     : root->kind == KO_YNODE_SEQ ? "found a sequence"
                                                  : "found a scalar");
        goto fail;
    }
    yaml_event_delete(&ev);
    have_ev = 0;

    /* DOCUMENT-END, then STREAM-END unless another document follows. */
    st = next_event(pc, &ev);
    if (st)
        goto fail;
    yaml_event_delete(&ev);
    st = next_event(pc, &ev);
    if (st)
        goto fail;
    have_ev = 1;
    if (ev.type == YAML_DOCUMENT_START_EVENT) {
        st = PERR_AT(pc, ev.start_mark,
                     "more than one document: a problem file holds one "
                     "mapping");
        goto fail;
    }
    yaml_event_delete(&ev);
    *out = root;
    return KO_OK;

fail:
    if (have_ev)
        yaml_event_delete(&ev);
    node_free(root);
    return st;
}

/* ------------------------------------------------------------ loading */

typedef struct loader {
    ko_ydoc *doc;
    char *err;
    size_t errlen;
    /* The files being loaded, outermost first, identified by device and
     * inode so that "a.yaml" and "./a.yaml" are one file. */
    const char *chain[KO_YDOC_MAX_BASE_DEPTH + 1];
    dev_t dev[KO_YDOC_MAX_BASE_DEPTH + 1];
    ino_t ino[KO_YDOC_MAX_BASE_DEPTH + 1];
    int depth;
} loader;

static const char *pool_add(ko_ydoc *doc, const char *name)
{
    void *p;
    char *copy;

    p = grow_array(doc->files, doc->nfiles, sizeof *doc->files);
    if (!p)
        return NULL;
    doc->files = p;
    copy = dup_str(name);
    if (copy)
        doc->files[doc->nfiles++] = copy;
    return copy;
}

/* A base path is relative to the directory of the file that names it. */
static char *resolve_base(const char *from, const char *base)
{
    const char *slash = strrchr(from, '/');
    size_t dirlen = slash && base[0] != '/' ? (size_t)(slash - from) + 1 : 0;
    size_t blen = strlen(base);
    char *path = malloc(dirlen + blen + 1);

    if (path) {
        memcpy(path, from, dirlen);
        memcpy(path + dirlen, base, blen + 1);
    }
    return path;
}

/* Moves every entry of src into dst: mappings merge recursively, anything
 * else replaces.  On failure both trees stay freeable (moved slots are
 * NULL); on success src keeps only emptied shells and keys that were
 * matched, and the caller frees it. */
static int merge_map(ko_ynode *dst, ko_ynode *src)
{
    size_t i, j;
    int st = KO_OK;
    keyindex ki = {NULL, 0};

    if (dst->n >= KI_MIN_KEYS && (st = ki_rebuild(&ki, dst)))
        return st;
    for (i = 0; i < src->n; i++) {
        ko_ynode *s = src->items[i];
        if (ki_find(&ki, dst, src->keys[i], &j)) {
            ko_ynode *d = dst->items[j];
            dst->key_lines[j] = src->key_lines[i];
            if (d->kind == KO_YNODE_MAP && s->kind == KO_YNODE_MAP) {
                st = merge_map(d, s);
                if (st)
                    break;
            } else {
                dst->items[j] = s;
                src->items[i] = NULL;
                node_free(d);
            }
        } else {
            st = map_append(dst, src->keys[i], src->key_lines[i], s);
            if (st)
                break;
            src->keys[i] = NULL;
            src->items[i] = NULL;
            if ((st = ki_added(&ki, dst)))
                break;
        }
    }
    free(ki.slot);
    if (st)
        return st;
    /* The merged mapping is attributed to the file that was named last,
     * the one the user is editing. */
    dst->file = src->file;
    dst->line = src->line;
    dst->col = src->col;
    return KO_OK;
}

static int load_tree(loader *ld, const char *path, const ko_ynode *from,
                     ko_ynode **out);

/* Follows root's `base:` key, if any, and merges root over the base. */
static int apply_base(loader *ld, ko_ynode **rootp)
{
    ko_ynode *root = *rootp, *base = NULL, *bv;
    char *bpath;
    size_t idx;
    int st;

    if (!map_find(root, "base", &idx))
        return KO_OK;
    bv = root->items[idx];
    if (bv->kind != KO_YNODE_SCALAR || bv->value[0] == '\0')
        return set_err(ld->err, ld->errlen, KO_ERR_PARSE,
                       "%s:%d:%d: base: expected the path of a problem file "
                       "to inherit from, found %s",
                       bv->file, bv->line, bv->col,
                       bv->kind == KO_YNODE_SCALAR ? "nothing"
                                                   : kind_name(bv->kind));
    bpath = resolve_base(bv->file, bv->value);
    if (!bpath)
        return KO_ERR_NOMEM;
    st = load_tree(ld, bpath, bv, &base);
    free(bpath);
    if (st)
        return st;
    map_remove(root, idx);
    st = merge_map(base, root);
    if (st) {
        node_free(base);
        return st;
    }
    node_free(root);
    *rootp = base;
    return KO_OK;
}

/* A file that cannot be read: a base file is reported at the `base:` line
 * naming it (`from`), the top file by its name alone.  errnum 0: kneeopt
 * refused it, for the reason in `why`. */
static int file_err(loader *ld, const ko_ynode *from, const char *file,
                    int status, const char *verb, int errnum, const char *why)
{
    if (from && errnum)
        return set_err(ld->err, ld->errlen, status,
                       "%s:%d:%d: base '%s': cannot %s '%s': %s", from->file,
                       from->line, from->col, from->value, verb, file,
                       strerror(errnum));
    if (from)
        return set_err(ld->err, ld->errlen, status,
                       "%s:%d:%d: base '%s': '%s' %s", from->file, from->line,
                       from->col, from->value, file, why);
    if (errnum)
        return set_err(ld->err, ld->errlen, status, "%s: cannot %s: %s", file,
                       verb, strerror(errnum));
    return set_err(ld->err, ld->errlen, status, "%s: %s", file, why);
}

static int load_tree(loader *ld, const char *path, const ko_ynode *from,
                     ko_ynode **out)
{
    const char *file;
    char *text = NULL;
    size_t len = 0;
    int st, errnum = 0, pushed = 0, parser_ready = 0, i;
    const char *verb;
    char why[160];
    struct stat fst;
    pctx pc;
    ko_ynode *root = NULL;

    file = pool_add(ld->doc, path);
    if (!file)
        return KO_ERR_NOMEM;
    if (ld->depth > KO_YDOC_MAX_BASE_DEPTH) {
        sbuf sb;
        sb_init(&sb, ld->err, ld->errlen);
        sb_printf(&sb, "%s:%d:%d: base '%s': more than %d nested base files:",
                  from->file, from->line, from->col, from->value,
                  KO_YDOC_MAX_BASE_DEPTH);
        for (i = 0; i < ld->depth; i++)
            sb_printf(&sb, " %s ->", ld->chain[i]);
        sb_printf(&sb, " %s", file);
        return KO_ERR_PARSE;
    }

    st = ko_infile_read(file, KO_MAX_PROBLEM_FILE_BYTES, "a problem file",
                        &text, &len, &errnum, &verb, why, sizeof why);
    if (st == KO_ERR_IO)
        return file_err(ld, from, file, st, verb, errnum, why);
    if (st)
        return st;
    if (stat(file, &fst) != 0) {
        st = file_err(ld, from, file, KO_ERR_IO, "stat", errno, "");
        goto fail;
    }
    for (i = 0; i < ld->depth; i++) {
        if (ld->dev[i] == fst.st_dev && ld->ino[i] == fst.st_ino) {
            sbuf sb;
            int k;
            sb_init(&sb, ld->err, ld->errlen);
            sb_printf(&sb, "%s:%d:%d: base cycle:", from->file, from->line,
                      from->col);
            for (k = i; k < ld->depth; k++)
                sb_printf(&sb, " %s ->", ld->chain[k]);
            sb_printf(&sb, " %s", file);
            st = KO_ERR_PARSE;
            goto fail;
        }
    }
    ld->chain[ld->depth] = file;
    ld->dev[ld->depth] = fst.st_dev;
    ld->ino[ld->depth] = fst.st_ino;
    ld->depth++;
    pushed = 1;

    if (!yaml_parser_initialize(&pc.parser)) {
        st = KO_ERR_NOMEM;
        goto fail;
    }
    parser_ready = 1;
    pc.file = file;
    pc.text = text;
    pc.len = len;
    pc.err = ld->err;
    pc.errlen = ld->errlen;
    yaml_parser_set_input_string(&pc.parser, (const unsigned char *)text, len);
    st = parse_stream(&pc, &root);
    if (st)
        goto fail;
    yaml_parser_delete(&pc.parser);
    parser_ready = 0;
    free(text);
    text = NULL;

    st = apply_base(ld, &root);
    if (st)
        goto fail;
    ld->depth--;
    *out = root;
    return KO_OK;

fail:
    if (parser_ready)
        yaml_parser_delete(&pc.parser);
    if (pushed)
        ld->depth--;
    free(text);
    node_free(root);
    return st;
}

int ko_ydoc_load(const char *path, ko_ydoc **out, char *err, size_t errlen)
{
    ko_ydoc *doc;
    loader ld;
    int st;

    if (err && errlen)
        err[0] = '\0';
    else
        errlen = 0;
    if (!out)
        return set_err(err, errlen, KO_ERR_ARG, "ko_ydoc_load: out is NULL");
    *out = NULL;
    if (!path)
        return set_err(err, errlen, KO_ERR_ARG, "ko_ydoc_load: path is NULL");
    doc = calloc(1, sizeof *doc);
    if (!doc)
        return set_err(err, errlen, KO_ERR_NOMEM, "%s: out of memory", path);
    memset(&ld, 0, sizeof ld);
    ld.doc = doc;
    ld.err = err;
    ld.errlen = errlen;
    st = load_tree(&ld, path, NULL, &doc->root);
    if (st)
        goto fail;
    *out = doc;
    return KO_OK;

fail:
    if (st == KO_ERR_NOMEM && (!errlen || err[0] == '\0'))
        set_err(err, errlen, st, "%s: out of memory while loading", path);
    ko_ydoc_destroy(doc);
    return st;
}

void ko_ydoc_destroy(ko_ydoc *doc)
{
    size_t i;

    if (!doc)
        return;
    node_free(doc->root);
    for (i = 0; i < doc->nfiles; i++)
        free(doc->files[i]);
    free(doc->files);
    free(doc);
}

ko_ynode *ko_ydoc_root(const ko_ydoc *doc)
{
    return doc ? doc->root : NULL;
}

const char *ko_ydoc_path(const ko_ydoc *doc)
{
    return doc && doc->nfiles ? doc->files[0] : NULL;
}

/* ------------------------------------------------------------ overrides */

/* "FILE:LINE" of a node, for telling the user what --set ran into. */
static void node_where(const ko_ynode *node, char *buf, size_t cap)
{
    if (node->line > 0)
        snprintf(buf, cap, "%s:%d", node->file, node->line);
    else
        snprintf(buf, cap, "%s", node->file);
}

/* Builds the value for a missing key of a --set path: the scalar itself if
 * the key was the last step, else a chain of new mappings, one per
 * remaining step of yp, ending in the scalar.  The result is detached, so
 * a refusal or allocation failure leaves the tree untouched. */
static int set_build(const char *path, ypath *yp, const char *value,
                     ko_ynode **out, char *err, size_t errlen)
{
    ko_ynode *top = NULL, *cur, *child = NULL;
    char *key = NULL;
    ystep st;
    int rc;

    if (*yp->p == '\0') {
        top = node_new(KO_YNODE_SCALAR, ko_set_file_, 0, 0);
        if (!top || !(top->value = dup_str(value)))
            goto nomem;
        *out = top;
        return KO_OK;
    }
    top = node_new(KO_YNODE_MAP, ko_set_file_, 0, 0);
    if (!top)
        goto nomem;
    cur = top;
    for (;;) {
        const char *before = yp->p;
        if (ypath_next(yp, &st) <= 0)
            break;
        if (st.is_index) {
            rc = set_err(err, errlen, KO_ERR_INPUT,
                         "--set %s: '%.*s' does not exist, and --set cannot "
                         "create sequence items",
                         path, (int)(before - path), path);
            goto fail;
        }
        key = dup_n(st.key, st.keylen);
        if (!key)
            goto nomem;
        child = node_new(*yp->p ? KO_YNODE_MAP : KO_YNODE_SCALAR, ko_set_file_,
                         0, 0);
        if (!child)
            goto nomem;
        if (child->kind == KO_YNODE_SCALAR && !(child->value = dup_str(value)))
            goto nomem;
        if (map_append(cur, key, 0, child))
            goto nomem;
        cur = child;
        key = NULL;
        child = NULL;
    }
    *out = top;
    return KO_OK;

nomem:
    rc = set_err(err, errlen, KO_ERR_NOMEM, "--set %s: out of memory", path);
fail:
    free(key);
    node_free(child);
    node_free(top);
    return rc;
}

int ko_ydoc_set(ko_ydoc *doc, const char *path, const char *value, char *err,
                size_t errlen)
{
    ko_ynode *node, *sub = NULL;
    ypath yp;
    ystep st;
    char where[256], *copy;
    const char *prefix;
    int plen, r;
    long nsteps;
    size_t idx;

    if (!err)
        errlen = 0;
    else if (errlen)
        err[0] = '\0';
    if (!doc || !path || !value)
        return set_err(err, errlen, KO_ERR_ARG, "--set: NULL argument");
    nsteps = ypath_count(path);
    if (nsteps < 0)
        return set_err(err, errlen, KO_ERR_INPUT,
                       "--set %s: malformed key path (expected keys "
                       "separated by '.', with [i] for sequence items)",
                       path);
    if (nsteps == 0)
        return set_err(err, errlen, KO_ERR_INPUT, "--set: empty key path");
    if (nsteps > KO_YDOC_MAX_NESTING)
        return set_err(err, errlen, KO_ERR_INPUT,
                       "--set %s: more than %d steps in the key path", path,
                       KO_YDOC_MAX_NESTING);

    node = doc->root;
    ypath_init(&yp, path);
    for (;;) {
        /* The path consumed so far names `node` in messages. */
        prefix = path;
        plen = (int)(yp.p - path);
        r = ypath_next(&yp, &st);
        if (r == 0)
            break;
        if (plen == 0) {
            prefix = "(top level)";
            plen = (int)strlen(prefix);
        }
        node_where(node, where, sizeof where);
        if (st.is_index) {
            if (node->kind != KO_YNODE_SEQ)
                return set_err(err, errlen, KO_ERR_INPUT,
                               "--set %s: '%.*s' is %s (%s), not a sequence",
                               path, plen, prefix, kind_name(node->kind),
                               where);
            if (st.index >= node->n)
                return set_err(err, errlen, KO_ERR_INPUT,
                               "--set %s: index [%zu] is out of range: "
                               "'%.*s' (%s) has %zu items",
                               path, st.index, plen, prefix, where, node->n);
            node = node->items[st.index];
            continue;
        }
        if (node->kind != KO_YNODE_MAP)
            return set_err(err, errlen, KO_ERR_INPUT,
                           "--set %s: '%.*s' is %s (%s), it has no key "
                           "'%.*s'",
                           path, plen, prefix, kind_name(node->kind), where,
                           (int)st.keylen, st.key);
        if (!map_find_n(node, st.key, st.keylen, &idx)) {
            char *key = dup_n(st.key, st.keylen);
            if (!key)
                return set_err(err, errlen, KO_ERR_NOMEM,
                               "--set %s: out of memory", path);
            r = set_build(path, &yp, value, &sub, err, errlen);
            if (r == KO_OK && map_append(node, key, 0, sub) != KO_OK) {
                node_free(sub);
                r = set_err(err, errlen, KO_ERR_NOMEM,
                            "--set %s: out of memory", path);
            }
            if (r != KO_OK)
                free(key);
            return r;
        }
        node = node->items[idx];
    }
    if (node->kind != KO_YNODE_SCALAR) {
        node_where(node, where, sizeof where);
        return set_err(err, errlen, KO_ERR_INPUT,
                       "--set %s: found %s with %zu entries (%s); --set "
                       "replaces only single values",
                       path, kind_name(node->kind), node->n, where);
    }
    copy = dup_str(value);
    if (!copy)
        return set_err(err, errlen, KO_ERR_NOMEM, "--set %s: out of memory",
                       path);
    free(node->value);
    node->value = copy;
    node->file = ko_set_file_;
    node->line = 0;
    node->col = 0;
    node->quoted = 0;
    node->used = 0;
    return KO_OK;
}

/* ------------------------------------------------------------ numbers */

/* YAML 1.1 spells NaN and infinity ".nan", ".inf" (any case, signed inf);
 * strtod does not know them, but they are clearly meant as non-finite. */
static int yaml_nonfinite(const char *s)
{
    static const char *const words[] = {".inf", ".nan"};
    size_t w;

    if (*s == '+' || *s == '-')
        s++;
    for (w = 0; w < sizeof words / sizeof words[0]; w++) {
        size_t k;
        for (k = 0; k < 4; k++)
            if (tolower((unsigned char)s[k]) != words[w][k])
                break;
        if (k == 4) {
            for (s += 4; isspace((unsigned char)*s); s++)
                ;
            if (*s == '\0')
                return 1;
        }
    }
    return 0;
}

int ko_ynode_number(const ko_ynode *node, double *out)
{
    const char *s;
    char *end;
    double v;

    if (!node || !out)
        return KO_ERR_ARG;
    if (node->kind != KO_YNODE_SCALAR || node->quoted)
        return KO_ERR_INPUT;
    for (s = node->value; isspace((unsigned char)*s); s++)
        ;
    if (yaml_nonfinite(s))
        return KO_ERR_NONFINITE;
    v = strtod(s, &end);
    if (end == s)
        return KO_ERR_INPUT;
    while (isspace((unsigned char)*end))
        end++;
    if (*end != '\0')
        return KO_ERR_INPUT;
    /* NaN, infinity, and overflow (strtod's HUGE_VAL is infinity). */
    if (!isfinite(v))
        return KO_ERR_NONFINITE;
    *out = v;
    return KO_OK;
}

/* ------------------------------------------------------------ unused keys */

typedef struct walk {
    sbuf path;
    ko_ydoc_unused_fn fn;
    void *ctx;
    size_t count;
} walk;

/* Returns 1 if fn stopped the walk: the path is then left in place. */
static int walk_unused(walk *w, const ko_ynode *node)
{
    size_t i, save;

    for (i = 0; i < node->n; i++) {
        const ko_ynode *child = node->items[i];
        if (node->kind == KO_YNODE_SEQ && !child->used)
            continue;
        save = w->path.len;
        if (node->kind == KO_YNODE_SEQ)
            sb_printf(&w->path, "[%zu]", i);
        else
            sb_printf(&w->path, save ? ".%s" : "%s", node->keys[i]);
        if (node->kind == KO_YNODE_MAP && !child->used) {
            w->count++;
            if (w->fn && w->fn(w->path.cap ? w->path.buf : "", child,
                               node->key_lines[i], w->ctx))
                return 1;
        } else if (walk_unused(w, child)) {
            return 1;
        }
        sb_truncate(&w->path, save);
    }
    return 0;
}

size_t ko_ydoc_unused(const ko_ydoc *doc, char *pathbuf, size_t len,
                      ko_ydoc_unused_fn fn, void *ctx)
{
    walk w;

    sb_init(&w.path, pathbuf, len);
    w.fn = fn;
    w.ctx = ctx;
    w.count = 0;
    if (doc && doc->root)
        walk_unused(&w, doc->root);
    return w.count;
}

typedef struct first_hit {
    const ko_ynode *node;
    int key_line;
} first_hit;

static int take_first(const char *path, const ko_ynode *node, int key_line,
                      void *ctx)
{
    first_hit *hit = ctx;

    (void)path;
    hit->node = node;
    hit->key_line = key_line;
    return 1;
}

int ko_ydoc_first_unused(const ko_ydoc *doc, char *pathbuf, size_t len,
                         const ko_ynode **node, int *key_line)
{
    first_hit hit = {NULL, 0};

    if (!ko_ydoc_unused(doc, pathbuf, len, take_first, &hit)) {
        if (pathbuf && len)
            pathbuf[0] = '\0';
        return 0;
    }
    if (node)
        *node = hit.node;
    if (key_line)
        *key_line = hit.key_line;
    return 1;
}
