/* test_bvh.c - BVH writer/reader round trip, malformed input with line
 * numbers, and the real files of ../shared/data/real when present. */
#include <sys/stat.h>

#include "bvh.h"
#include "check.h"
#include "sim.h"

static shg_recording *sample(void)
{
    shg_sim_params p;
    shg_sim_default_params(&p);
    const char *labels[] = {"g", "c", "p", "1", "3", "4"};
    shg_recording *r = NULL;
    shg_err e;
    shg_err_clear(&e);
    shg_status st = shg_sim_perform(&p, 42, labels, 6, &r, &e);
    CHECK(st == SHG_OK, "simulate: %s", e.msg);
    return r;
}

static void test_round_trip(void)
{
    shg_recording *r = sample();
    if (!r)
        return;
    shg_dbuf b;
    shg_dbuf_init(&b, (size_t)64 << 20);
    CHECK(shg_bvh_write(r, shg_skeleton_default(), 7, &b) == SHG_OK, "write");
    shg_bvh *bv = NULL;
    shg_err e;
    shg_err_clear(&e);
    CHECK(shg_bvh_parse(b.data, b.len, &bv, &e) == SHG_OK, "parse: %s", e.msg);
    if (bv) {
        CHECK(bv->njoints == 1 + 15 + 5, "joints %d", bv->njoints);
        CHECK(bv->ncols == 6 + 45, "columns %d", bv->ncols);
        CHECK_NEAR(bv->frame_time, 1.0 / 30, 1e-8);
        /* offsets come back */
        int j = shg_bvh_find(bv, "index_pip");
        CHECK(j >= 0, "index_pip present");
        if (j >= 0)
            CHECK_NEAR(bv->joint[j].offset[1], shg_skeleton_default()->joint_offset[4][1], 1e-6);
        shg_recording *back = NULL;
        CHECK(shg_bvh_to_recording(bv, &back, &e) == SHG_OK, "map: %s", e.msg);
        if (back) {
            CHECK(back->nframes == r->nframes, "frames %d vs %d", back->nframes, r->nframes);
            CHECK_NEAR(back->fps, 30, 1e-6);
            double maxerr = 0;
            for (size_t i = 0; i < (size_t)r->nframes * SHG_NCHAN; i++) {
                double d = fabs(back->frames[i] - r->frames[i]);
                maxerr = d > maxerr ? d : maxerr;
            }
            CHECK(maxerr <= 1e-6, "round trip error %g > 1e-6", maxerr);
        }
        shg_recording_free(back);
    }
    shg_bvh_free(bv);
    shg_dbuf_clear(&b);
    shg_recording_free(r);
}

static const char *good_head = "HIERARCHY\nROOT a\n{\n  OFFSET 0 0 0\n"
                               "  CHANNELS 3 Zrotation Xrotation Yrotation\n"
                               "  End Site\n  {\n    OFFSET 0 1 0\n  }\n}\n";

static void test_minimal_and_foreign_order(void)
{
    char text[1024];
    snprintf(text, sizeof text, "%sMOTION\nFrames: 2\nFrame Time: 0.02\n1 2 3\n\n4 5 6\n",
             good_head);
    shg_bvh *b = NULL;
    shg_err e;
    shg_err_clear(&e);
    CHECK(shg_bvh_parse(text, strlen(text), &b, &e) == SHG_OK, "parse: %s", e.msg);
    if (b) {
        CHECK(b->nframes == 2 && b->ncols == 3, "shape");
        CHECK_NEAR(b->data[5], 6, 0);
        shg_recording *r = NULL;
        CHECK(shg_bvh_to_recording(b, &r, &e) == SHG_ENOTFOUND, "not the hand hierarchy");
        CHECK(strstr(e.msg, "thumb_cmc") != NULL, "message names the missing joint: %s", e.msg);
    }
    shg_bvh_free(b);
}

