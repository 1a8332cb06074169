/*
 * store.c - the evaluation store: compact checksummed blocks (store.h).
 *
 * Why binary: the text log took about 230 bytes a design and had to be
 * parsed back with strtod, so an edited number read as 0 and a damaged
 * line ended the resume silently.  Here every value is kept bit for bit
 * in the fewest bytes that hold it exactly, and every block proves itself
 * with a checksum before a byte of it is believed.
 */
#include "search/store.h"
#include "kneeopt/status.h"

#include <errno.h>
#include <math.h>
#include <stdlib.h>
#include <string.h>
#include <sys/stat.h>
#include <unistd.h>
#include <zlib.h>

static const unsigned char MAGIC[4] = {'K', 'O', 'S', '1'};

/* ------------------------------------------------------------ checksum */

/* A multiply-rotate hash over 8-byte words (the mixing steps of xxHash64,
 * one lane): about 8 GB/s, so a resume of 10 GB spends little on it; any
 * change of a byte changes it with probability 1 - 2^-64. */
#define P1 0x9E3779B185EBCA87ULL
#define P2 0xC2B2AE3D27D4EB4FULL
#define P3 0x165667B19E3779F9ULL

static uint64_t rotl(uint64_t x, int r)
{
    return (x << r) | (x >> (64 - r));
}

static uint64_t get64(const unsigned char *p)
{
    uint64_t x = 0;
    for (int i = 7; i >= 0; i--)
        x = (x << 8) | p[i];
    return x;
}

static uint32_t get32(const unsigned char *p)
{
    return (uint32_t)p[0] | (uint32_t)p[1] << 8 | (uint32_t)p[2] << 16 |
           (uint32_t)p[3] << 24;
}

static void put64(unsigned char *p, uint64_t x)
{
    for (int i = 0; i < 8; i++, x >>= 8)
        p[i] = (unsigned char)x;
}

static void put32(unsigned char *p, uint32_t x)
{
    for (int i = 0; i < 4; i++, x >>= 8)
        p[i] = (unsigned char)x;
}

uint64_t ko_store_checksum(const void *data, size_t len)
{
    const unsigned char *p = data;
    uint64_t h = P3 ^ (uint64_t)len * P1;
    size_t i = 0;
    for (; i + 8 <= len; i += 8)
        h = rotl(h ^ rotl(get64(p + i) * P2, 31) * P1, 27) * P1 + P3;
    uint64_t tail = 0;
    for (size_t k = len; k > i; k--)
        tail = (tail << 8) | p[k - 1];
    h = rotl(h ^ rotl(tail * P2, 31) * P1, 27) * P1 + P3;
    h ^= h >> 33; /* the xxHash64 avalanche */
    h *= P2;
    h ^= h >> 29;
    h *= P3;
    return h ^ (h >> 32);
}

/* ------------------------------------------------------------ dictionary */

static uint64_t text_hash(const char *s, size_t len)
{
    return ko_store_checksum(s, len);
}

void ko_store_dict_free(ko_store_dict *d)
{
    if (!d)
        return;
    for (size_t i = 0; i < d->n; i++)
        free(d->text[i]);
    free(d->text);
    free(d->slot);
    memset(d, 0, sizeof *d);
}

static void dict_insert_slot(ko_store_dict *d, uint32_t id)
{
    const char *t = d->text[id - 1];
    size_t m = d->nslot - 1, k = (size_t)text_hash(t, strlen(t)) & m;
    while (d->slot[k])
        k = (k + 1) & m;
    d->slot[k] = id;
}

static int dict_rehash(ko_store_dict *d, size_t nslot)
{
    uint32_t *s = calloc(nslot, sizeof *s);
    if (!s)
        return KO_ERR_NOMEM;
    free(d->slot);
    d->slot = s;
    d->nslot = nslot;
    for (size_t i = 0; i < d->n; i++)
        dict_insert_slot(d, (uint32_t)(i + 1));
    return KO_OK;
}

