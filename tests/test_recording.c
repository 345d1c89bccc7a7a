/* test_recording.c - the corpus format: a table of invalid recordings, each
 * with its expected error, valid round trips, CSV, atomic writes. */
#include <dirent.h>
#include <sys/stat.h>
#include <unistd.h>

#include "check.h"
#include "fileio.h"
#include "recording.h"

/* A frame of 45 numbers where value k is `v` (others 1.5). */
static void frame(shg_dbuf *b, int n, int k, const char *v)
{
    shg_dbuf_add(b, "[", 1);
    for (int c = 0; c < n; c++) {
        if (c)
            shg_dbuf_add(b, ",", 1);
        shg_dbuf_puts(b, c == k ? v : "1.5");
    }
    shg_dbuf_add(b, "]", 1);
}

/* {"fps":FPS, "frames":[3 frames, frame 1 altered], "labels":LABELS EXTRA} */
static char *doc(const char *fps, int width, int bad_col, const char *bad_val,
                 const char *labels, const char *extra)
{
    shg_dbuf b;
    shg_dbuf_init(&b, 1 << 20);
    shg_dbuf_puts(&b, "{");
    if (fps)
        shg_dbuf_printf(&b, "\"fps\":%s,", fps);
    shg_dbuf_puts(&b, "\"frames\":[");
    frame(&b, SHG_NCHAN, -1, "");
    shg_dbuf_add(&b, ",", 1);
    frame(&b, width, bad_col, bad_val);
    shg_dbuf_add(&b, ",", 1);
    frame(&b, SHG_NCHAN, -1, "");
    shg_dbuf_printf(&b, "],\"labels\":%s%s}", labels, extra ? extra : "");
    return shg_dbuf_take(&b, NULL);
}

#define L_OK "[{\"label\":\"g\",\"start\":0,\"end\":2},{\"label\":\"p\",\"start\":2,\"end\":3}]"

static void test_valid(void)
{
    char *d = doc("30", SHG_NCHAN, 4, "-12.25", L_OK, ",\"meta\":{\"who\":\"test\"}");
    shg_recording *r = NULL;
    shg_err e;
    shg_err_clear(&e);
    CHECK(shg_recording_parse(d, strlen(d), NULL, &r, &e) == SHG_OK, "parse: %s", e.msg);
    if (r) {
        CHECK(r->nframes == 3 && r->nseg == 2, "shape");
        CHECK_NEAR(r->frames[SHG_NCHAN + 4], -12.25, 0);
        CHECK(!strcmp(r->seg[1].label, "p") && r->seg[1].start == 2, "segments");
        CHECK(r->meta_json && strstr(r->meta_json, "\"who\""), "meta kept");
        /* JSON round trip gives the same recording and the same bytes */
        shg_dbuf b1, b2;
        shg_dbuf_init(&b1, 1 << 20);
        shg_dbuf_init(&b2, 1 << 20);
        shg_recording_to_json(r, 6, &b1);
        shg_recording *r2 = NULL;
        CHECK(shg_recording_parse(b1.data, b1.len, NULL, &r2, &e) == SHG_OK, "reparse: %s",
              e.msg);
        if (r2) {
            shg_recording_to_json(r2, 6, &b2);
            CHECK(b1.len == b2.len && !memcmp(b1.data, b2.data, b1.len), "same bytes");
            CHECK(!memcmp(r->frames, r2->frames, 3 * SHG_NCHAN * sizeof(double)), "same frames");
        }
        shg_recording_free(r2);
        /* CSV: header of channel names, then one row a frame */
        shg_dbuf c;
        shg_dbuf_init(&c, 1 << 20);
        shg_recording_to_csv(r, 3, &c);
        CHECK(!strncmp(c.data, "thumb_cmc_z,thumb_cmc_x,", 24), "csv header");
        int lines = 0;
        for (size_t i = 0; i < c.len; i++)
            lines += c.data[i] == '\n';
        CHECK(lines == 4, "csv lines %d", lines);
        CHECK(strstr(c.data, "\n1.5,1.5,1.5,1.5,-12.25,") != NULL, "csv row 2");
        shg_dbuf_clear(&c);
        shg_dbuf_clear(&b1);
        shg_dbuf_clear(&b2);
    }
    shg_recording_free(r);
    free(d);
}

