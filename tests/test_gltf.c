/* test_gltf.c - the GLB writer: a decoder written here (jansson for the
 * JSON chunk, the accessors read by hand) plays the file's animation back
 * and must put every joint and fingertip where core/hand.c's forward
 * kinematics of the Euler angles puts it, to 0.01 mm; the container, the
 * skin and the frame times are what glTF 2.0 says.  The Khronos validator
 * and Blender check the same files in tests/test_gltf.sh. */
#include <jansson.h>

#include "bvh.h"
#include "check.h"
#include "gltf.h"
#include "output.h"
#include "rig.h"
#include "synth.h"
#include "train_util.h"

static uint32_t rd32(const unsigned char *p)
{
    return (uint32_t)p[0] | (uint32_t)p[1] << 8 | (uint32_t)p[2] << 16 | (uint32_t)p[3] << 24;
}

typedef struct {
    json_t *doc;
    const unsigned char *bin;
    size_t binlen;
} glb;

static int glb_open(const unsigned char *d, size_t n, glb *g)
{
    memset(g, 0, sizeof *g);
    if (n < 28 || rd32(d) != 0x46546C67u || rd32(d + 4) != 2 || rd32(d + 8) != n)
        return 0;
    size_t jl = rd32(d + 12);
    if (rd32(d + 16) != 0x4E4F534Au || jl % 4 || 20 + jl + 8 > n)
        return 0;
    g->doc = json_loadb((const char *)d + 20, jl, 0, NULL);
    const unsigned char *b = d + 20 + jl;
    g->binlen = rd32(b);
    if (rd32(b + 4) != 0x004E4942u || 20 + jl + 8 + g->binlen != n)
        return 0;
    g->bin = b + 8;
    return g->doc != NULL;
}

/* float k of accessor a */
static float acc_f(const glb *g, int a, size_t k)
{
    json_t *acc = json_array_get(json_object_get(g->doc, "accessors"), (size_t)a);
    int bv = (int)json_integer_value(json_object_get(acc, "bufferView"));
    json_t *v = json_array_get(json_object_get(g->doc, "bufferViews"), (size_t)bv);
    size_t off = (size_t)json_integer_value(json_object_get(v, "byteOffset")) +
                 (size_t)json_integer_value(json_object_get(acc, "byteOffset"));
    float f;
    memcpy(&f, g->bin + off + 4 * k, 4);
    return f;
}

static void quat_mat(const double q[4], double m[9])
{
    double x = q[0], y = q[1], z = q[2], w = q[3];
    m[0] = 1 - 2 * (y * y + z * z), m[1] = 2 * (x * y - z * w), m[2] = 2 * (x * z + y * w);
    m[3] = 2 * (x * y + z * w), m[4] = 1 - 2 * (x * x + z * z), m[5] = 2 * (y * z - x * w);
    m[6] = 2 * (x * z - y * w), m[7] = 2 * (y * z + x * w), m[8] = 1 - 2 * (x * x + y * y);
}

/* Play frame t: world positions (mm) of every node, walking the hierarchy
 * from node 0 (the wrist) with the animation's rotation at key t. */