int ko_store_dict_add(ko_store_dict *d, const char *text, size_t len)
{
    if (d->n >= UINT32_MAX - 1)
        return KO_ERR_NOMEM;
    if (d->n == d->cap) {
        size_t cap = d->cap ? 2 * d->cap : 64;
        char **t = realloc(d->text, cap * sizeof *t);
        if (!t)
            return KO_ERR_NOMEM;
        d->text = t;
        d->cap = cap;
    }
    if (2 * (d->n + 1) > d->nslot &&
        dict_rehash(d, d->nslot ? 2 * d->nslot : 128) != KO_OK)
        return KO_ERR_NOMEM;
    char *c = malloc(len + 1);
    if (!c)
        return KO_ERR_NOMEM;
    memcpy(c, text, len);
    c[len] = '\0';
    d->text[d->n++] = c;
    dict_insert_slot(d, (uint32_t)d->n);
    return KO_OK;
}

void ko_store_dict_truncate(ko_store_dict *d, size_t n)
{
    if (n >= d->n)
        return;
    for (size_t i = n; i < d->n; i++)
        free(d->text[i]);
    d->n = n;
    if (d->nslot && dict_rehash(d, d->nslot) != KO_OK) {
        /* no memory for the table: drop it (lookups miss, the next add
         * builds it again) rather than keep ids that are gone */
        free(d->slot);
        d->slot = NULL;
        d->nslot = 0;
    }
}

/* The id of text, 0 if not known. */
static uint32_t dict_find(const ko_store_dict *d, const char *text)
{
    if (!d->nslot)
        return 0;
    size_t m = d->nslot - 1, k = (size_t)text_hash(text, strlen(text)) & m;
    for (; d->slot && d->slot[k]; k = (k + 1) & m)
        if (!strcmp(d->text[d->slot[k] - 1], text))
            return d->slot[k];
    return 0;
}

/* ------------------------------------------------------------ writing */

struct ko_store {
    FILE *f;
    char *path;
    ko_store_layout L;
    ko_store_dict *dict;
    unsigned char *buf; /* one block being built */
    size_t cap;
    char err[512];
};

static int grow(ko_store *s, size_t need)
{
    if (need <= s->cap)
        return KO_OK;
    size_t cap = s->cap ? s->cap : 4096;
    while (cap < need)
        cap *= 2;
    unsigned char *b = realloc(s->buf, cap);
    if (!b)
        return KO_ERR_NOMEM;
    s->buf = b;
    s->cap = cap;
    return KO_OK;
}

int ko_store_open(const char *path, long long end, const ko_store_layout *L,
                  ko_store_dict *dict, ko_store **out, char *err, size_t errlen)
{
    *out = NULL;
    ko_store *s = calloc(1, sizeof *s);
    if (!s || !(s->path = strdup(path))) {
        free(s);
        return KO_ERR_NOMEM;
    }
    s->L = *L;
    s->dict = dict;
    s->f = fopen(path, end > 0 ? "r+b" : "wb");
    if (!s->f || (end > 0 && (ftruncate(fileno(s->f), (off_t)end) != 0 ||
                              fseek(s->f, 0, SEEK_END) != 0))) {
        snprintf(err, errlen, "cannot write %s: %s", path, strerror(errno));
        if (s->f)
            fclose(s->f);
        free(s->path);
        free(s);
        return KO_ERR_IO;
    }
    *out = s;
    return KO_OK;
}

const char *ko_store_error(const ko_store *s)
{
    return s->err;
}

static int write_failed(ko_store *s)
{
    snprintf(s->err, sizeof s->err, "writing %s failed: %s", s->path,
             strerror(errno));
    return KO_ERR_IO;
}

