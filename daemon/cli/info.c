/* info.c - shigusa info: a JSON description of a model. */
#include <stdio.h>
#include <string.h>

#include "cli.h"
#include "htsvoice.h"
#include "model.h"

int cli_info(int argc, char **argv)
{
    if (argc == 2 && (!strcmp(argv[1], "--help") || !strcmp(argv[1], "-h"))) {
        printf("usage: shigusa info MODEL\n\n"
               "Print the model as JSON: version, labels seen in training, labels reachable\n"
               "through the questions, leaves per tree, durations per label (frames, in the\n"
               "context LABEL-LABEL+LABEL) and the training record (corpus digest, figures).\n");
        return 0;
    }
    if (argc != 2)
        return cli_bad_usage("info", "expected exactly one model file");
    shg_err e;
    shg_err_clear(&e);
    shg_model *m = NULL;
    if (shg_model_load(argv[1], &m, &e))
        return cli_fail("info", &e);
    shg_dbuf b;
    shg_dbuf_init(&b, (size_t)64 << 20);
    shg_model_info_json(m, &b);
    int rc = cli_write_out(NULL, &b);
    shg_dbuf_clear(&b);
    shg_model_free(m);
    return rc;
}
