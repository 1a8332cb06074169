/*
 * fuzz_contact_table.c - libFuzzer target: the contact-table CSV reader
 * (a KO_PARAM_TABLE, the natural knee's tibiofemoral_contact.table).
 *
 * An input is the table; it is read as `kneeopt sweep natural_yz.yaml
 * --set tibiofemoral_contact.table=FILE` reads it, through the problem
 * loader, so that a table the reader accepts also meets the model's own
 * checks.
 */
#include <stdint.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include "fuzz_common.h"
#include "kneeopt/model.h"
#include "kneeopt/problem.h"
#include "kneeopt/status.h"

int LLVMFuzzerInitialize(int *argc, char ***argv);
int LLVMFuzzerTestOneInput(const uint8_t *data, size_t size);

static char problem_path[512];

int LLVMFuzzerInitialize(int *argc, char ***argv)
{
    (void)argc;
    (void)argv;
    fuzz_ws_create();
    snprintf(problem_path, sizeof problem_path, "%s/natural_yz.yaml", fuzz_ws);
    return 0;
}

int LLVMFuzzerTestOneInput(const uint8_t *data, size_t size)
{
    if (size > FUZZ_MAX_INPUT)
        return -1;
    const char *table = fuzz_ws_write("input.csv", data, size);
    char set[600];
    snprintf(set, sizeof set, "tibiofemoral_contact.table=%s", table);
    const char *sets[1] = {set};
    const char *names[1] = {table};

    ko_problem *p = NULL;
    char err[2048];
    int st = ko_problem_load(problem_path, sets, 1, &p, err, sizeof err);
    if (st == KO_OK) {
        ko_model *m = NULL;
        if (ko_problem_model(p, &m, err, sizeof err) != KO_OK) {
            fprintf(stderr, "fuzz: a loaded problem has no model: %s\n", err);
            abort();
        }
        ko_model_destroy(m);
        ko_problem_destroy(p);
    } else {
        /* every refusal of the table names the table's file */
        fuzz_check_error(st, err, names, 1);
        if (p)
            abort();
    }
    return 0;
}
