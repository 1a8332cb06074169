/* report/jsonscan.h - private: checks a JSON text and finds the values of
 * its top-level object's keys (for run.json). */
#ifndef KO_REPORT_JSONSCAN_H
#define KO_REPORT_JSONSCAN_H

#include <stddef.h>

/* Checks that text (len bytes) is one JSON value (RFC 8259; nesting at
 * most 64).  Returns 0, or -1 with *at the byte offset of the error. */
int ko_jscan_check(const char *text, size_t len, size_t *at);
/* In a checked text whose value is an object: the value of key, as the
 * byte range [*b, *e); returns 0, or -1 if the key is absent. */
int ko_jscan_get(const char *text, size_t len, const char *key, size_t *b,
                 size_t *e);
/* The string value [b, e) (with its quotes) decoded into out (outlen
 * bytes, \u escapes of the BMP as UTF-8); returns 0, -1 if not a string
 * or too long. */
int ko_jscan_string(const char *text, size_t b, size_t e, char *out,
                    size_t outlen);
/* In a checked text, the array value [b, e): its element k as the byte
 * range [*ib, *ie); returns 0, or -1 if not an array or k is past its
 * end. */
int ko_jscan_item(const char *text, size_t b, size_t e, size_t k, size_t *ib,
                  size_t *ie);

#endif