static void play(const glb *g, int t, double pos[64][3])
{
    json_t *nodes = json_object_get(g->doc, "nodes");
    size_t nn = json_array_size(nodes);
    double rot[64][9], q[64][4];
    for (size_t i = 0; i < nn; i++) {
        json_t *r = json_object_get(json_array_get(nodes, i), "rotation");
        for (int k = 0; k < 4; k++)
            q[i][k] = r ? json_real_value(json_array_get(r, (size_t)k)) : (k == 3);
    }
    json_t *an = json_array_get(json_object_get(g->doc, "animations"), 0);
    json_t *ch = json_object_get(an, "channels"), *sm = json_object_get(an, "samplers");
    for (size_t c = 0; c < json_array_size(ch); c++) {
        json_t *cj = json_array_get(ch, c);
        int node = (int)json_integer_value(json_object_get(json_object_get(cj, "target"), "node"));
        json_t *s = json_array_get(sm, (size_t)json_integer_value(json_object_get(cj, "sampler")));
        int out = (int)json_integer_value(json_object_get(s, "output"));
        for (int k = 0; k < 4; k++)
            q[node][k] = acc_f(g, out, (size_t)t * 4 + (size_t)k);
    }
    /* breadth-first from the scene's roots */
    int queue[64], parent[64], head = 0, tail = 0;
    json_t *roots = json_object_get(json_array_get(json_object_get(g->doc, "scenes"), 0), "nodes");
    for (size_t k = 0; k < json_array_size(roots); k++) {
        int r = (int)json_integer_value(json_array_get(roots, k));
        queue[tail++] = r;
        parent[r] = -1;
    }
    while (head < tail) {
        int i = queue[head++];
        json_t *nd = json_array_get(nodes, (size_t)i), *tr = json_object_get(nd, "translation");
        double tl[3] = {0, 0, 0}, lr[9];
        for (int k = 0; k < 3 && tr; k++)
            tl[k] = json_real_value(json_array_get(tr, (size_t)k)) * 1000;
        quat_mat(q[i], lr);
        if (parent[i] < 0) {
            memcpy(pos[i], tl, sizeof tl);
            memcpy(rot[i], lr, sizeof lr);
        } else {
            const double *pr = rot[parent[i]];
            for (int k = 0; k < 3; k++)
                pos[i][k] = pos[parent[i]][k] + pr[3 * k] * tl[0] + pr[3 * k + 1] * tl[1] +
                            pr[3 * k + 2] * tl[2];
            shg_mat3_mul(pr, lr, rot[i]);
        }
        json_t *kids = json_object_get(nd, "children");
        for (size_t k = 0; k < json_array_size(kids); k++) {
            int c = (int)json_integer_value(json_array_get(kids, k));
            parent[c] = i;
            queue[tail++] = c;
        }
    }
}

/* The animation's extras hold each hand's frames and segments as the
 * result says (the viewer's timeline reads them). */
static int marks_match(const glb *g, int h, const char *side, const shg_synth_result *r)
{
    json_t *an = json_array_get(json_object_get(g->doc, "animations"), 0);
    json_t *ex = json_object_get(an, "extras");
    json_t *hand = json_array_get(json_object_get(ex, "hands"), (size_t)h);
    json_t *segs = json_object_get(hand, "segments");
    const char *sd = json_string_value(json_object_get(hand, "side"));
    if (json_number_value(json_object_get(ex, "fps")) != r->fps || !sd || strcmp(sd, side) ||
        json_integer_value(json_object_get(hand, "frames")) != r->nframes ||
        json_array_size(segs) != (size_t)r->nseg)
        return 0;
    for (int k = 0; k < r->nseg; k++) {
        json_t *s = json_array_get(segs, (size_t)k);
        const char *l = json_string_value(json_object_get(s, "label"));
        if (!l || strcmp(l, r->seg[k].label) ||
            json_integer_value(json_object_get(s, "first")) != r->seg[k].first ||
            json_integer_value(json_object_get(s, "last")) != r->seg[k].last)
            return 0;
    }
    return 1;
}