static void test_malformed(void)
{
    static const struct {
        const char *text;
        int line;
        const char *msg;
    } cases[] = {
        {"", 1, "HIERARCHY"},
        {"HIERARCHY\nJOINT a\n", 2, "ROOT"},
        {"HIERARCHY\nROOT a\n{\n  OFFSET 0 0\n}\n", 5, "three numbers"},
        {"HIERARCHY\nROOT a\n{\n  OFFSET 0 0 0\n  CHANNELS 4 Xrotation\n}\n", 5, "3 or 6"},
        {"HIERARCHY\nROOT a\n{\n  OFFSET 0 0 0\n  CHANNELS 3 Zrotation Xrotation Wrotation\n}\n",
         5, "Wrotation"},
        {"HIERARCHY\nROOT a\n{\n  OFFSET 0 0 0\n  CHANNELS 3 Zrotation Xrotation Yrotation\n",
         6, "end of file"},
        {"HIERARCHY\nROOT a\n{\n OFFSET 0 0 0\n CHANNELS 3 Zrotation Xrotation Yrotation\n}\n"
         "MOTION\nFrames: 2\nFrame Time: 0.1\n1 2 3\n4 5\n",
         11, "has 2 values"},
        {"HIERARCHY\nROOT a\n{\n OFFSET 0 0 0\n CHANNELS 3 Zrotation Xrotation Yrotation\n}\n"
         "MOTION\nFrames: 3\nFrame Time: 0.1\n1 2 3\n4 5 6\n",
         12, "ends after 2 frames"},
        {"HIERARCHY\nROOT a\n{\n OFFSET 0 0 0\n CHANNELS 3 Zrotation Xrotation Yrotation\n}\n"
         "MOTION\nFrames: 1\nFrame Time: 0.1\n1 x 3\n",
         10, "'x' is not a number"},
        {"HIERARCHY\nROOT a\n{\n OFFSET 0 0 0\n CHANNELS 3 Zrotation Xrotation Yrotation\n}\n"
         "MOTION\nFrames: -1\n",
         8, "Frames"},
        {"HIERARCHY\nROOT a\n{\n OFFSET 0 0 0\n CHANNELS 3 Zrotation Xrotation Yrotation\n}\n"
         "MOTION\nFrames: 1\nFrame Time: 0\n1 2 3\n",
         9, "Frame Time"},
    };
    for (size_t i = 0; i < sizeof cases / sizeof cases[0]; i++) {
        shg_bvh *b = NULL;
        shg_err e;
        shg_err_clear(&e);
        shg_status st = shg_bvh_parse(cases[i].text, strlen(cases[i].text), &b, &e);
        CHECK(st == SHG_EPARSE, "case %zu: status %d", i, st);
        CHECK(b == NULL, "case %zu: no result on error", i);
        CHECK(e.line == cases[i].line, "case %zu: line %d, expected %d (%s)", i, e.line,
              cases[i].line, e.msg);
        CHECK(strstr(e.msg, cases[i].msg) != NULL, "case %zu: message '%s' lacks '%s'", i, e.msg,
              cases[i].msg);
        shg_bvh_free(b);
    }
}

static void test_deep_hierarchy_capped(void)
{
    /* 100 nested joints: over the depth cap, an error and not a stack overflow */
    shg_dbuf d;
    shg_dbuf_init(&d, 1 << 20);
    shg_dbuf_puts(&d, "HIERARCHY\nROOT r\n{\nOFFSET 0 0 0\nCHANNELS 3 Zrotation Xrotation Yrotation\n");
    for (int i = 0; i < 100; i++)
        shg_dbuf_printf(&d, "JOINT j%d\n{\nOFFSET 0 0 0\nCHANNELS 3 Zrotation Xrotation Yrotation\n", i);
    shg_bvh *b = NULL;
    shg_err e;
    shg_err_clear(&e);
    CHECK(shg_bvh_parse(d.data, d.len, &b, &e) == SHG_EPARSE, "deep file refused");
    CHECK(strstr(e.msg, "deeper") != NULL, "message: %s", e.msg);
    shg_dbuf_clear(&d);
}

static const char *real_dir(void)
{
    static const char *const cands[] = {"../shared/data/real/rosemotion_bvh",
                                        "../../shared/data/real/rosemotion_bvh"};
    struct stat sb;
    for (size_t i = 0; i < 2; i++)
        if (stat(cands[i], &sb) == 0)
            return cands[i];
    return NULL;
}

static void test_real_files(void)
{
    const char *dir = real_dir();
    if (!dir) {
        CHECK_SKIP("../shared/data/real not present");
        return;
    }
    static const char *const good[] = {"RobinR0217_10_2018_09_10_20.bvh", "test_output.bvh",
                                       "test_c3d_output.bvh"};
    char path[512];
    for (int i = 0; i < 3; i++) {
        snprintf(path, sizeof path, "%s/%s", dir, good[i]);
        shg_bvh *b = NULL;
        shg_err e;
        shg_err_clear(&e);
        CHECK(shg_bvh_load(path, &b, &e) == SHG_OK, "%s: %s", good[i], e.msg);
        if (b)
            CHECK(b->nframes > 100 && b->njoints > 15, "%s: %d frames %d joints", good[i],
                  b->nframes, b->njoints);
        shg_bvh_free(b);
    }
    snprintf(path, sizeof path, "%s/brekel01.bvh", dir);
    shg_bvh *b = NULL;
    shg_err e;
    shg_err_clear(&e);
    CHECK(shg_bvh_load(path, &b, &e) == SHG_EPARSE, "brekel01.bvh must be refused");
    CHECK(e.line > 200, "error names a motion line: %d (%s)", e.line, e.msg);
    CHECK(strstr(e.msg, "brekel01.bvh:") != NULL, "message names the file: %s", e.msg);
    shg_bvh_free(b);
}

CHECK_MAIN("bvh", T(test_round_trip), T(test_minimal_and_foreign_order), T(test_malformed),
           T(test_deep_hierarchy_capped), T(test_real_files))
