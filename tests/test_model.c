/* test_model.c - the model file: round trip, and every kind of corruption
 * refused with a clear error; every context reaches exactly one leaf. */
#include <unistd.h>

#include "check.h"
#include "fileio.h"
#include "model.h"
#include "train_util.h"

static shg_model *model;
static shg_dbuf bytes;

static void test_round_trip(void)
{
    model = util_train_default(NULL);
    CHECK(model != NULL, "trained");
    if (!model)
        return;
    shg_dbuf_init(&bytes, (size_t)1 << 28);
    CHECK(shg_model_serialise(model, &bytes) == SHG_OK, "serialise");
    shg_model *m2 = NULL;
    shg_err e;
    shg_err_clear(&e);
    CHECK(shg_model_parse(bytes.data, bytes.len, &m2, &e) == SHG_OK, "parse: %s", e.msg);
    if (m2) {
        CHECK(!strcmp(shg_model_version(model), shg_model_version(m2)), "same version");
        shg_dbuf b2;
        shg_dbuf_init(&b2, (size_t)1 << 28);
        shg_model_serialise(m2, &b2);
        CHECK(b2.len == bytes.len && !memcmp(b2.data, bytes.data, b2.len), "same bytes");
        shg_dbuf_free(&b2);
        const double *a, *av, *b, *bv;
        shg_model_stream_pdf(model, "g-3+p", 2, SHG_MIDDLE, &a, &av);
        shg_model_stream_pdf(m2, "g-3+p", 2, SHG_MIDDLE, &b, &bv);
        CHECK(!memcmp(a, b, SHG_STREAM_DIM * sizeof *a), "same parameters");
        shg_model_free(m2);
    }
    /* save atomically, load back */
    char path[] = "/tmp/shg-model-XXXXXX";
    int fd = mkstemp(path);
    if (fd >= 0)
        close(fd);
    CHECK(shg_model_save(model, path, &e) == SHG_OK, "save: %s", e.msg);
    CHECK(shg_model_load(path, &m2, &e) == SHG_OK, "load: %s", e.msg);
    shg_model_free(m2);
    unlink(path);
}

static void expect_refused(const void *data, size_t len, const char *what, const char *msg)
{
    shg_model *m = NULL;
    shg_err e;
    shg_err_clear(&e);
    shg_status st = shg_model_parse(data, len, &m, &e);
    CHECK(st != SHG_OK, "%s: accepted", what);
    CHECK(m == NULL, "%s: no model", what);
    CHECK(strstr(e.msg, msg) != NULL, "%s: message '%s' lacks '%s'", what, e.msg, msg);
    shg_model_free(m);
}

static void test_truncated(void)
{
    if (!bytes.len)
        return;
    size_t cuts[] = {0, 7, 31, 32, 100, bytes.len / 2, bytes.len - 1};
    for (size_t i = 0; i < sizeof cuts / sizeof cuts[0]; i++) {
        char what[64];
        snprintf(what, sizeof what, "cut at %zu", cuts[i]);
        expect_refused(bytes.data, cuts[i], what, cuts[i] < 32 ? "not a shigusa model" : "truncated");
    }
}

static void test_bit_flips(void)
{
    if (!bytes.len)
        return;
    char *copy = malloc(bytes.len);
    /* every 997th byte of the payload, one bit each: the checksum catches all */
    int tried = 0;
    for (size_t at = 32; at < bytes.len; at += 997) {
        memcpy(copy, bytes.data, bytes.len);
        copy[at] ^= (char)(1 << (at % 8));
        char what[64];
        snprintf(what, sizeof what, "bit flip at %zu", at);
        expect_refused(copy, bytes.len, what, "checksum");
        tried++;
    }
    CHECK(tried > 10, "tried %d flips", tried);
    /* a flip in the header's length field */
    memcpy(copy, bytes.data, bytes.len);
    copy[16] ^= 1;
    expect_refused(copy, bytes.len, "length flip", "payload bytes");
    /* the magic */
    memcpy(copy, bytes.data, bytes.len);
    copy[0] = 'X';
    expect_refused(copy, bytes.len, "magic", "not a shigusa model");
    /* wrong version */
    memcpy(copy, bytes.data, bytes.len);
    copy[8] = 1;
    expect_refused(copy, bytes.len, "version 1", "version 1 is not supported");
    copy[8] = 3;
    expect_refused(copy, bytes.len, "version 3", "version 3 is not supported");
    /* extra bytes */
    char *longer = malloc(bytes.len + 4);
    memcpy(longer, bytes.data, bytes.len);
    memset(longer + bytes.len, 0, 4);
    expect_refused(longer, bytes.len + 4, "trailing bytes", "too long");
    free(longer);
    free(copy);
}

static void test_file_errors(void)
{
    shg_model *m = NULL;
    shg_err e;
    shg_err_clear(&e);
    CHECK(shg_model_load("/nonexistent/model.shg", &m, &e) == SHG_ENOTFOUND, "missing file");
    CHECK(strstr(e.msg, "/nonexistent/model.shg") != NULL, "message names the file: %s", e.msg);
}

static void test_every_context_one_leaf(void)
{
    if (!model)
        return;
    static const char *const lab[] = {"#", "g", "c", "p", "1", "3", "4", "zz"};
    for (int s = 0; s <= SHG_NSTREAM; s++)
        for (int i = 0; i < (s == SHG_NSTREAM ? 1 : SHG_NSTATE); i++) {
            const shg_tree *t = shg_model_tree(model, s, i);
            shg_err e;
            CHECK(shg_tree_validate(t, shg_model_qset(model, s)->n, &e) == SHG_OK, "%s", e.msg);
            for (int a = 0; a < 8; a++)
                for (int b = 1; b < 8; b++)
                    for (int c = 0; c < 8; c++) {
                        char ctx[64];
                        snprintf(ctx, sizeof ctx, "%s-%s+%s", lab[a], lab[b], lab[c]);
                        int leaf = shg_tree_find(t, shg_model_qset(model, s), ctx);
                        CHECK(leaf >= 0 && leaf < t->nleaves, "%s: leaf %d", ctx, leaf);
                    }
        }
    shg_dbuf b;
    shg_dbuf_init(&b, 1 << 24);
    CHECK(shg_model_info_json(model, &b) == SHG_OK, "info");
    CHECK(strstr(b.data, "\"labels_reachable\":[") && strstr(b.data, "\"corpus_digest\":"),
          "info has labels and the training record");
    shg_dbuf_free(&b);
}

int main(void)
{
    static const check_test tests[] = {T(test_round_trip), T(test_truncated), T(test_bit_flips),
                                       T(test_file_errors), T(test_every_context_one_leaf)};
    int rc = check_run("model", tests, (int)(sizeof tests / sizeof tests[0]));
    shg_model_free(model);
    shg_dbuf_free(&bytes);
    for (int s = 0; s <= SHG_NSTREAM; s++)
        shg_qset_free(util_qs[s]);
    return rc;
}