static void test_animation_is_the_fk(void)
{
    shg_model *m = util_train_default(NULL);
    CHECK_NEED(m, "the default model (util_train_default)");
    shg_synth_ws *ws = NULL;
    shg_synth_ws_new(&ws);
    shg_synth_label *l = NULL;
    int n = 0;
    shg_err e;
    shg_synth_opts o;
    shg_synth_default_opts(&o);
    o.variation = 1; /* every joint moves a little */
    o.seed = 3;
    shg_synth_result *r = NULL;
    shg_labels_parse("g 1 c 3 4 p", 100, &l, &n, &e);
    CHECK(shg_synthesize(m, l, n, &o, ws, &r, &e) == SHG_OK, "%s", e.msg);
    free(l);
    if (!r)
        return;
    shg_dbuf b;
    shg_dbuf_init(&b, (size_t)1 << 28);
    CHECK(shg_result_write(r, "v", SHG_FMT_GLB, 0, &b) == SHG_OK, "GLB written");
    glb g;
    CHECK(glb_open((const unsigned char *)b.data, b.len, &g), "a GLB container: header, JSON, BIN");
    if (g.doc) {
        json_t *nodes = json_object_get(g.doc, "nodes");
        CHECK(json_array_size(nodes) == 22, "22 nodes: wrist, 15 joints, 5 tips, the mesh");
        json_t *skin = json_array_get(json_object_get(g.doc, "skins"), 0);
        CHECK(json_array_size(json_object_get(skin, "joints")) == 21, "21 skin joints");
        json_t *an = json_array_get(json_object_get(g.doc, "animations"), 0);
        CHECK(json_array_size(json_object_get(an, "channels")) == 15, "15 rotation channels");
        CHECK(marks_match(&g, 0, "right", r), "extras: fps, frames and the 6 segments");
        /* frame times t / fps */
        int tin = (int)json_integer_value(
            json_object_get(json_array_get(json_object_get(an, "samplers"), 0), "input"));
        double terr = 0;
        for (int t = 0; t < r->nframes; t++)
            terr = fmax(terr, fabs(acc_f(&g, tin, (size_t)t) - t / r->fps));
        CHECK(terr < 1e-5, "frame times t / fps (%.2g s)", terr);
        double worst = 0;
        for (int t = 0; t < r->nframes; t++) {
            double gp[64][3], fk[SHG_NPOINTS][3];
            play(&g, t, gp);
            shg_fk(shg_skeleton_default(), r->angles + (size_t)t * SHG_NCHAN, fk, NULL);
            for (int j = 0; j < SHG_NJOINTS; j++)
                for (int k = 0; k < 3; k++)
                    worst = fmax(worst, fabs(gp[1 + j][k] - fk[shg_point_of_joint(j)][k]));
            for (int f = 0; f < SHG_NFINGERS; f++)
                for (int k = 0; k < 3; k++)
                    worst = fmax(worst, fabs(gp[16 + f][k] - fk[shg_point_of_tip(f)][k]));
        }
        CHECK(worst < 0.01, "joints and fingertips as the FK of the angles: %.4f mm over %d frames",
              worst, r->nframes);
        printf("  %d frames: largest joint/fingertip difference to the FK %.5f mm\n", r->nframes,
               worst);
        json_decref(g.doc);
    }
    shg_dbuf_clear(&b);
    shg_synth_result_free(r);
    shg_synth_ws_free(ws);
    shg_model_free(m);
}

static void test_quaternion(void)
{
    /* shigusa's own rig, right hand: the quaternion of the rotation matrix
     * of hand.c */
    shg_rig own;
    shg_rig_default(&own);
    double worst = 0;
    for (int z = -90; z <= 90; z += 30)
        for (int x = -60; x <= 120; x += 30)
            for (int y = -45; y <= 45; y += 45) {
                double q[4], a[9], b[9], zxy[3] = {z, x, y};
                shg_rig_joint(&own, SHG_HAND_RIGHT, zxy, q, NULL);
                quat_mat(q, a);
                shg_rot_zxy(z, x, y, b);
                for (int k = 0; k < 9; k++)
                    worst = fmax(worst, fabs(a[k] - b[k]));
            }
    CHECK(worst < 1e-12, "quaternion = Rz Rx Ry (%.2g)", worst);
}

static shg_synth_result *result_of(shg_model *m, const char *text)
{
    shg_synth_ws *ws = NULL;
    shg_synth_ws_new(&ws);
    shg_synth_label *l = NULL;
    int n = 0;
    shg_err e;
    shg_synth_opts o;
    shg_synth_default_opts(&o);
    o.variation = 1;
    o.seed = 11;
    shg_synth_result *r = NULL;
    if (!shg_labels_parse(text, 100, &l, &n, &e))
        shg_synthesize(m, l, n, &o, ws, &r, &e);
    free(l);
    shg_synth_ws_free(ws);
    return r;
}

/* Largest distance (mm) between the points a GLB plays and the FK of the
 * angles turned into the rig's axes (the mirror first for a left hand). */