/* Frames s->buf[KO_STORE_HEADER_BYTES, + len) as a block and writes it. */
static int emit(ko_store *s, int type, uint64_t first, uint32_t rows,
                uint64_t csv_len, size_t len)
{
    unsigned char *h = s->buf;
    if (len > KO_STORE_MAX_PAYLOAD) {
        snprintf(s->err, sizeof s->err,
                 "%s: a block of %zu bytes (at most %u): too many designs "
                 "in one batch",
                 s->path, len, KO_STORE_MAX_PAYLOAD);
        return KO_ERR_ARG;
    }
    memcpy(h, MAGIC, 4);
    h[4] = (unsigned char)type;
    h[5] = h[6] = h[7] = 0;
    put32(h + 8, (uint32_t)len);
    put32(h + 12, rows);
    put64(h + 16, first);
    put64(h + 24, csv_len);
    put64(h + 32, ko_store_checksum(h, 32));
    put64(h + KO_STORE_HEADER_BYTES + len,
          ko_store_checksum(h + KO_STORE_HEADER_BYTES, len));
    size_t n = KO_STORE_HEADER_BYTES + len + 8;
    if (fwrite(h, 1, n, s->f) != n)
        return write_failed(s);
    return KO_OK;
}

int ko_store_put(ko_store *s, int type, uint64_t first, uint32_t rows,
                 uint64_t csv_len, const void *payload, size_t len)
{
    if (grow(s, KO_STORE_HEADER_BYTES + len + 8) != KO_OK)
        return KO_ERR_NOMEM;
    memcpy(s->buf + KO_STORE_HEADER_BYTES, payload, len);
    return emit(s, type, first, rows, csv_len, len);
}

static unsigned char *put_varint(unsigned char *p, uint64_t x)
{
    while (x >= 0x80) {
        *p++ = (unsigned char)(x | 0x80);
        x >>= 7;
    }
    *p++ = (unsigned char)x;
    return p;
}

static uint64_t bits_of(double x)
{
    uint64_t u;
    memcpy(&u, &x, sizeof u);
    return u;
}

/* The tag of a value (store.h) and, for tag 1, its whole number. */
static int value_tag(double x, int64_t *whole)
{
    static const double NaN = NAN;
    if (isnan(x))
        return bits_of(x) == bits_of(NaN) ? 0 : 3;
    if (x == 0.0 && signbit(x))
        return 3; /* -0: kept as it is */
    if (fabs(x) < 9007199254740992.0 && x == (double)(int64_t)x) {
        *whole = (int64_t)x;
        return 1;
    }
    if ((double)(float)x == x)
        return 2;
    return 3;
}