static void test_channels_field(void)
{
    shg_dbuf b;
    shg_dbuf_init(&b, 1 << 20);
    shg_dbuf_puts(&b, ",\"channels\":[");
    for (int c = 0; c < SHG_NCHAN; c++)
        shg_dbuf_printf(&b, "%s\"%s\"", c ? "," : "", shg_channel_name(c));
    shg_dbuf_puts(&b, "]");
    char *d = doc("30", SHG_NCHAN, -1, "", L_OK, b.data);
    shg_recording *r = NULL;
    shg_err e;
    shg_err_clear(&e);
    CHECK(shg_recording_parse(d, strlen(d), NULL, &r, &e) == SHG_OK, "with channels: %s", e.msg);
    shg_recording_free(r);
    free(d);
    /* swap two names: rejected, pointing at the first wrong one */
    char *sw = strstr(b.data, "\"thumb_cmc_x\"");
    memcpy(sw, "\"thumb_cmc_y\"", 13);
    d = doc("30", SHG_NCHAN, -1, "", L_OK, b.data);
    CHECK(shg_recording_parse(d, strlen(d), NULL, &r, &e) == SHG_EINVAL, "swapped names");
    CHECK(!strcmp(e.pointer, "/channels/1"), "pointer %s", e.pointer);
    CHECK(strstr(e.msg, "thumb_cmc_x") != NULL, "message %s", e.msg);
    free(d);
    shg_dbuf_clear(&b);
}

