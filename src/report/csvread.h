/* report/csvread.h - private: a streaming reader of the CSV files that
 * kneeopt writes (RFC 4180 quoting), for the report. */
#ifndef KO_REPORT_CSVREAD_H
#define KO_REPORT_CSVREAD_H

#include <stddef.h>
#include <stdio.h>

typedef struct ko_csvr {
    FILE *fp;
    const char *path;
    int line;      /* line of the record last read, from 1 */
    size_t nf;     /* fields of that record */
    char **f;      /* its fields (NUL-terminated, valid until the next) */
    size_t capf;
    char *buf;     /* the record's bytes */
    size_t len, cap;
    size_t *off;   /* field offsets into buf */
} ko_csvr;

/* Opens a regular file (a FIFO, device or directory is refused).
 * Returns KO_OK, or KO_ERR_IO with "PATH: why" in err. */
int ko_csvr_open(ko_csvr *r, const char *path, char *err, size_t errlen);
/* Reads the next record: 1, 0 at the end, < 0 on a read error or when a
 * record exceeds 1 MiB (message in err). */
int ko_csvr_next(ko_csvr *r, char *err, size_t errlen);
void ko_csvr_close(ko_csvr *r);
/* Reads the first record as the header, copied into *h (*nh names; free
 * it with ko_csvr_header_free).  Returns KO_OK; KO_ERR_PARSE with "PATH:
 * empty file (no header)" or the read error in err; KO_ERR_NOMEM. */
int ko_csvr_header(ko_csvr *r, char ***h, size_t *nh, char *err,
                   size_t errlen);
void ko_csvr_header_free(char **h, size_t nh);
/* Index of column name in the header h (nh names), -1 if absent. */
int ko_csvr_col(char *const *h, size_t nh, const char *name);
/* A field as a number: "" is NaN; else it must be a whole number text
 * (strtod, "inf"/"nan" accepted).  Returns 0 or -1. */
int ko_csvr_num(const char *s, double *v);

#endif