static double glb_vs_fk(const shg_synth_result *r, const shg_rig *rig, int hand, const glb *g)
{
    double worst = 0;
    for (int t = 0; t < r->nframes; t += 7) {
        double gp[64][3], fk[SHG_NPOINTS][3];
        play(g, t, gp);
        shg_fk(shg_skeleton_default(), r->angles + (size_t)t * SHG_NCHAN, fk, NULL);
        for (int p = 1; p < SHG_NPOINTS; p++) {
            int f = (p - 1) / 4, k = (p - 1) % 4, node = k == 3 ? 16 + f : 1 + 3 * f + k;
            double want[3];
            shg_rig_vector(rig, hand, fk[p], want);
            for (int c = 0; c < 3; c++)
                worst = fmax(worst, fabs(gp[node][c] - want[c]));
        }
    }
    return worst;
}

/* Every shipped rig: complete, and its GLB (both hands) is the same motion
 * in its axes; the left hand is the right one mirrored; the BVH of each
 * rig, read back and posed by its own channels, is the same motion too. */
static void test_rigs_and_hands(void)
{
    shg_model *m = util_train_default(NULL);
    CHECK_NEED(m, "the default model (util_train_default)");
    shg_synth_result *r = result_of(m, "g 1 c 3 4 p");
    CHECK(r != NULL, "synthesis");
    static const char *const rigs[6] = {"shigusa", "vrm", "vrm0", "mixamo", "unity", "webxr"};
    for (int i = 0; r && i < 6; i++) {
        char path[128];
        snprintf(path, sizeof path, "config/rigs/%s.rig", rigs[i]);
        shg_rig rig;
        shg_err e;
        shg_err_clear(&e);
        CHECK(shg_rig_load(path, &rig, &e) == SHG_OK, "%s: %s", path, e.msg);
        /* every joint has a bone (tips may be '-') */
        int joints = 0;
        for (int j = 0; j < SHG_NJOINTS; j++)
            joints +=
                rig.bone[0][shg_point_of_joint(j)][0] && rig.bone[1][shg_point_of_joint(j)][0];
        CHECK(joints == SHG_NJOINTS && rig.bone[0][0][0], "%s: the wrist and all 15 joints mapped",
              rigs[i]);
        for (int hand = 0; hand < 2; hand++) {
            shg_output_opts oo;
            shg_output_default(&oo);
            oo.rig = &rig;
            oo.hand = hand;
            shg_dbuf b;
            shg_dbuf_init(&b, (size_t)1 << 28);
            CHECK(shg_result_write_ex(r, "v", SHG_FMT_GLB, 0, &oo, &b) == SHG_OK, "GLB");
            glb g;
            if (glb_open((const unsigned char *)b.data, b.len, &g)) {
                double d = glb_vs_fk(r, &rig, hand, &g);
                CHECK(d < 0.01, "%s %s: the GLB plays the FK in the rig's axes (%.4f mm)", rigs[i],
                      hand ? "left" : "right", d);
                const char *nm = json_string_value(
                    json_object_get(json_array_get(json_object_get(g.doc, "nodes"), 5), "name"));
                char nb[SHG_RIG_NAME_MAX];
                CHECK(nm && !strcmp(nm, shg_rig_bone(&rig, hand, shg_point_of_joint(4), nb)),
                      "%s: node names are the rig's (%s)", rigs[i], nm ? nm : "?");
                json_decref(g.doc);
            }
            shg_dbuf_clear(&b);
            /* BVH in centimetres, read back and posed by its own channels */
            oo.bvh_scale = 0.1;
            shg_dbuf_init(&b, (size_t)1 << 28);
            shg_result_write_ex(r, "v", SHG_FMT_BVH, 6, &oo, &b);
            shg_bvh *bv = NULL;
            double worst = 1e9;
            if (shg_bvh_parse(b.data, b.len, &bv, &e) == SHG_OK) {
                worst = 0;
                for (int t = 0; t < r->nframes; t += 11) {
                    double pos[SHG_BVH_MAX_JOINTS][3], rot[SHG_BVH_MAX_JOINTS][9],
                        fk[SHG_NPOINTS][3];
                    shg_fk(shg_skeleton_default(), r->angles + (size_t)t * SHG_NCHAN, fk, NULL);
                    int pt = 0;
                    for (int k = 0; k < bv->njoints; k++) {
                        const shg_bvh_joint *J = &bv->joint[k];
                        double ang[3] = {0, 0, 0}, R[9], lr[9];
                        for (int c = 0; c < J->nch; c++) {
                            double v = bv->data[(size_t)t * (size_t)bv->ncols +
                                                (size_t)(J->first_col + c)];
                            if (J->ch[c] == SHG_BVH_ZROT)
                                ang[0] = v;
                            if (J->ch[c] == SHG_BVH_XROT)
                                ang[1] = v;
                            if (J->ch[c] == SHG_BVH_YROT)
                                ang[2] = v;
                        }
                        shg_rot_zxy(ang[0], ang[1], ang[2], lr);
                        if (J->parent < 0) {
                            memcpy(pos[k], J->offset, sizeof pos[k]);
                            memcpy(rot[k], lr, sizeof lr);
                        } else {
                            const double *pr = rot[J->parent];
                            for (int c = 0; c < 3; c++)
                                pos[k][c] = pos[J->parent][c] + pr[3 * c] * J->offset[0] +
                                            pr[3 * c + 1] * J->offset[1] +
                                            pr[3 * c + 2] * J->offset[2];
                            shg_mat3_mul(pr, lr, R);
                            memcpy(rot[k], R, sizeof R);
                        }
                        /* file order: wrist, then per finger 3 joints and the end site */
                        double want[3];
                        shg_rig_vector(&rig, hand, fk[pt], want);
                        for (int c = 0; c < 3; c++)
                            worst = fmax(worst, fabs(pos[k][c] - 0.1 * want[c]));
                        pt++;
                    }
                }
                shg_bvh_free(bv);
            }
            CHECK(worst < 0.001, "%s %s: the BVH (cm) posed by its channels is the FK (%.5f cm)",
                  rigs[i], hand ? "left" : "right", worst);
            shg_dbuf_clear(&b);
        }
    }
    /* the left hand is the right one mirrored through its sagittal plane */
    shg_rig own;
    shg_rig_default(&own);
    double worst = 0;
    for (int t = 0; r && t < r->nframes; t += 5) {
        double fk[SHG_NPOINTS][3], a[3], b2[3];
        shg_fk(shg_skeleton_default(), r->angles + (size_t)t * SHG_NCHAN, fk, NULL);
        for (int p = 0; p < SHG_NPOINTS; p++) {
            shg_rig_vector(&own, SHG_HAND_RIGHT, fk[p], a);
            shg_rig_vector(&own, SHG_HAND_LEFT, fk[p], b2);
            worst = fmax(worst, fabs(a[0] + b2[0]) + fabs(a[1] - b2[1]) + fabs(a[2] - b2[2]));
        }
    }
    CHECK(worst < 1e-9, "left = right mirrored (x -> -x)");
    shg_synth_result_free(r);
    shg_model_free(m);
}