int ko_store_put_rows(ko_store *s, uint64_t first, size_t n,
                      const double *designs, const ko_design_eval *e,
                      uint64_t csv_len)
{
    const ko_store_layout *L = &s->L;
    int nval = (L->designs ? L->nvars : 0) + L->nobj + L->ncons;
    size_t most = 1 + 10 + 5 + (size_t)(nval + 3) / 4 + 8 * (size_t)nval;
    int st;
    if (n > UINT32_MAX)
        return KO_ERR_ARG;
    /* new texts first, in one block, so that a row only names ids
     * already on disk before it: NUL-separated and deflated (zlib), as
     * they repeat each other's words (a tenth of their size) */
    size_t dfirst = s->dict->n + 1, dlen = 0;
    char *texts = NULL;
    for (size_t i = 0; i < n; i++) {
        const char *t = e[i].detail;
        if (!t[0] || dict_find(s->dict, t))
            continue;
        size_t len = strnlen(t, sizeof e[i].detail - 1);
        char *nt = realloc(texts, dlen + len + 1);
        if (!nt || (st = ko_store_dict_add(s->dict, t, len)) != KO_OK) {
            free(nt ? nt : texts);
            return KO_ERR_NOMEM;
        }
        texts = nt;
        memcpy(texts + dlen, t, len);
        texts[dlen + len] = '\0';
        dlen += len + 1;
    }
    if (dlen) {
        uLongf zl = compressBound((uLong)dlen);
        if (grow(s, KO_STORE_HEADER_BYTES + 4 + zl + 8) != KO_OK) {
            free(texts);
            return KO_ERR_NOMEM;
        }
        unsigned char *out = s->buf + KO_STORE_HEADER_BYTES;
        put32(out, (uint32_t)dlen);
        int zs = compress2(out + 4, &zl, (const Bytef *)texts, (uLong)dlen, 6);
        free(texts);
        if (zs != Z_OK)
            return KO_ERR_NOMEM;
        if ((st = emit(s, KO_STORE_DETAIL, dfirst,
                       (uint32_t)(s->dict->n + 1 - dfirst), csv_len,
                       4 + (size_t)zl)) != KO_OK)
            return st;
    }
    if (grow(s, KO_STORE_HEADER_BYTES + n * most + 8) != KO_OK)
        return KO_ERR_NOMEM;
    unsigned char *p = s->buf + KO_STORE_HEADER_BYTES;
    double prev[KO_MAX_DVARS + KO_MAX_OBJ + KO_MAX_CONS];
    for (int j = 0; j < nval; j++)
        prev[j] = NAN; /* each block decodes on its own */
    for (size_t i = 0; i < n; i++) {
        const ko_design_eval *ei = &e[i];
        double val[KO_MAX_DVARS + KO_MAX_OBJ + KO_MAX_CONS];
        int k = 0;
        for (int j = 0; L->designs && j < L->nvars; j++)
            val[k++] = designs[i * (size_t)L->nvars + (size_t)j];
        for (int j = 0; j < L->nobj; j++)
            val[k++] = ei->obj[j];
        for (int j = 0; j < L->ncons; j++)
            val[k++] = ei->cons[j];
        *p++ = (unsigned char)((ei->feasible ? 1 : 0) | (ei->reason << 1));
        p = put_varint(p, ei->nconverged);
        p = put_varint(p, ei->detail[0] ? dict_find(s->dict, ei->detail) : 0);
        unsigned char *tags = p;
        int64_t whole[KO_MAX_DVARS + KO_MAX_OBJ + KO_MAX_CONS];
        int tag[KO_MAX_DVARS + KO_MAX_OBJ + KO_MAX_CONS];
        memset(tags, 0, (size_t)(nval + 3) / 4);
        p += (nval + 3) / 4;
        for (int j = 0; j < nval; j++) {
            int again = !isnan(prev[j]) && bits_of(val[j]) == bits_of(prev[j]);
            tag[j] = again ? 1 : value_tag(val[j], &whole[j]);
            if (again)
                whole[j] = INT64_MIN; /* "as before": varint 0 below */
            else if (!isnan(val[j]))
                prev[j] = val[j];
            tags[j / 4] |= (unsigned char)(tag[j] << (2 * (j % 4)));
        }
        for (int j = 0; j < nval; j++) {
            if (tag[j] == 1 && whole[j] == INT64_MIN) {
                *p++ = 0; /* the column's last value that was a number */
            } else if (tag[j] == 1) {
                /* zigzag (small negatives stay small), plus one: 0 says
                 * "as before" */
                uint64_t z = ((uint64_t)whole[j] << 1) ^
                             (uint64_t)(whole[j] < 0 ? -1 : 0);
                p = put_varint(p, z + 1);
            } else if (tag[j] == 2) {
                float f = (float)val[j];
                uint32_t u;
                memcpy(&u, &f, sizeof u);
                put32(p, u);
                p += 4;
            } else if (tag[j] == 3) {
                put64(p, bits_of(val[j]));
                p += 8;
            }
        }
    }
    return emit(s, KO_STORE_ROWS, first, (uint32_t)n, csv_len,
                (size_t)(p - (s->buf + KO_STORE_HEADER_BYTES)));
}

int ko_store_flush(ko_store *s, int sync)
{
    if (fflush(s->f) != 0 || (sync && fsync(fileno(s->f)) != 0))
        return write_failed(s);
    return KO_OK;
}

int ko_store_close(ko_store *s)
{
    if (!s)
        return KO_OK;
    int st = ko_store_flush(s, 1);
    if (fclose(s->f) != 0 && st == KO_OK)
        st = write_failed(s);
    free(s->buf);
    free(s->path);
    free(s);
    return st;
}

