/*
 * svg_read.h - test helper: an SVG file read back as XML (expat) into a
 * flat list of elements, so that tests can count what a picture holds.
 */
#ifndef KO_TEST_SVG_READ_H
#define KO_TEST_SVG_READ_H

#include <expat.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

typedef struct svg_el {
    char name[24];
    char cls[32];       /* class attribute */
    char series[200];   /* data-series attribute */
    char text[400];     /* character data directly inside (and tspans) */
    int parent;         /* index of the parent element, -1 for the root */
} svg_el;

typedef struct svg_doc {
    svg_el *el;
    int n, cap;
    int stack[64], depth;
    int ok; /* 1: well-formed XML */
} svg_doc;

static void svg_start(void *ud, const XML_Char *name, const XML_Char **atts)
{
    svg_doc *d = ud;
    if (d->n == d->cap) {
        d->cap = d->cap ? 2 * d->cap : 256;
        d->el = realloc(d->el, (size_t)d->cap * sizeof *d->el);
    }
    svg_el *e = &d->el[d->n];
    memset(e, 0, sizeof *e);
    snprintf(e->name, sizeof e->name, "%s", name);
    for (int i = 0; atts[i]; i += 2) {
        if (!strcmp(atts[i], "class"))
            snprintf(e->cls, sizeof e->cls, "%s", atts[i + 1]);
        else if (!strcmp(atts[i], "data-series"))
            snprintf(e->series, sizeof e->series, "%s", atts[i + 1]);
    }
    e->parent = d->depth ? d->stack[d->depth - 1] : -1;
    if (d->depth < 64)
        d->stack[d->depth] = d->n;
    d->depth++;
    d->n++;
}

static void svg_end(void *ud, const XML_Char *name)
{
    (void)name;
    ((svg_doc *)ud)->depth--;
}

static void svg_chars(void *ud, const XML_Char *s, int len)
{
    svg_doc *d = ud;
    if (!d->depth)
        return;
    /* a tspan's text also counts for its <text> */
    for (int k = d->depth - 1; k >= 0 && k >= d->depth - 2; k--) {
        svg_el *e = &d->el[d->stack[k]];
        if (k < d->depth - 1 && strcmp(e->name, "text"))
            break;
        size_t have = strlen(e->text);
        if (have + 1 < sizeof e->text)
            snprintf(e->text + have, sizeof e->text - have, "%.*s", len, s);
    }
}

/* Reads path; doc.ok is 0 when the file is missing or not well-formed. */
static svg_doc svg_read(const char *path)
{
    svg_doc d;
    memset(&d, 0, sizeof d);
    FILE *f = fopen(path, "rb");
    if (!f)
        return d;
    XML_Parser p = XML_ParserCreate("UTF-8");
    XML_SetUserData(p, &d);
    XML_SetElementHandler(p, svg_start, svg_end);
    XML_SetCharacterDataHandler(p, svg_chars);
    char buf[1 << 16];
    size_t got;
    d.ok = 1;
    while (d.ok && (got = fread(buf, 1, sizeof buf, f)) > 0)
        d.ok = XML_Parse(p, buf, (int)got, 0) == XML_STATUS_OK;
    if (d.ok)
        d.ok = XML_Parse(p, buf, 0, 1) == XML_STATUS_OK;
    XML_ParserFree(p);
    fclose(f);
    return d;
}

static void svg_free(svg_doc *d)
{
    free(d->el);
    d->el = NULL;
}

/* Elements named `name` (NULL: any) with class `cls` (NULL: any). */
static int svg_count(const svg_doc *d, const char *name, const char *cls)
{
    int n = 0;
    for (int i = 0; i < d->n; i++)
        n += (!name || !strcmp(d->el[i].name, name)) &&
             (!cls || !strcmp(d->el[i].cls, cls));
    return n;
}

/* Children of the markers group(s) of series `series`: one per point. */
static int svg_markers(const svg_doc *d, const char *series)
{
    int n = 0;
    for (int i = 0; i < d->n; i++) {
        int p = d->el[i].parent;
        n += p >= 0 && !strcmp(d->el[p].cls, "markers") &&
             !strcmp(d->el[p].series, series);
    }
    return n;
}

/* Lines (class "line") of series `series` (NULL: any). */
static int svg_lines(const svg_doc *d, const char *series)
{
    int n = 0;
    for (int i = 0; i < d->n; i++)
        n += !strcmp(d->el[i].cls, "line") &&
             (!series || !strcmp(d->el[i].series, series));
    return n;
}

/* The first <text> (of class cls, NULL: any) whose text contains s. */
static const svg_el *svg_text(const svg_doc *d, const char *cls,
                              const char *s)
{
    for (int i = 0; i < d->n; i++)
        if (!strcmp(d->el[i].name, "text") &&
            (!cls || !strcmp(d->el[i].cls, cls)) && strstr(d->el[i].text, s))
            return &d->el[i];
    return NULL;
}

/* <text> elements whose text is exactly s. */
static int svg_texts_equal(const svg_doc *d, const char *s)
{
    int n = 0;
    for (int i = 0; i < d->n; i++)
        n += !strcmp(d->el[i].name, "text") && !strcmp(d->el[i].text, s);
    return n;
}

#endif
