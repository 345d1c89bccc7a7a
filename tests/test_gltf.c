/* test_gltf.c - the GLB writer: a decoder written here (jansson for the
 * JSON chunk, the accessors read by hand) plays the file's animation back
 * and must put every joint and fingertip where core/hand.c's forward
 * kinematics of the Euler angles puts it, to 0.01 mm; the container, the
 * skin and the frame times are what glTF 2.0 says.  The Khronos validator
 * and Blender check the same files in tests/test_gltf.sh. */
#include <jansson.h>

#include "check.h"
#include "gltf.h"
#include "output.h"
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

static void mm3(const double a[9], const double b[9], double o[9])
{
    double r[9];
    for (int i = 0; i < 3; i++)
        for (int j = 0; j < 3; j++)
            r[3 * i + j] = a[3 * i] * b[j] + a[3 * i + 1] * b[3 + j] + a[3 * i + 2] * b[6 + j];
    memcpy(o, r, sizeof r);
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
    /* breadth-first from the wrist */
    int queue[64], parent[64], head = 0, tail = 0;
    queue[tail++] = 0;
    parent[0] = -1;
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
            mm3(pr, lr, rot[i]);
        }
        json_t *kids = json_object_get(nd, "children");
        for (size_t k = 0; k < json_array_size(kids); k++) {
            int c = (int)json_integer_value(json_array_get(kids, k));
            parent[c] = i;
            queue[tail++] = c;
        }
    }
}

static void test_animation_is_the_fk(void)
{
    shg_model *m = util_train_default(NULL);
    CHECK(m != NULL, "model");
    if (!m)
        return;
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
    shg_dbuf_free(&b);
    shg_synth_result_free(r);
    shg_synth_ws_free(ws);
    shg_model_free(m);
}

static void test_quaternion(void)
{
    /* against the rotation matrix of hand.c */
    double worst = 0;
    for (int z = -90; z <= 90; z += 30)
        for (int x = -60; x <= 120; x += 30)
            for (int y = -45; y <= 45; y += 45) {
                double q[4], a[9], b[9];
                shg_quat_zxy(z, x, y, q);
                quat_mat(q, a);
                shg_rot_zxy(z, x, y, b);
                for (int k = 0; k < 9; k++)
                    worst = fmax(worst, fabs(a[k] - b[k]));
            }
    CHECK(worst < 1e-12, "quaternion = Rz Rx Ry (%.2g)", worst);
}

CHECK_MAIN("gltf", T(test_quaternion), T(test_animation_is_the_fk))
