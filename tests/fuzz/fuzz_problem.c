/*
 * fuzz_problem.c - libFuzzer target: the problem-file loader
 * (ko_problem_load: YAML, base files, every section) with --set overrides.
 *
 * An input is a problem file; each of its lines "#set KEY=VALUE" (a YAML
 * comment, so the file stays a problem file) is also passed as a --set
 * override, as `kneeopt sweep FILE --set KEY=VALUE` would.
 */
#include <stdint.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include "fuzz_common.h"
#include "kneeopt/model.h"
#include "kneeopt/problem.h"
#include "kneeopt/status.h"

#define MAX_SETS 8

int LLVMFuzzerInitialize(int *argc, char ***argv);
int LLVMFuzzerTestOneInput(const uint8_t *data, size_t size);

int LLVMFuzzerInitialize(int *argc, char ***argv)
{
    (void)argc;
    (void)argv;
    fuzz_ws_create();
    return 0;
}

int LLVMFuzzerTestOneInput(const uint8_t *data, size_t size)
{
    if (size > FUZZ_MAX_INPUT)
        return -1; /* not added to the corpus */
    const char *path = fuzz_ws_write("input.yaml", data, size);

    /* the overrides: "#set " lines, NUL-terminated copies */
    char *text = malloc(size + 1);
    if (!text)
        abort();
    memcpy(text, data, size);
    text[size] = '\0';
    const char *sets[MAX_SETS];
    const char *names[MAX_SETS + 1] = {fuzz_ws};
    size_t nsets = 0;
    for (char *line = text; line && nsets < MAX_SETS;) {
        char *next = strchr(line, '\n');
        if (next)
            *next++ = '\0';
        if (strncmp(line, "#set ", 5) == 0) {
            sets[nsets] = line + 5;
            const char *eq = strchr(line + 5, '=');
            names[1 + nsets] = eq ? eq + 1 : "";
            nsets++;
        }
        line = next;
    }

    ko_problem *p = NULL;
    char err[2048];
    int st = ko_problem_load(path, sets, nsets, &p, err, sizeof err);
    if (st == KO_OK) {
        /* a loaded problem builds its model (as every command does) */
        ko_model *m = NULL;
        st = ko_problem_model(p, &m, err, sizeof err);
        if (st != KO_OK) {
            fprintf(stderr, "fuzz: a loaded problem has no model: %s\n", err);
            abort();
        }
        ko_model_destroy(m);
        ko_problem_destroy(p);
    } else {
        fuzz_check_error(st, err, names, 1 + nsets);
        if (p)
            abort(); /* a failed load hands nothing out */
    }
    free(text);
    return 0;
}