/* ------------------------------------------------------------ reading */

struct ko_store_reader {
    FILE *f;
    char *path;
    long long pos, size;
    uint64_t number;
    unsigned char *buf;
    size_t cap;
};

int ko_store_reader_open(const char *path, ko_store_reader **out, char *err,
                         size_t errlen)
{
    *out = NULL;
    FILE *f = fopen(path, "rb");
    struct stat sb;
    if (!f) {
        if (errno == ENOENT)
            return 1;
        snprintf(err, errlen, "cannot open %s: %s", path, strerror(errno));
        return KO_ERR_IO;
    }
    if (fstat(fileno(f), &sb) != 0 || !S_ISREG(sb.st_mode)) {
        snprintf(err, errlen, "%s: not a regular file", path);
        fclose(f);
        return KO_ERR_IO;
    }
    ko_store_reader *rd = calloc(1, sizeof *rd);
    if (!rd || !(rd->path = strdup(path))) {
        free(rd);
        fclose(f);
        return KO_ERR_NOMEM;
    }
    setvbuf(f, NULL, _IOFBF, 1 << 20);
    rd->f = f;
    rd->size = (long long)sb.st_size;
    *out = rd;
    return KO_OK;
}

void ko_store_reader_close(ko_store_reader *rd)
{
    if (!rd)
        return;
    fclose(rd->f);
    free(rd->buf);
    free(rd->path);
    free(rd);
}

/* 1 if every byte from the reader's position to the end is zero: a tail
 * the file system zero-filled after a power loss, not data. */
static int rest_is_zero(ko_store_reader *rd, long long from)
{
    if (fseeko(rd->f, (off_t)from, SEEK_SET) != 0)
        return 0;
    int c;
    while ((c = getc(rd->f)) == 0)
        ;
    return c == EOF;
}

static int damaged(ko_store_reader *rd, ko_store_block *b, const char *what,
                   char *err, size_t errlen)
{
    char held[96] = "";
    if (b->type == KO_STORE_ROWS && b->rows) /* its header is sound */
        snprintf(held, sizeof held, ", designs %llu-%llu",
                 (unsigned long long)b->first,
                 (unsigned long long)(b->first + b->rows - 1));
    snprintf(err, errlen,
             "%s: block %llu (at byte %lld of %lld%s) is damaged: %s", rd->path,
             (unsigned long long)b->number, b->offset, rd->size, held, what);
    return KO_ERR_INPUT;
}

int ko_store_read(ko_store_reader *rd, ko_store_block *b, int *torn, char *err,
                  size_t errlen)
{
    unsigned char h[KO_STORE_HEADER_BYTES];
    memset(b, 0, sizeof *b);
    *torn = 0;
    b->offset = rd->pos;
    b->number = rd->number;
    long long left = rd->size - rd->pos;
    if (left == 0)
        return 0;
    if (left < KO_STORE_HEADER_BYTES + 8) {
        *torn = 1; /* a block cut short: the end of what was written */
        return 0;
    }
    /* blocks are read in order: no seek (it would drop stdio's buffer) */
    if (fread(h, 1, sizeof h, rd->f) != sizeof h) {
        snprintf(err, errlen, "reading %s failed: %s", rd->path,
                 strerror(errno));
        return KO_ERR_IO;
    }
    if (memcmp(h, MAGIC, 4) != 0) {
        if (rest_is_zero(rd, b->offset)) {
            *torn = 1;
            return 0;
        }
        return damaged(rd, b, "it does not start with a block mark", err,
                       errlen);
    }
    if (get64(h + 32) != ko_store_checksum(h, 32))
        return damaged(rd, b, "its header's checksum does not match", err,
                       errlen);
    b->type = h[4];
    b->len = get32(h + 8);
    b->rows = get32(h + 12);
    b->first = get64(h + 16);
    b->csv_len = get64(h + 24);
    if (h[5] || h[6] || h[7] || b->len > KO_STORE_MAX_PAYLOAD ||
        !strchr("HDRM", b->type) || !b->type)
        return damaged(rd, b, "its header has an unknown type or size", err,
                       errlen);
    long long need = KO_STORE_HEADER_BYTES + (long long)b->len + 8;
    if (need > left) {
        *torn = 1;
        return 0;
    }
    if (b->len + 8 > rd->cap) {
        size_t cap = b->len + 8 + 4096;
        unsigned char *nb = realloc(rd->buf, cap);
        if (!nb)
            return KO_ERR_NOMEM;
        rd->buf = nb;
        rd->cap = cap;
    }
    if (fread(rd->buf, 1, b->len + 8, rd->f) != b->len + 8) {
        snprintf(err, errlen, "reading %s failed: %s", rd->path,
                 strerror(errno));
        return KO_ERR_IO;
    }
    if (get64(rd->buf + b->len) != ko_store_checksum(rd->buf, b->len))
        return damaged(rd, b, "its contents' checksum does not match", err,
                       errlen);
    b->payload = rd->buf;
    b->end = rd->pos + need;
    rd->pos = b->end;
    rd->number++;
    return 1;
}