/* The quaternion stream poses the hand as the FK does. */
static void test_quat_stream(void)
{
    shg_model *m = util_train_default(NULL);
    CHECK_NEED(m, "the default model (util_train_default)");
    shg_synth_result *r = result_of(m, "c 3 p");
    shg_output_opts oo;
    shg_output_default(&oo);
    shg_dbuf b;
    shg_dbuf_init(&b, (size_t)1 << 26);
    CHECK(r && shg_result_write_ex(r, "v", SHG_FMT_QUAT_F32, 0, &oo, &b) == SHG_OK, "quat-f32");
    CHECK(r && b.len == (size_t)r->nframes * SHG_NJOINTS * 16, "15 x 4 float32 a frame");
    double worst = 0;
    for (int t = 0; r && t < r->nframes && b.len == (size_t)r->nframes * SHG_NJOINTS * 16; t++)
        for (int j = 0; j < SHG_NJOINTS; j++) {
            float f[4];
            memcpy(f, b.data + ((size_t)t * SHG_NJOINTS + (size_t)j) * 16, 16);
            double q[4] = {f[0], f[1], f[2], f[3]}, a[9], e[9];
            quat_mat(q, a);
            const double *z = r->angles + (size_t)t * SHG_NCHAN + (size_t)(3 * j);
            shg_rot_zxy(z[0], z[1], z[2], e);
            for (int k = 0; k < 9; k++)
                worst = fmax(worst, fabs(a[k] - e[k]));
        }
    CHECK(worst < 1e-6, "each quaternion is its joint's rotation (%.2g)", worst);
    shg_dbuf_clear(&b);
    shg_dbuf_init(&b, (size_t)1 << 26);
    shg_result_write_ex(r, "v", SHG_FMT_QUAT, 6, &oo, &b);
    json_t *j = json_loadb(b.data, b.len, 0, NULL);
    CHECK(j && json_array_size(json_object_get(j, "joints")) == 15 &&
              json_array_size(json_object_get(j, "quaternions")) == (size_t)r->nframes &&
              json_array_size(json_array_get(json_object_get(j, "quaternions"), 0)) == 60,
          "quat JSON: 15 joints, 60 numbers a frame");
    json_decref(j);
    shg_dbuf_clear(&b);
    shg_synth_result_free(r);
    shg_model_free(m);
}