static void test_invalid_table(void)
{
    static const struct {
        const char *name, *fps;
        int width, col;
        const char *val, *labels, *extra;
        shg_status st;
        const char *pointer, *msg;
    } cases[] = {
        {"missing fps", NULL, 45, -1, "", L_OK, NULL, SHG_EINVAL, "/fps", "missing field 'fps'"},
        {"fps string", "\"30\"", 45, -1, "", L_OK, NULL, SHG_EINVAL, "/fps", "fps must be a number"},
        {"fps zero", "0", 45, -1, "", L_OK, NULL, SHG_EINVAL, "/fps", "[1, 1000]"},
        {"fps huge", "5000", 45, -1, "", L_OK, NULL, SHG_EINVAL, "/fps", "[1, 1000]"},
        {"fps tiny", "1e-300", 45, -1, "", L_OK, NULL, SHG_EINVAL, "/fps", "[1, 1000]"},
        {"angle 1e155", "30", 45, 7, "1e155", L_OK, NULL, SHG_EINVAL, "/frames/1/7",
         "not a joint angle in degrees"},
        {"angle -361", "30", 45, 44, "-361", L_OK, NULL, SHG_EINVAL, "/frames/1/44",
         "(allowed: -360 to 360)"},
        {"44 values", "30", 44, -1, "", L_OK, NULL, SHG_EINVAL, "/frames/1", "has 44 values"},
        {"46 values", "30", 46, -1, "", L_OK, NULL, SHG_EINVAL, "/frames/1", "has 46 values"},
        {"string value", "30", 45, 7, "\"x\"", L_OK, NULL, SHG_EINVAL, "/frames/1/7",
         "thumb_ip_x"},
        {"null value", "30", 45, 44, "null", L_OK, NULL, SHG_EINVAL, "/frames/1/44", "not a number"},
        {"overflow", "30", 45, 3, "1e999", L_OK, NULL, SHG_EPARSE, "", "line 1"},
        {"NaN token", "30", 45, 3, "NaN", L_OK, NULL, SHG_EPARSE, "", "invalid JSON"},
        {"labels missing", "30", 45, -1, "", "0", NULL, SHG_EINVAL, "/labels", "labels must be"},
        {"labels empty", "30", 45, -1, "", "[]", NULL, SHG_EINVAL, "/labels", "every frame"},
        {"gap", "30", 45, -1, "",
         "[{\"label\":\"g\",\"start\":0,\"end\":1},{\"label\":\"p\",\"start\":2,\"end\":3}]", NULL,
         SHG_EINVAL, "/labels/1/start", "contiguous"},
        {"overlap", "30", 45, -1, "",
         "[{\"label\":\"g\",\"start\":0,\"end\":2},{\"label\":\"p\",\"start\":1,\"end\":3}]", NULL,
         SHG_EINVAL, "/labels/1/start", "must be 2"},
        {"short cover", "30", 45, -1, "",
         "[{\"label\":\"g\",\"start\":0,\"end\":2}]", NULL, SHG_EINVAL, "/labels/0/end",
         "must end at 3"},
        {"past end", "30", 45, -1, "",
         "[{\"label\":\"g\",\"start\":0,\"end\":4}]", NULL, SHG_EINVAL, "/labels/0/end",
         "[0, 3]"},
        {"empty segment", "30", 45, -1, "",
         "[{\"label\":\"g\",\"start\":0,\"end\":0},{\"label\":\"p\",\"start\":0,\"end\":3}]", NULL,
         SHG_EINVAL, "/labels/0/end", "greater than start"},
        {"not starting at 0", "30", 45, -1, "", "[{\"label\":\"g\",\"start\":1,\"end\":3}]", NULL,
         SHG_EINVAL, "/labels/0/start", "begin at frame 0"},
        {"bad label chars", "30", 45, -1, "", "[{\"label\":\"a-b\",\"start\":0,\"end\":3}]", NULL,
         SHG_EINVAL, "/labels/0/label", "[A-Za-z0-9_]"},
        {"empty label", "30", 45, -1, "", "[{\"label\":\"\",\"start\":0,\"end\":3}]", NULL,
         SHG_EINVAL, "/labels/0/label", "label must be"},
        {"fractional start", "30", 45, -1, "", "[{\"label\":\"g\",\"start\":0.5,\"end\":3}]", NULL,
         SHG_EINVAL, "/labels/0/start", "integer"},
        {"unknown segment field", "30", 45, -1, "",
         "[{\"label\":\"g\",\"start\":0,\"end\":3,\"x\":1}]", NULL, SHG_EINVAL, "/labels/0/x",
         "unknown field 'x'"},
        {"unknown top field", "30", 45, -1, "", L_OK, ",\"speed\":2", SHG_EINVAL, "/speed",
         "unknown field 'speed'"},
        {"duplicate key", "30", 45, -1, "", L_OK, ",\"fps\":25", SHG_EPARSE, "", "duplicate"},
        {"bad format", "30", 45, -1, "", L_OK, ",\"format\":\"bvh\"", SHG_EINVAL, "/format",
         "shigusa-recording-1"},
        {"meta not object", "30", 45, -1, "", L_OK, ",\"meta\":3", SHG_EINVAL, "/meta",
         "meta must be an object"},
    };
    for (size_t i = 0; i < sizeof cases / sizeof cases[0]; i++) {
        char *d = doc(cases[i].fps, cases[i].width, cases[i].col, cases[i].val, cases[i].labels,
                      cases[i].extra);
        shg_recording *r = NULL;
        shg_err e;
        shg_err_clear(&e);
        shg_status st = shg_recording_parse(d, strlen(d), NULL, &r, &e);
        CHECK(st == cases[i].st, "%s: status %d, expected %d (%s)", cases[i].name, st,
              cases[i].st, e.msg);
        CHECK(r == NULL, "%s: no result", cases[i].name);
        CHECK(!strcmp(e.pointer, cases[i].pointer), "%s: pointer '%s', expected '%s'",
              cases[i].name, e.pointer, cases[i].pointer);
        CHECK(strstr(e.msg, cases[i].msg) != NULL, "%s: message '%s' lacks '%s'", cases[i].name,
              e.msg, cases[i].msg);
        shg_recording_free(r);
        free(d);
    }
    /* shapes the table cannot express */
    static const struct {
        const char *text, *pointer, *msg;
    } raw[] = {
        {"[1,2]", "", "must be a JSON object"},
        {"{\"fps\":30,\"frames\":[],\"labels\":[]}", "/frames", "at least one frame"},
        {"{\"fps\":30,\"frames\":[7],\"labels\":[{\"label\":\"g\",\"start\":0,\"end\":1}]}",
         "/frames/0", "array of 45 numbers"},
        {"{\"fps\":30,\"frames\":{},\"labels\":[]}", "/frames", "frames must be an array"},
        {"{\"fps\":30,\"labels\":[]}", "/frames", "missing field 'frames'"},
        {"{\"fps\":30,", "", "line 1"},
        /* the frames are read without jansson: its rules still hold */
        {"{\"fps\":30,\"frames\":[],\"frames\":[],\"labels\":[]}", "", "duplicate"},
        {"{\"fps\":30,\"fr\\u0061mes\":[],\"labels\":[]}", "", "without escapes"},
        {"{\"fps\":30,\n\"frames\":[[1,2\n,x]],\"labels\":[]}", "", "line 3, column 2"},
        {"{\"fps\":30,\"frames\":[[01]],\"labels\":[]}", "", "invalid JSON at line 1"},
        /* jansson on the blanked copy counts as it would on the original */
        {"{\"fps\":30,\"frames\":[\n],\"labels\":[]\n\n,}", "", "line 4"},
    };
    for (size_t i = 0; i < sizeof raw / sizeof raw[0]; i++) {
        shg_recording *r = NULL;
        shg_err e;
        shg_err_clear(&e);
        CHECK(shg_recording_parse(raw[i].text, strlen(raw[i].text), NULL, &r, &e) != SHG_OK,
              "raw %zu accepted", i);
        CHECK(!strcmp(e.pointer, raw[i].pointer), "raw %zu: pointer '%s'", i, e.pointer);
        CHECK(strstr(e.msg, raw[i].msg) != NULL, "raw %zu: message '%s' lacks '%s'", i, e.msg,
              raw[i].msg);
        shg_recording_free(r);
    }
}

