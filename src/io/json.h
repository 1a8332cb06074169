/* json.h - private: the little JSON the tool writes (run.json, --json). */
#ifndef KO_IO_JSON_H
#define KO_IO_JSON_H

#include <stdio.h>

/* A JSON string, escaped; NULL writes "".  Whatever the bytes of s, the
 * result is valid JSON and valid UTF-8: well-formed UTF-8 is copied, '"'
 * and '\\' and control characters are escaped, and each byte that is not
 * part of a well-formed UTF-8 sequence is written as \ufffd (the
 * replacement character), since JSON cannot carry raw bytes. */
void ko_json_str(FILE *f, const char *s);
/* A number in the shortest form that reads back exactly; NaN and
 * infinities (not JSON) as null. */
void ko_json_num(FILE *f, double v);

#endif