int ko_store_texts(const ko_store_block *b, ko_store_dict *d)
{
    if (b->type != KO_STORE_DETAIL || b->len < 4 || !b->rows)
        return KO_ERR_INPUT;
    uLongf n = get32(b->payload);
    if (n == 0 || n > KO_STORE_MAX_PAYLOAD)
        return KO_ERR_INPUT;
    char *t = malloc(n);
    if (!t)
        return KO_ERR_NOMEM;
    uLongf got = n;
    int st = KO_OK;
    if (uncompress((Bytef *)t, &got, b->payload + 4, b->len - 4) != Z_OK ||
        got != n)
        st = KO_ERR_INPUT;
    const char *s = t, *e = t + n;
    uint32_t k = 0;
    for (; st == KO_OK && k < b->rows && s < e; k++) {
        const char *z = memchr(s, 0, (size_t)(e - s));
        if (!z || z == s)
            st = KO_ERR_INPUT;
        else if (ko_store_dict_add(d, s, (size_t)(z - s)) != KO_OK)
            st = KO_ERR_NOMEM;
        else
            s = z + 1;
    }
    if (st == KO_OK && (k != b->rows || s != e))
        st = KO_ERR_INPUT;
    free(t);
    return st;
}

static int get_varint(const ko_store_block *b, size_t *pos, uint64_t *x)
{
    uint64_t v = 0;
    for (int shift = 0; shift < 64 && *pos < b->len; shift += 7) {
        unsigned char c = b->payload[(*pos)++];
        v |= (uint64_t)(c & 0x7f) << shift;
        if (!(c & 0x80)) {
            *x = v;
            return 1;
        }
    }
    return 0;
}

void ko_store_cursor_init(ko_store_cursor *c)
{
    c->pos = 0;
    for (size_t j = 0; j < sizeof c->prev / sizeof c->prev[0]; j++)
        c->prev[j] = NAN;
}