static void test_limits(void)
{
    char *d = doc("30", SHG_NCHAN, -1, "", L_OK, NULL);
    shg_rec_limits lim = {2, 10};
    shg_recording *r = NULL;
    shg_err e;
    shg_err_clear(&e);
    CHECK(shg_recording_parse(d, strlen(d), &lim, &r, &e) == SHG_ELIMIT, "frame cap");
    CHECK(strstr(e.msg, "limit of 2") != NULL, "message %s", e.msg);
    lim = (shg_rec_limits){10, 1};
    CHECK(shg_recording_parse(d, strlen(d), &lim, &r, &e) == SHG_ELIMIT, "segment cap");
    free(d);
}

static int count_entries(const char *dir)
{
    DIR *d = opendir(dir);
    int n = 0;
    struct dirent *de;
    while (d && (de = readdir(d)))
        n += de->d_name[0] != '.' || strlen(de->d_name) > 2;
    if (d)
        closedir(d);
    return n;
}

static void test_atomic_save_and_corpus(void)
{
    char dir[] = "/tmp/shg-test-XXXXXX";
    CHECK(mkdtemp(dir) != NULL, "mkdtemp");
    char *d = doc("30", SHG_NCHAN, -1, "", L_OK, NULL);
    shg_recording *r = NULL;
    shg_err e;
    shg_err_clear(&e);
    shg_recording_parse(d, strlen(d), NULL, &r, &e);
    char path[256];
    snprintf(path, sizeof path, "%s/a.json", dir);
    CHECK(shg_recording_save(r, path, 4, &e) == SHG_OK, "save: %s", e.msg);
    CHECK(shg_recording_save(r, path, 4, &e) == SHG_OK, "overwrite: %s", e.msg);
    CHECK(count_entries(dir) == 1, "only the file, no temporaries (%d entries)",
          count_entries(dir));
    /* a stray temporary, as a crash would leave, is cleaned up and ignored */
    snprintf(path, sizeof path, "%s/.a.json.123.XXXXXX.tmp", dir);
    FILE *f = fopen(path, "w");
    if (f) {
        fputs("{partial", f);
        fclose(f);
    }
    shg_corpus *c = NULL;
    CHECK(shg_corpus_load(dir, NULL, &c, &e) == SHG_OK, "corpus: %s", e.msg);
    CHECK(c && c->n == 1, "one recording");
    shg_corpus_free(c);
    CHECK(shg_dir_clean_tmp(dir) == 1, "temporary removed");
    /* a bad file in the corpus is named in the error */
    snprintf(path, sizeof path, "%s/b.json", dir);
    f = fopen(path, "w");
    if (f) {
        fputs("{\"fps\":30}", f);
        fclose(f);
    }
    CHECK(shg_corpus_load(dir, NULL, &c, &e) == SHG_EINVAL, "bad corpus file");
    CHECK(strstr(e.msg, "b.json") != NULL, "message names the file: %s", e.msg);
    unlink(path);
    snprintf(path, sizeof path, "%s/a.json", dir);
    unlink(path);
    CHECK(shg_corpus_load(dir, NULL, &c, &e) == SHG_ENOTFOUND, "empty corpus");
    rmdir(dir);
    CHECK(shg_corpus_load(dir, NULL, &c, &e) == SHG_ENOTFOUND, "missing dir");
    shg_recording_free(r);
    free(d);
}

