/* test_model.c - the model file: round trip, and every kind of corruption
 * refused with a clear error; every context reaches exactly one leaf. */
#include <unistd.h>

#include "check.h"
#include "digest.h"
#include "fileio.h"
#include "model.h"
#include "train_util.h"

static shg_model *model;
static shg_dbuf bytes;

static void test_round_trip(void)
{
    model = util_train_default(NULL);
    CHECK(model != NULL, "trained");
    CHECK_NEED(model, "the default model (test_round_trip)");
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
        shg_dbuf_clear(&b2);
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
    copy[8] = 5;
    expect_refused(copy, bytes.len, "version 5", "version 5 is not supported");
    copy[8] = 2; /* a version-3 payload announced as version 2: one section too many */
    expect_refused(copy, bytes.len, "version 2 with DTOT", "number of sections");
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
    CHECK_NEED(model, "the default model (test_round_trip)");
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
    shg_dbuf_clear(&b);
}

static uint32_t rd32(const unsigned char *p)
{
    return (uint32_t)p[0] | (uint32_t)p[1] << 8 | (uint32_t)p[2] << 16 | (uint32_t)p[3] << 24;
}
static void wr32(unsigned char *p, uint32_t v)
{
    for (int i = 0; i < 4; i++)
        p[i] = (unsigned char)(v >> (8 * i));
}

/* A version-2 file (no DTOT section, written before #10) still loads; its
 * label durations are the sum of the state variances. */
static void test_reads_version_2(void)
{
    CHECK_NEED(model, "the default model (test_round_trip)");
    const unsigned char *b = (const unsigned char *)bytes.data;
    CHECK(rd32(b + 8) == 3, "this build writes version 3");
    unsigned char *v2 = malloc(bytes.len);
    size_t n = 32, off = 32, cut = 0;
    memcpy(v2, b, 32);
    while (off + 16 <= bytes.len) { /* sections: tag, reserved, u64 length, bytes */
        uint64_t len = rd32(b + off + 8) | (uint64_t)rd32(b + off + 12) << 32;
        if (rd32(b + off) == 0x544f5444) {
            cut = 16 + (size_t)len;
        } else {
            memcpy(v2 + n, b + off, 16 + (size_t)len);
            n += 16 + (size_t)len;
        }
        off += 16 + (size_t)len;
    }
    CHECK(cut > 0, "DTOT section found");
    wr32(v2 + 8, 2);
    wr32(v2 + 12, rd32(b + 12) - 1);
    wr32(v2 + 16, (uint32_t)(n - 32));
    wr32(v2 + 20, 0);
    wr32(v2 + 24, shg_crc32(v2 + 32, n - 32));
    shg_model *m2 = NULL;
    shg_err e;
    shg_err_clear(&e);
    CHECK(shg_model_parse(v2, n, &m2, &e) == SHG_OK, "version 2 parses: %s", e.msg);
    if (m2) {
        const double *mu, *var;
        shg_model_dur_pdf(m2, "g-c+p", &mu, &var);
        double sum = 0;
        for (int i = 0; i < SHG_NSTATE; i++)
            sum += var[i];
        CHECK(shg_model_dur_total_var(m2, "g-c+p") == sum, "v2: sum of the state variances");
        double tv = shg_model_dur_total_var(model, "g-c+p");
        CHECK(tv > 1 && tv < sum, "v3: the label's own variance %.1f, below the states' sum %.1f",
              tv, sum);
        shg_model_free(m2);
    }
    free(v2);
}


int main(void)
{
    static const check_test tests[] = {FIXTURE(test_round_trip), T(test_truncated), T(test_bit_flips),
                                       T(test_file_errors), T(test_every_context_one_leaf),
                                       T(test_reads_version_2)};
    int rc = check_run("model", tests, (int)(sizeof tests / sizeof tests[0]));
    shg_model_free(model);
    shg_dbuf_clear(&bytes);
    for (int s = 0; s <= SHG_NSTREAM; s++)
        shg_qset_free(util_qs[s]);
    return rc;
}