int ko_store_row(const ko_store_block *b, ko_store_cursor *cur,
                 const ko_store_layout *L, const ko_store_dict *dict, double *v,
                 ko_design_eval *e, char *why, size_t whylen)
{
    size_t *pos = &cur->pos;
    int nval = (L->designs ? L->nvars : 0) + L->nobj + L->ncons;
    uint64_t nconv, id;
    /* (no memset of the whole evaluation: a resume decodes every row, and
     * its detail text alone is 256 bytes) */
    e->detail[0] = '\0';
    for (int j = L->nobj; j < KO_MAX_OBJ; j++)
        e->obj[j] = NAN;
    for (int j = L->ncons; j < KO_MAX_CONS; j++)
        e->cons[j] = NAN;
    if (*pos >= b->len) {
        snprintf(why, whylen, "fewer rows than the block says");
        return KO_ERR_INPUT;
    }
    unsigned flags = b->payload[(*pos)++];
    e->feasible = (int)(flags & 1);
    e->reason = (int)(flags >> 1);
    if (flags & 0x80 || e->reason >= KO_DREASON_COUNT) {
        snprintf(why, whylen, "reason %d is not one of the %d known", e->reason,
                 (int)KO_DREASON_COUNT);
        return KO_ERR_INPUT;
    }
    if (e->feasible != (e->reason == KO_DREASON_OK)) {
        snprintf(why, whylen, "feasible flag %d with reason %s", e->feasible,
                 ko_dreason_token(e->reason));
        return KO_ERR_INPUT;
    }
    if (!get_varint(b, pos, &nconv) || nconv > L->nframes ||
        !get_varint(b, pos, &id) || id > dict->n) {
        snprintf(why, whylen,
                 "frames converged or detail id out of range (at most %zu "
                 "frames, %zu texts)",
                 L->nframes, dict->n);
        return KO_ERR_INPUT;
    }
    e->nconverged = (size_t)nconv;
    if (id) { /* (a plain copy: snprintf here was a tenth of a resume) */
        const char *t = dict->text[id - 1];
        size_t tl = strnlen(t, sizeof e->detail - 1);
        memcpy(e->detail, t, tl);
        e->detail[tl] = '\0';
    }
    size_t ntag = (size_t)(nval + 3) / 4;
    if (*pos + ntag > b->len) {
        snprintf(why, whylen, "a row cut short");
        return KO_ERR_INPUT;
    }
    const unsigned char *tags = b->payload + *pos;
    *pos += ntag;
    double val[KO_MAX_DVARS + KO_MAX_OBJ + KO_MAX_CONS];
    for (int j = 0; j < nval; j++) {
        int t = (tags[j / 4] >> (2 * (j % 4))) & 3;
        uint64_t z;
        if (t == 0) {
            val[j] = NAN;
        } else if (t == 1) {
            if (!get_varint(b, pos, &z)) {
                snprintf(why, whylen, "a row cut short");
                return KO_ERR_INPUT;
            }
            if (z == 0) {
                if (isnan(cur->prev[j])) {
                    snprintf(why, whylen,
                             "value %d repeats a value never given", j + 1);
                    return KO_ERR_INPUT;
                }
                val[j] = cur->prev[j];
                continue;
            }
            z--;
            val[j] =
                (double)(int64_t)((z >> 1) ^ (uint64_t) - (int64_t)(z & 1));
        } else if (*pos + (t == 2 ? 4u : 8u) > b->len) {
            snprintf(why, whylen, "a row cut short");
            return KO_ERR_INPUT;
        } else if (t == 2) {
            uint32_t u = get32(b->payload + *pos);
            float f;
            memcpy(&f, &u, sizeof f);
            val[j] = (double)f;
            *pos += 4;
        } else {
            uint64_t u = get64(b->payload + *pos);
            memcpy(&val[j], &u, sizeof u);
            *pos += 8;
        }
        if (!isnan(val[j]))
            cur->prev[j] = val[j];
    }
    int k = 0;
    if (L->designs) {
        for (int j = 0; j < L->nvars; j++)
            if (!isfinite(val[j])) {
                snprintf(why, whylen, "design variable %d is not finite",
                         j + 1);
                return KO_ERR_INPUT;
            }
        memcpy(v, val, (size_t)L->nvars * sizeof *v);
        k = L->nvars;
    }
    memcpy(e->obj, val + k, (size_t)L->nobj * sizeof *val);
    memcpy(e->cons, val + k + L->nobj, (size_t)L->ncons * sizeof *val);
    for (int j = 0; e->feasible && j < L->nobj; j++)
        if (!isfinite(e->obj[j])) {
            snprintf(why, whylen,
                     "objective %d of a feasible design is not finite", j + 1);
            return KO_ERR_INPUT;
        }
    return KO_OK;
}
