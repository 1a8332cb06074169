/*
 * io/ydoc.h - YAML problem files as a tree that remembers where each value
 * came from (private to the library, never installed).
 *
 * Every later error message about a problem file has to name the file, the
 * line and the key path, so each node keeps the name of the file it was read
 * from and the 1-based line and column of its value.  The tree is built from
 * libyaml's event parser.  On top of plain YAML it supports:
 *
 *   - `base: other.yaml` at the top level: the named file (relative to the
 *     directory of the file naming it) is loaded first and this file is
 *     deep-merged over it;
 *   - key paths `hinge.x`, `femur.points[3][0]`, `study.vary[0].key`;
 *   - command-line overrides (`--set KEY=VALUE`);
 *   - a `used` mark per node, so the schema layer can report keys that no
 *     consumer read (usually typos).
 *
 * Threads: a loaded document is read-only apart from the `used` marks and
 * ko_ydoc_set, so share it between threads only after both are done.
 */
#ifndef KO_IO_YDOC_H
#define KO_IO_YDOC_H

#include <stddef.h>

#include "kneeopt/status.h"

#ifdef __cplusplus
extern "C" {
#endif

/* Most `base:` links followed from the file given to ko_ydoc_load (so a
 * chain holds at most KO_YDOC_MAX_BASE_DEPTH + 1 files). */
#define KO_YDOC_MAX_BASE_DEPTH 8

/* Deepest nesting of sequences and mappings accepted, and the most steps in
 * a --set path.  Problem files nest a handful of levels; the limit bounds
 * the stack used by the recursive reader against hostile input. */
#define KO_YDOC_MAX_NESTING 64

typedef enum ko_ynode_kind {
    KO_YNODE_SCALAR,
    KO_YNODE_SEQ,
    KO_YNODE_MAP
} ko_ynode_kind;

typedef struct ko_ynode ko_ynode;
struct ko_ynode {
    ko_ynode_kind kind;
    const char *file; /* path of the file it came from (owned by the doc),
                         or the static string "--set" for an override */
    int line, col;    /* 1-based position of the value (0 for --set) */
    char *value;      /* SCALAR: its text, NUL-terminated (owned) */
    int quoted;       /* SCALAR: 1 if written '...', "...", | or >: the
                         author asked for a string, so it is no number */
    size_t n;         /* SEQ/MAP: number of children */
    ko_ynode **items; /* SEQ items, or MAP values (n of them, owned) */
    char **keys;      /* MAP keys (n, owned), NULL for SEQ and SCALAR */
    int *key_lines;   /* MAP: 1-based line of each key, in the file of the
                         matching value (0 for keys made by --set) */
    int used;         /* set by consumers, see ko_ynode_use */
};

/* Opaque: owns the tree and the file-name strings the nodes point to. */
typedef struct ko_ydoc ko_ydoc;

/*
 * ko_ydoc_load - read the problem file `path` and, recursively, the files
 * it inherits from through `base:`.
 *
 * On success *out is a new document (free it with ko_ydoc_destroy) whose
 * root is a mapping without the `base` key.  Merging: mappings merge key by
 * key (recursively, keys of the base first, new keys appended in order);
 * any other value of the inheriting file replaces the base's value whole.
 * Every node keeps the file it came from; a merged mapping takes the file
 * and position of the inheriting file.
 *
 * On failure *out is NULL and, if errlen > 0, `err` holds a NUL-terminated
 * message "FILE:LINE:COL: what" (just "FILE: what" when the top file cannot
 * be read).  Rejected: a file that is not a regular file (a device, FIFO or
 * directory: refused before any read, so /dev/zero or a FIFO cannot hang
 * the reader) or is larger than KO_MAX_PROBLEM_FILE_BYTES, YAML syntax
 * errors (libyaml's message and mark),
 * duplicate keys, anchors and aliases, tags, keys that are not scalars,
 * more than one document, an empty file or a top level that is not a
 * mapping, nesting deeper than KO_YDOC_MAX_NESTING, a `base:` that is not a
 * file name, `base:` cycles (the chain is named) and chains longer than
 * KO_YDOC_MAX_BASE_DEPTH.  An error in a base file names that file.
 *
 * Returns KO_OK, KO_ERR_ARG (path or out NULL), KO_ERR_IO (a file cannot be
 * opened or read; the message gives strerror), KO_ERR_PARSE, KO_ERR_NOMEM.
 */
int ko_ydoc_load(const char *path, ko_ydoc **out, char *err, size_t errlen);

/* ko_ydoc_destroy - free the document, its tree and its file names.
 * Every node and file pointer taken from it dies with it.  NULL: no-op. */
void ko_ydoc_destroy(ko_ydoc *doc);

/* ko_ydoc_root - the root mapping (kind KO_YNODE_MAP), owned by the doc;
 * NULL only if doc is NULL.  Non-const so consumers can set `used`. */
ko_ynode *ko_ydoc_root(const ko_ydoc *doc);

/* ko_ydoc_path - the path given to ko_ydoc_load (owned by the doc, also
 * the `file` of the nodes read from that file); NULL if doc is NULL. */
const char *ko_ydoc_path(const ko_ydoc *doc);

/*
 * ko_ynode_get - the node at key path `path` below `node`.
 *
 * A path is map keys separated by '.', each optionally followed by 0-based
 * sequence indices "[i]"; it may also start with an index, to look inside a
 * sequence node.  The empty path names `node` itself.  Keys containing '.',
 * '[' or ']' cannot be addressed.  Marks nothing as used.
 *
 * Returns a node borrowed from the tree (the pointer is non-const, as with
 * strchr, so consumers can mark it), or NULL if node or path is NULL, the
 * path is malformed, or anything on it is missing or of the wrong kind.
 */
ko_ynode *ko_ynode_get(const ko_ynode *node, const char *path);

/*
 * ko_ynode_use - like ko_ynode_get, and sets `used = 1` on every node the
 * path passes through: `node` itself, each intermediate mapping or
 * sequence, and the result.  If the path is missing part way, the existing
 * prefix is still marked (the consumer did look inside it, so its other
 * keys must be checked); a malformed path marks nothing.
 *
 * Returns the node found (borrowed) or NULL.
 */
ko_ynode *ko_ynode_use(ko_ynode *node, const char *path);

/*
 * ko_ydoc_set - command-line override: make the value at `path` the
 * unquoted scalar `value` (copied), with file "--set" and line 0.
 *
 * An existing scalar is replaced (its `used` mark is cleared).  If a map key
 * on the path is missing, it and every map below it on the path are created
 * (so a key that the file leaves out but the schema allows can still be
 * set).  Refused, with "--set PATH: ..." in `err` saying what was found
 * there: a malformed or empty path, a path with more than
 * KO_YDOC_MAX_NESTING steps, a key below a scalar or sequence, an index
 * into a scalar or mapping, an index out of range or below a missing key,
 * and a path naming an existing sequence or mapping.  On failure the tree
 * is unchanged.
 *
 * Returns KO_OK, KO_ERR_ARG (a NULL argument), KO_ERR_INPUT (refused),
 * KO_ERR_NOMEM.
 */
int ko_ydoc_set(ko_ydoc *doc, const char *path, const char *value, char *err,
                size_t errlen);

/*
 * ko_ynode_number - the value of a scalar as a finite double.
 *
 * The whole text must be one strtod number, with optional spaces around it
 * (strtod follows LC_NUMERIC; the library never changes the locale, so it
 * is "C" unless the program sets it).  *out is written only on success.
 *
 * Returns KO_OK; KO_ERR_ARG (node or out NULL); KO_ERR_INPUT if the node is
 * not a scalar, is quoted, or is not a number (empty, trailing text);
 * KO_ERR_NONFINITE for NaN or infinity in C or YAML spelling ("nan", "inf",
 * ".nan", "-.Inf", ...) and for overflow ("1e999").  Underflow is accepted
 * (the result is 0 or subnormal).
 */
int ko_ynode_number(const ko_ynode *node, double *out);

/*
 * Callback of ko_ydoc_unused: `path` is the full key path of a map key whose
 * value `node` has used == 0 (NUL-terminated, possibly truncated to the
 * caller's buffer), `key_line` the line of the key in node->file.  Return
 * nonzero to stop the walk.
 */
typedef int (*ko_ydoc_unused_fn)(const char *path, const ko_ynode *node,
                                 int key_line, void *ctx);

/*
 * ko_ydoc_unused - find the keys nobody consumed, in document order.
 *
 * Visits every map key whose value has used == 0 and that is not inside an
 * unused node: the walk starts at the root (whatever its own mark), enters
 * mappings and sequences that are marked used, and reports but does not
 * enter unused values.  Unused sequence items are skipped, not reported:
 * checking sequence lengths is the schema's job.
 *
 * pathbuf (len bytes, may be NULL if len is 0) is the caller's workspace for
 * the paths handed to `fn`; a path longer than len - 1 is truncated.  fn may
 * be NULL to just count.  Returns the number of keys reported (including the
 * one at which fn stopped the walk).
 */
size_t ko_ydoc_unused(const ko_ydoc *doc, char *pathbuf, size_t len,
                      ko_ydoc_unused_fn fn, void *ctx);

/*
 * ko_ydoc_first_unused - the first key ko_ydoc_unused would report.
 *
 * Returns 1 and writes its path to pathbuf (truncated to len - 1 bytes),
 * its value to *node and the key's line to *key_line (node and key_line may
 * be NULL); returns 0, writing nothing but an empty path, if every key was
 * consumed or doc is NULL.
 */
int ko_ydoc_first_unused(const ko_ydoc *doc, char *pathbuf, size_t len,
                         const ko_ynode **node, int *key_line);

#ifdef __cplusplus
}
#endif
#endif /* KO_IO_YDOC_H */
