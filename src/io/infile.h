/*
 * io/infile.h - reading an input file whole, with a size cap (private).
 *
 * Every file kneeopt reads as input (problem files, their base files, the
 * CSV tables they name) goes through ko_infile_read, which refuses what
 * would make a reader hang or eat memory: a device such as /dev/zero, a
 * FIFO (opening one blocks until a writer appears, so it is opened
 * non-blocking and refused before any read), a directory or socket, and a
 * regular file larger than the cap (checked on the size and again while
 * reading, in case the file grows).  The text is then in memory, so lines
 * have no length limit below the cap.
 *
 * ko_lines walks that text line by line: "\n" or "\r\n" ends a line, the
 * last line needs no end, and line numbers count from 1.
 */
#ifndef KO_IO_INFILE_H
#define KO_IO_INFILE_H

#include <stddef.h>

/*
 * Reads the regular file `path` whole into *text (malloc'd, NUL-terminated
 * after *len bytes; the caller frees it).
 *   max:  the most bytes accepted;
 *   what: what the file is, for messages ("a problem file", "a table").
 * Returns KO_OK, KO_ERR_NOMEM, or KO_ERR_IO in two forms:
 *   - the system refused (a missing file, no permission, a read error):
 *     *errnum is its errno and *verb "open" or "read";
 *   - kneeopt refused: *errnum is 0 and `why` (whylen bytes) says why in
 *     words that follow the file's name: "is a FIFO; a problem file must be a
 *     regular file", "has 20000000 bytes; a problem file
 *     may have at most 16777216 (16 MiB)".
 * On failure *text is NULL.
 */
int ko_infile_read(const char *path, size_t max, const char *what, char **text,
                   size_t *len, int *errnum, const char **verb, char *why,
                   size_t whylen);

/* A line walker over a text of len bytes; fill with ko_lines_init. */
typedef struct ko_lines {
    const char *p, *end;
    int lineno; /* of the line last returned, from 1 */
} ko_lines;

void ko_lines_init(ko_lines *l, const char *text, size_t len);

/* The next line: returns 1 with *line (not NUL-terminated) and *n its
 * length without "\n" or "\r\n", or 0 at the end. */
int ko_lines_next(ko_lines *l, const char **line, size_t *n);

#endif
