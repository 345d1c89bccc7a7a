/* test_fuzz_proto.c - the request parser under hostile bytes.
 *
 * Built with clang -fsanitize=fuzzer (make fuzz) it is a libFuzzer target;
 * in make check it replays the seeds in tests/fuzz/proto and 20 000
 * deterministic mutations of them (byte flips, insertions, deletions,
 * splices), under ASan/UBSan in make asan.  Every input must give either a
 * job or a problem whose document is valid printable-ASCII JSON. */
#include <dirent.h>
#include <jansson.h>

#include "check.h"
#include "request.h"
#include "rng.h"

static int check_one(const unsigned char *data, size_t len)
{
    static const shg_request_limits lim = {50, 10, 10000, 4};
    shg_synth_request r;
    shg_problem p;
    int st = shg_request_parse_synth((const char *)data, len, "application/json", "*/*", &lim,
                                     NULL, &r, &p);
    int ok = 1;
    if (st == 0) {
        ok = r.n >= 1 && r.n <= 50 && r.labels != NULL;
        for (int i = 0; ok && i < r.n; i++)
            ok = shg_label_valid(r.labels[i].label) && r.labels[i].seconds >= 0 &&
                 r.labels[i].seconds <= 10;
        shg_synth_request_free(&r);
    } else {
        shg_dbuf b;
        shg_dbuf_init(&b, 1 << 16);
        shg_problem_write(&p, &b);
        for (size_t k = 0; k < b.len; k++)
            ok &= (unsigned char)b.data[k] < 0x80 && ((unsigned char)b.data[k] >= 0x20 || b.data[k] == '\n');
        json_t *j = json_loadb(b.data, b.len, 0, NULL);
        ok &= j != NULL && st >= 400 && st < 600;
        json_decref(j);
        shg_dbuf_free(&b);
    }
    return ok;
}

int LLVMFuzzerTestOneInput(const unsigned char *data, size_t len);
int LLVMFuzzerTestOneInput(const unsigned char *data, size_t len)
{
    if (!check_one(data, len))
        __builtin_trap();
    return 0;
}

#ifndef SHG_LIBFUZZER
static unsigned char seeds[16][4096];
static size_t seed_len[16];
static int nseeds;

static void test_seeds_and_mutations(void)
{
    DIR *d = opendir("tests/fuzz/proto");
    struct dirent *de;
    while (d && (de = readdir(d)) && nseeds < 16) {
        if (de->d_name[0] == '.')
            continue;
        char path[512];
        snprintf(path, sizeof path, "tests/fuzz/proto/%s", de->d_name);
        FILE *f = fopen(path, "rb");
        if (!f)
            continue;
        seed_len[nseeds] = fread(seeds[nseeds], 1, sizeof seeds[0], f);
        fclose(f);
        nseeds++;
    }
    if (d)
        closedir(d);
    CHECK(nseeds >= 4, "seeds found: %d", nseeds);
    int bad = 0;
    for (int i = 0; i < nseeds; i++)
        bad += !check_one(seeds[i], seed_len[i]);
    shg_rng rng;
    shg_rng_seed(&rng, 12345);
    unsigned char buf[8192];
    static const char tokens[][8] = {"{", "}", "[", "]", "\"", ":", ",", "null", "1e999", "-0",
                                     "\\u0000", "\\ud800", "\xff", "\xc3\x28", "true", " "};
    for (int it = 0; it < 20000 && nseeds; it++) {
        int s = shg_rng_int(&rng, nseeds);
        size_t n = seed_len[s];
        memcpy(buf, seeds[s], n);
        int edits = 1 + shg_rng_int(&rng, 4);
        for (int e = 0; e < edits; e++) {
            int kind = shg_rng_int(&rng, 4);
            size_t at = n ? (size_t)shg_rng_int(&rng, (int)n) : 0;
            if (kind == 0 && n) {
                buf[at] = (unsigned char)shg_rng_int(&rng, 256);
            } else if (kind == 1 && n + 8 < sizeof buf) {
                const char *t = tokens[shg_rng_int(&rng, 16)];
                size_t tl = strlen(t);
                memmove(buf + at + tl, buf + at, n - at);
                memcpy(buf + at, t, tl);
                n += tl;
            } else if (kind == 2 && n) {
                size_t k = 1 + (size_t)shg_rng_int(&rng, 8);
                if (at + k > n)
                    k = n - at;
                memmove(buf + at, buf + at + k, n - at - k);
                n -= k;
            } else if (kind == 3) {
                int o = shg_rng_int(&rng, nseeds);
                size_t from = seed_len[o] ? (size_t)shg_rng_int(&rng, (int)seed_len[o]) : 0;
                size_t k = seed_len[o] - from;
                if (at + k < sizeof buf) {
                    memcpy(buf + at, seeds[o] + from, k);
                    n = at + k;
                }
            }
        }
        bad += !check_one(buf, n);
    }
    CHECK(bad == 0, "%d inputs broke the contract", bad);
}

CHECK_MAIN("fuzz_proto", T(test_seeds_and_mutations))
#endif
