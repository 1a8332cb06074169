/*
 * store.h - private: the evaluation store (evaluations.bin), the record
 * of a search that --resume continues from.
 *
 * A sequence of checksummed blocks, appended in design order:
 *
 *   header (40 bytes)  "KOS1", type, 3 zero bytes, payload length (u32),
 *                      rows (u32), first (u64), csv_len (u64),
 *                      checksum of the 32 bytes before it (u64)
 *   payload            length bytes
 *   checksum (u64)     of the payload
 *
 * all little-endian.  Types: 'H' the run's fingerprint line (the first
 * block); 'D' new detail texts of the dictionary, each
 * ended by a NUL (first = the id of the first, from 1; rows = how many); 'R'
 * rows of designs first .. first + rows - 1; 'M' an optimizer's round markers
 * (text lines), after the round's rows. csv_len is the length evaluations.csv
 * has once it holds every row before this block's end (KO_STORE_NO_CSV when the
 * run keeps none).
 *
 * A row: a flags byte (bit 0 feasible, bits 1-6 the ko_dreason, bit 7
 * zero), frames converged and the detail's dictionary id (0 = none) as
 * LEB128 varints, then 2-bit tags for the values (4 a byte) and the
 * values: the design vector (only when the proposer cannot make a design
 * again from its index), the objectives and the constraint margins.  A
 * tag says how a value is kept, always bit for bit: 0 NaN (the quiet NaN
 * that evaluation writes), 1 a varint: 0 for "as before" (the last value
 * of this column in the block that was a number: a margin at its cap
 * repeats), else 1 + the zigzag of a whole number, 2 a float that is
 * exact in 4 bytes, 3 all 8 bytes.  On the hinged design problem
 * a feasible row takes about 45 bytes, an infeasible one 10-40 (37.1 on
 * average over a Sobol sample), and each detail text is stored once.
 *
 * Reading checks every block's two checksums and every row's contents
 * (flags, reason, feasibility against the reason, frames within the
 * sweep, dictionary ids known, finite objectives of a feasible design,
 * finite designs, the payload used exactly).  A block cut short by a
 * crash (the file ends inside it) is the end of the store; a damaged
 * block anywhere else is an error naming the file, the block and its
 * byte offset.
 */
#ifndef KO_SEARCH_STORE_H
#define KO_SEARCH_STORE_H

#include <stdint.h>
#include <stdio.h>

#include "kneeopt/design.h"

#define KO_STORE_FILE "evaluations.bin"
#define KO_STORE_NO_CSV UINT64_MAX
#define KO_STORE_HEADER_BYTES 40
#define KO_STORE_MAX_PAYLOAD (256u << 20)

enum {
    KO_STORE_FINGERPRINT = 'H',
    KO_STORE_DETAIL = 'D',
    KO_STORE_ROWS = 'R',
    KO_STORE_MARKER = 'M'
};

/* What a row holds. */
typedef struct ko_store_layout {
    int nvars, nobj, ncons;
    int designs;    /* 1: rows keep the design vector */
    size_t nframes; /* frames of the sweep (a row's frames converged at most) */
} ko_store_layout;

/* The detail texts seen so far; ids from 1 in order of first use. */
typedef struct ko_store_dict {
    char **text;    /* text[id - 1] */
    size_t n, cap;  /* texts, room */
    uint32_t *slot; /* open-addressed hash: id, 0 = empty */
    size_t nslot;   /* a power of two */
} ko_store_dict;

void ko_store_dict_free(ko_store_dict *d);
/* Adds text as id d->n + 1; KO_OK or KO_ERR_NOMEM. */
int ko_store_dict_add(ko_store_dict *d, const char *text, size_t len);
/* Keeps the first n texts. */
void ko_store_dict_truncate(ko_store_dict *d, size_t n);

/* The 64-bit checksum of the blocks. */
uint64_t ko_store_checksum(const void *data, size_t len);

/* ------------------------------------------------------------ writing */

typedef struct ko_store ko_store;

/* Opens path for appending at byte end (the file is cut there; end 0 and
 * fresh: a new file).  dict is borrowed, grows as rows bring new texts,
 * and must outlive the store.  Returns KO_OK, or KO_ERR_IO/NOMEM with a
 * message naming the file. */
int ko_store_open(const char *path, long long end, const ko_store_layout *L,
                  ko_store_dict *dict, ko_store **out, char *err,
                  size_t errlen);
/* Appends a block of any type (its checksums computed here). */
int ko_store_put(ko_store *s, int type, uint64_t first, uint32_t rows,
                 uint64_t csv_len, const void *payload, size_t len);
/* Appends rows first .. first + n - 1: designs is n x nvars (read only
 * when L->designs), e their evaluations; new detail texts go first as 'D'
 * blocks. */
int ko_store_put_rows(ko_store *s, uint64_t first, size_t n,
                      const double *designs, const ko_design_eval *e,
                      uint64_t csv_len);
/* Pushes the appended blocks to the kernel (and to the disk if sync). */
int ko_store_flush(ko_store *s, int sync);
/* The message of the last failure. */
const char *ko_store_error(const ko_store *s);
/* Flushes, closes; KO_OK or KO_ERR_IO (see ko_store_error before). */
int ko_store_close(ko_store *s);

/* ------------------------------------------------------------ reading */

typedef struct ko_store_block {
    int type;
    uint32_t rows, len;
    uint64_t first, csv_len;
    const unsigned char *payload; /* len bytes, valid until the next read */
    long long offset, end;        /* byte range in the file */
    uint64_t number;              /* 0 for the first block */
} ko_store_block;

typedef struct ko_store_reader ko_store_reader;

/* Opens path for reading.  KO_OK; 1 when it does not exist; KO_ERR_IO
 * with a message. */
int ko_store_reader_open(const char *path, ko_store_reader **out, char *err,
                         size_t errlen);
/* The next block: 1 a block in b, 0 the end (b->offset is where a block
 * cut short by a crash began, if any: *torn = 1), KO_ERR_INPUT a damaged
 * block (message: file, block, offset; b->offset is where it starts),
 * KO_ERR_IO/NOMEM. */
int ko_store_read(ko_store_reader *rd, ko_store_block *b, int *torn, char *err,
                  size_t errlen);
void ko_store_reader_close(ko_store_reader *rd);

/* Where the decoding of a 'R' block is: the next row's byte, and each
 * column's last value that was a number (what "as before" repeats). */
typedef struct ko_store_cursor {
    size_t pos;
    double prev[KO_MAX_DVARS + KO_MAX_OBJ + KO_MAX_CONS];
} ko_store_cursor;

/* At a block's first row. */
void ko_store_cursor_init(ko_store_cursor *c);

/* Adds the texts of a 'D' block to d: KO_OK, KO_ERR_INPUT (they do not
 * inflate, or are not as many as the block says), KO_ERR_NOMEM. */
int ko_store_texts(const ko_store_block *b, ko_store_dict *d);

/* Decodes the row at the cursor of a 'R' block into v (nvars values, when
 * L->designs) and e, and moves the cursor past it.  KO_OK, or
 * KO_ERR_INPUT with what is wrong in why. */
int ko_store_row(const ko_store_block *b, ko_store_cursor *cur,
                 const ko_store_layout *L, const ko_store_dict *dict, double *v,
                 ko_design_eval *e, char *why, size_t whylen);

#endif