/* Both hands in one file: each plays its own labels, the right one 0.1 m to
 * -X and the left one to +X, the left mirrored. */
static void test_both_hands(void)
{
    shg_model *m = util_train_default(NULL);
    CHECK_NEED(m, "the default model (util_train_default)");
    shg_synth_result *r = result_of(m, "g 1 c"), *l = result_of(m, "p 4 4 3");
    shg_output_opts oo;
    shg_output_default(&oo);
    shg_rig rig;
    shg_err e;
    CHECK(shg_rig_load("config/rigs/mixamo.rig", &rig, &e) == SHG_OK, "%s", e.msg);
    oo.rig = &rig;
    shg_dbuf b;
    shg_dbuf_init(&b, (size_t)1 << 28);
    CHECK(r && l && shg_result_write_both(r, l, SHG_FMT_GLB, &oo, &b) == SHG_OK, "two hands");
    CHECK(shg_result_write_both(r, l, SHG_FMT_BVH, &oo, &b) == SHG_EINVAL, "glb only");
    glb g;
    if (r && l && glb_open((const unsigned char *)b.data, b.len, &g)) {
        CHECK(json_array_size(json_object_get(g.doc, "nodes")) == 44 &&
                  json_array_size(json_object_get(g.doc, "skins")) == 2,
              "44 nodes, 2 skins");
        CHECK(marks_match(&g, 0, "right", r) && marks_match(&g, 1, "left", l),
              "extras: each hand's frames and segments");
        double worst = 0;
        int T = r->nframes < l->nframes ? r->nframes : l->nframes;
        for (int t = 0; t < T; t += 5) {
            double gp[64][3];
            play(&g, t, gp);
            for (int h = 0; h < 2; h++) {
                const shg_synth_result *x = h ? l : r;
                double fk[SHG_NPOINTS][3];
                shg_fk(shg_skeleton_default(), x->angles + (size_t)t * SHG_NCHAN, fk, NULL);
                for (int p = 1; p < SHG_NPOINTS; p++) {
                    int f = (p - 1) / 4, k = (p - 1) % 4;
                    int node = h * 22 + (k == 3 ? 16 + f : 1 + 3 * f + k);
                    double want[3];
                    shg_rig_vector(&rig, h, fk[p], want);
                    want[0] += h ? 100 : -100;
                    for (int c = 0; c < 3; c++)
                        worst = fmax(worst, fabs(gp[node][c] - want[c]));
                }
            }
        }
        CHECK(worst < 0.01, "both hands play their own FK (%.4f mm)", worst);
        json_decref(g.doc);
    }
    shg_dbuf_clear(&b);
    shg_synth_result_free(r);
    shg_synth_result_free(l);
    shg_model_free(m);
}

CHECK_MAIN("gltf", T(test_quaternion), T(test_animation_is_the_fk), T(test_rigs_and_hands),
           T(test_quat_stream), T(test_both_hands))
