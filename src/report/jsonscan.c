/* jsonscan.c - a JSON checker and top-level key finder (see jsonscan.h). */
#include "report/jsonscan.h"

#include <stdlib.h>
#include <string.h>

typedef struct js {
    const char *s;
    size_t n, i;
    int depth;
} js;

static void ws(js *j)
{
    while (j->i < j->n && (j->s[j->i] == ' ' || j->s[j->i] == '\t' ||
                           j->s[j->i] == '\n' || j->s[j->i] == '\r'))
        j->i++;
}

static int hex(char c)
{
    return (c >= '0' && c <= '9') || (c >= 'a' && c <= 'f') ||
           (c >= 'A' && c <= 'F');
}

static int str(js *j)
{
    if (j->i >= j->n || j->s[j->i] != '"')
        return -1;
    j->i++;
    while (j->i < j->n) {
        unsigned char c = (unsigned char)j->s[j->i];
        if (c == '"') {
            j->i++;
            return 0;
        }
        if (c < 0x20)
            return -1;
        if (c == '\\') {
            if (++j->i >= j->n)
                return -1;
            c = (unsigned char)j->s[j->i];
            if (c == 'u') {
                for (int k = 1; k <= 4; k++)
                    if (j->i + k >= j->n || !hex(j->s[j->i + k]))
                        return -1;
                j->i += 4;
            } else if (!strchr("\"\\/bfnrt", c)) {
                return -1;
            }
        }
        j->i++;
    }
    return -1;
}

static int digits(js *j)
{
    size_t b = j->i;
    while (j->i < j->n && j->s[j->i] >= '0' && j->s[j->i] <= '9')
        j->i++;
    return j->i > b ? 0 : -1;
}

static int num(js *j)
{
    if (j->i < j->n && j->s[j->i] == '-')
        j->i++;
    if (j->i < j->n && j->s[j->i] == '0')
        j->i++;
    else if (digits(j))
        return -1;
    if (j->i < j->n && j->s[j->i] == '.') {
        j->i++;
        if (digits(j))
            return -1;
    }
    if (j->i < j->n && (j->s[j->i] == 'e' || j->s[j->i] == 'E')) {
        j->i++;
        if (j->i < j->n && (j->s[j->i] == '+' || j->s[j->i] == '-'))
            j->i++;
        if (digits(j))
            return -1;
    }
    return 0;
}

static int value(js *j);

static int word(js *j, const char *w)
{
    size_t l = strlen(w);
    if (j->n - j->i < l || memcmp(j->s + j->i, w, l))
        return -1;
    j->i += l;
    return 0;
}

static int value(js *j)
{
    ws(j);
    if (j->i >= j->n)
        return -1;
    char c = j->s[j->i];
    if (c == '{' || c == '[') {
        if (++j->depth > 64)
            return -1;
        char close = c == '{' ? '}' : ']';
        j->i++;
        ws(j);
        if (j->i < j->n && j->s[j->i] == close) {
            j->i++;
            j->depth--;
            return 0;
        }
        for (;;) {
            if (c == '{') {
                ws(j);
                if (str(j))
                    return -1;
                ws(j);
                if (j->i >= j->n || j->s[j->i] != ':')
                    return -1;
                j->i++;
            }
            if (value(j))
                return -1;
            ws(j);
            if (j->i < j->n && j->s[j->i] == ',') {
                j->i++;
                continue;
            }
            if (j->i < j->n && j->s[j->i] == close) {
                j->i++;
                j->depth--;
                return 0;
            }
            return -1;
        }
    }
    if (c == '"')
        return str(j);
    if (c == 't')
        return word(j, "true");
    if (c == 'f')
        return word(j, "false");
    if (c == 'n')
        return word(j, "null");
    return num(j);
}

int ko_jscan_check(const char *text, size_t len, size_t *at)
{
    js j = {text, len, 0, 0};
    if (value(&j) == 0) {
        ws(&j);
        if (j.i == len)
            return 0;
    }
    *at = j.i;
    return -1;
}

int ko_jscan_get(const char *text, size_t len, const char *key, size_t *b,
                 size_t *e)
{
    js j = {text, len, 0, 0};
    ws(&j);
    if (j.i >= len || text[j.i] != '{')
        return -1;
    j.i++;
    for (;;) {
        ws(&j);
        size_t kb = j.i;
        if (str(&j))
            return -1;
        size_t ke = j.i;
        ws(&j);
        j.i++; /* ':' */
        ws(&j);
        size_t vb = j.i;
        if (value(&j))
            return -1;
        if (ke - kb - 2 == strlen(key) && !memcmp(text + kb + 1, key, ke - kb - 2)) {
            *b = vb;
            *e = j.i;
            return 0;
        }
        ws(&j);
        if (j.i >= len || text[j.i] != ',')
            return -1;
        j.i++;
    }
}

int ko_jscan_item(const char *text, size_t b, size_t e, size_t k, size_t *ib,
                  size_t *ie)
{
    js j = {text, e, b, 0};
    ws(&j);
    if (j.i >= e || text[j.i] != '[')
        return -1;
    j.i++;
    for (size_t n = 0;; n++) {
        ws(&j);
        if (j.i >= e || text[j.i] == ']')
            return -1;
        size_t vb = j.i;
        if (value(&j))
            return -1;
        if (n == k) {
            *ib = vb;
            *ie = j.i;
            return 0;
        }
        ws(&j);
        if (j.i >= e || text[j.i] != ',')
            return -1;
        j.i++;
    }
}

int ko_jscan_string(const char *text, size_t b, size_t e, char *out,
                    size_t outlen)
{
    if (e - b < 2 || text[b] != '"' || text[e - 1] != '"' || outlen == 0)
        return -1;
    size_t o = 0;
    for (size_t i = b + 1; i + 1 < e; i++) {
        unsigned c = (unsigned char)text[i];
        char buf[4];
        size_t nb = 1;
        buf[0] = (char)c;
        if (c == '\\') {
            c = (unsigned char)text[++i];
            switch (c) {
            case 'b': buf[0] = '\b'; break;
            case 'f': buf[0] = '\f'; break;
            case 'n': buf[0] = '\n'; break;
            case 'r': buf[0] = '\r'; break;
            case 't': buf[0] = '\t'; break;
            case 'u': {
                char h[5] = {text[i + 1], text[i + 2], text[i + 3], text[i + 4], 0};
                unsigned u = (unsigned)strtoul(h, NULL, 16);
                i += 4;
                if (u < 0x80) {
                    buf[0] = (char)u;
                } else if (u < 0x800) {
                    buf[0] = (char)(0xc0 | (u >> 6));
                    buf[1] = (char)(0x80 | (u & 0x3f));
                    nb = 2;
                } else {
                    buf[0] = (char)(0xe0 | (u >> 12));
                    buf[1] = (char)(0x80 | ((u >> 6) & 0x3f));
                    buf[2] = (char)(0x80 | (u & 0x3f));
                    nb = 3;
                }
                break;
            }
            default: buf[0] = (char)c;
            }
        }
        if (o + nb >= outlen)
            return -1;
        memcpy(out + o, buf, nb);
        o += nb;
    }
    out[o] = '\0';
    return 0;
}