static void test_dbuf_cap(void)
{
    shg_dbuf b;
    shg_dbuf_init(&b, 8);
    CHECK(shg_dbuf_puts(&b, "12345678") == SHG_OK, "fits");
    CHECK(shg_dbuf_puts(&b, "9") == SHG_ELIMIT, "over cap");
    CHECK(shg_dbuf_puts(&b, "") == SHG_ELIMIT, "sticky");
    CHECK(b.len == 8 && !strcmp(b.data, "12345678"), "kept content");
    shg_dbuf_clear(&b);
    shg_dbuf_init(&b, 100);
    shg_dbuf_num(&b, -0.00001, 4);
    shg_dbuf_add(&b, " ", 1);
    shg_dbuf_num(&b, 2.5, 4);
    shg_dbuf_add(&b, " ", 1);
    shg_dbuf_num(&b, 3, 4);
    CHECK(!strcmp(b.data, "0 2.5 3"), "numbers: '%s'", b.data);
    shg_dbuf_clear(&b);
    /* the fast path agrees with printf's %.*f (trailing zeros stripped) */
    static const double vals[] = {0, -0.0, 1, -1, 0.5, -0.5, 12.3456, -12.3456, 99.99995, 1e-7,
                                  -1e-7, 123456.789, -987654321.0, 3.14159265358979, 1e12, -2e10};
    char want[64], got[64];
    for (int d = 0; d <= 6; d++)
        for (size_t i = 0; i < sizeof vals / sizeof vals[0]; i++) {
            shg_dbuf_init(&b, 100);
            shg_dbuf_num(&b, vals[i], d);
            snprintf(got, sizeof got, "%s", b.data);
            shg_dbuf_clear(&b);
            int n = snprintf(want, sizeof want, "%.*f", d, vals[i]);
            if (strchr(want, '.')) {
                while (want[n - 1] == '0')
                    want[--n] = 0;
                if (want[n - 1] == '.')
                    want[--n] = 0;
            }
            if (!strcmp(want, "-0"))
                strcpy(want, "0");
            /* printf rounds the exact binary value; the fast path rounds the
             * scaled double, so the two may differ where the value is within
             * rounding error of a tie (0.5 with 0 decimals, 99.99995 with 4).
             * Always: within half a unit of the last digit, no trailing zero. */
            double scale = pow(10, d), back = strtod(got, NULL);
            CHECK(fabs(back - vals[i]) <= 0.5 / scale * (1 + 1e-9) + 1e-9 * fabs(vals[i]),
                  "%.17g with %d decimals: '%s'", vals[i], d, got);
            CHECK(!strchr(got, '.') || got[strlen(got) - 1] != '0', "'%s' has a trailing zero",
                  got);
            double frac = fabs(vals[i] * scale) - floor(fabs(vals[i] * scale));
            if (fabs(frac - 0.5) > 1e-6)
                CHECK(!strcmp(want, got), "%.17g with %d decimals: '%s', printf '%s'", vals[i],
                      d, got, want);
        }
}

static void test_dbuf_nums(void)
{
    double v[200];
    for (int i = 0; i < 200; i++)
        v[i] = (i % 7 - 3) * pow(10, i % 13 - 4) + (i % 2 ? 0.5 : -0.25) * pow(10, -(i % 9));
    v[0] = -0.0;
    v[1] = 1e15;
    v[2] = -2e9;
    for (int d = 0; d <= 12; d++) {
        shg_dbuf a, b;
        shg_dbuf_init(&a, 1 << 20);
        shg_dbuf_init(&b, 1 << 20);
        for (int i = 0; i < 200; i++) {
            shg_dbuf_num(&a, v[i], d);
            if (i < 199)
                shg_dbuf_add(&a, ";", 1);
        }
        shg_dbuf_nums(&b, v, 200, d, ';');
        CHECK(a.len == b.len && !memcmp(a.data, b.data, a.len), "%d decimals: row equals one by one", d);
        shg_dbuf_clear(&a);
        shg_dbuf_clear(&b);
    }
    /* at the cap: exact, and the error sticks */
    shg_dbuf c;
    shg_dbuf_init(&c, 30);
    CHECK(shg_dbuf_nums(&c, v, 200, 3, ',') == SHG_ELIMIT && c.len <= 30, "cap honoured");
    CHECK(shg_dbuf_nums(&c, v, 1, 3, ',') == SHG_ELIMIT, "sticky");
    shg_dbuf_clear(&c);
}

CHECK_MAIN("recording", T(test_dbuf_nums), T(test_valid), T(test_channels_field), T(test_invalid_table),
           T(test_limits), T(test_atomic_save_and_corpus), T(test_dbuf_cap))
