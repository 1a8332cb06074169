/* main.c - the kneeopt executable. */
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include "cli/cli.h"

#ifdef KNEEOPT_WITH_MPI
#include "kneeopt/status.h"
#include "search/mpi_batch.h"

/* Commands whose work the ranks share; any other runs on rank 0 alone. */
static int distributed(int argc, char **argv)
{
    return argc > 1 &&
           (!strcmp(argv[1], "optimize") || !strcmp(argv[1], "study"));
}

int main(int argc, char **argv)
{
    char msg[256];
    if (ko_mpi_init(&argc, &argv, msg, sizeof msg) != KO_OK) {
        fprintf(stderr, "kneeopt: error: %s\n", msg);
        return KO_EXIT_FAILURE;
    }
    if (ko_mpi_rank() == 0)
        return ko_mpi_finish(ko_cli_main(argc, argv, stdout, stderr), NULL);
    /* a worker prints nothing and writes no file: what it would have
     * said goes to rank 0, which prints the job's one message */
    int rc = KO_EXIT_OK;
    char *text = NULL, *otext = NULL;
    size_t tlen = 0, olen = 0;
    if (distributed(argc, argv)) {
        FILE *err = open_memstream(&text, &tlen);
        FILE *out = open_memstream(&otext, &olen);
        if (!err || !out)
            rc = KO_EXIT_FAILURE;
        else
            rc = ko_cli_main(argc, argv, out, err);
        if (err)
            fclose(err);
        if (out)
            fclose(out);
    }
    rc = ko_mpi_finish(rc, text);
    free(text);
    free(otext);
    return rc;
}
#else
int main(int argc, char **argv)
{
    return ko_cli_main(argc, argv, stdout, stderr);
}
#endif
