/* gltf.c - the GLB writer (see gltf.h). */
#include "gltf.h"

#include "rig.h"

#include <math.h>
#include <stdint.h>
#include <stdlib.h>
#include <string.h>

/* nodes of hand h: its wrist, joints, tips and mesh, 22 a hand */
#define NPH (2 + SHG_NJOINTS + SHG_NFINGERS)
#define NODE_WRIST(h) ((h) * NPH)
#define NODE_JOINT(h, j) ((h) * NPH + 1 + (j))
#define NODE_TIP(h, f) ((h) * NPH + 1 + SHG_NJOINTS + (f))
#define NODE_MESH(h) ((h) * NPH + 1 + SHG_NJOINTS + SHG_NFINGERS)
/* accessors of hand h: 0 positions, 1 normals, 2 joints, 3 weights,
 * 4 indices, 5 inverse bind matrices, 6 key times, 7.. the 15 rotations */
#define APH (7 + SHG_NJOINTS)
#define VPH 8 /* buffer views a hand, in the same order; 7 holds the rotations */
/* skin joints: 0 the wrist, 1 + j finger joint j, 16 + f fingertip f (end
 * effectors: no vertex is bound to them) */
#define NSKIN (1 + SHG_NJOINTS + SHG_NFINGERS)

/* ---- the mesh ---------------------------------------------------------- */

typedef struct {
    float *pos, *nrm, *wgt;
    unsigned char *jnt;
    uint32_t *idx;
    size_t nv, ni, capv, capi;
    int bad;
} mesh;

static uint32_t vert(mesh *m, const double p[3], const double n[3], int joint)
{
    if (m->nv == m->capv) {
        size_t c = m->capv ? 2 * m->capv : 1024;
        float *a = realloc(m->pos, c * 3 * sizeof *a), *b = a ? realloc(m->nrm, c * 3 * sizeof *b) : NULL,
              *w = b ? realloc(m->wgt, c * 4 * sizeof *w) : NULL;
        if (a)
            m->pos = a;
        if (b)
            m->nrm = b;
        if (w)
            m->wgt = w;
        unsigned char *j = w ? realloc(m->jnt, c * 4) : NULL;
        if (!j) {
            m->bad = 1;
            return 0;
        }
        m->jnt = j;
        m->capv = c;
    }
    size_t i = m->nv++;
    double l = sqrt(n[0] * n[0] + n[1] * n[1] + n[2] * n[2]);
    for (int k = 0; k < 3; k++) {
        m->pos[3 * i + (size_t)k] = (float)(p[k] / 1000.0); /* mm -> m */
        m->nrm[3 * i + (size_t)k] = (float)(n[k] / l);
    }
    m->jnt[4 * i] = (unsigned char)joint;
    m->jnt[4 * i + 1] = m->jnt[4 * i + 2] = m->jnt[4 * i + 3] = 0;
    m->wgt[4 * i] = 1;
    m->wgt[4 * i + 1] = m->wgt[4 * i + 2] = m->wgt[4 * i + 3] = 0;
    return (uint32_t)i;
}

static void tri(mesh *m, uint32_t a, uint32_t b, uint32_t c)
{
    if (m->ni + 3 > m->capi) {
        size_t cp = m->capi ? 2 * m->capi : 4096;
        uint32_t *x = realloc(m->idx, cp * sizeof *x);
        if (!x) {
            m->bad = 1;
            return;
        }
        m->idx = x;
        m->capi = cp;
    }
    m->idx[m->ni++] = a;
    m->idx[m->ni++] = b;
    m->idx[m->ni++] = c;
}

#define SIDES 12
#define CAP 3

/* A capsule from a to b (mm), radius ra at a and rb at b, bound to joint. */
static void capsule(mesh *m, const double a[3], const double b[3], double ra, double rb, int joint)
{
    double u[3] = {b[0] - a[0], b[1] - a[1], b[2] - a[2]};
    double len = sqrt(u[0] * u[0] + u[1] * u[1] + u[2] * u[2]);
    for (int k = 0; k < 3; k++)
        u[k] /= len;
    /* v: perpendicular to u, w = u x v */
    double ref[3] = {fabs(u[0]) < 0.9 ? 1 : 0, fabs(u[0]) < 0.9 ? 0 : 1, 0};
    double v[3] = {ref[1] * u[2] - ref[2] * u[1], ref[2] * u[0] - ref[0] * u[2],
                   ref[0] * u[1] - ref[1] * u[0]};
    double vl = sqrt(v[0] * v[0] + v[1] * v[1] + v[2] * v[2]);
    for (int k = 0; k < 3; k++)
        v[k] /= vl;
    double w[3] = {u[1] * v[2] - u[2] * v[1], u[2] * v[0] - u[0] * v[2], u[0] * v[1] - u[1] * v[0]};
    /* rings: the cap at a from its pole, then the cap at b to its pole */
    uint32_t prev[SIDES], cur[SIDES], pole;
    double p[3], n[3];
    for (int k = 0; k < 3; k++) {
        p[k] = a[k] - u[k] * ra;
        n[k] = -u[k];
    }
    pole = vert(m, p, n, joint);
    int first = 1;
    for (int ring = 0; ring < 2 * CAP; ring++) {
        int at_b = ring >= CAP;
        double phi = at_b ? (M_PI / 2) * (ring - CAP) / CAP : -(M_PI / 2) + (M_PI / 2) * (ring + 1) / CAP;
        double r = at_b ? rb : ra;
        const double *c = at_b ? b : a;
        for (int s = 0; s < SIDES; s++) {
            double th = 2 * M_PI * s / SIDES, cr = cos(th), sr = sin(th);
            for (int k = 0; k < 3; k++) {
                double radial = cr * v[k] + sr * w[k];
                n[k] = cos(phi) * radial + sin(phi) * u[k];
                p[k] = c[k] + r * n[k];
            }
            cur[s] = vert(m, p, n, joint);
        }
        for (int s = 0; s < SIDES; s++) {
            int s1 = (s + 1) % SIDES;
            if (first)
                tri(m, pole, cur[s1], cur[s]);
            else {
                tri(m, prev[s], prev[s1], cur[s1]);
                tri(m, prev[s], cur[s1], cur[s]);
            }
        }
        memcpy(prev, cur, sizeof cur);
        first = 0;
    }
    for (int k = 0; k < 3; k++) {
        p[k] = b[k] + u[k] * rb;
        n[k] = u[k];
    }
    pole = vert(m, p, n, joint);
    for (int s = 0; s < SIDES; s++)
        tri(m, prev[s], prev[(s + 1) % SIDES], pole);
}

/* The palm: a box from the wrist to the finger bases, bound to the wrist. */
static void palm(mesh *m, const double pos[SHG_NPOINTS][3], const shg_rig *rig, int hand,
                 const double origin[3])
{
    double x0 = 1e9, x1 = -1e9, y1 = 1e9;
    for (int f = SHG_INDEX; f <= SHG_LITTLE; f++) {
        const double *q = pos[shg_point_of_joint(3 * f)];
        x0 = fmin(x0, q[0]);
        x1 = fmax(x1, q[0]);
        y1 = fmin(y1, q[1]);
    }
    double lo[3] = {x0 - 9, -12, -13}, hi[3] = {x1 + 9, y1, 13}; /* the hand's own frame */
    /* 6 faces, each 4 vertices with the face normal */
    for (int axis = 0; axis < 3; axis++)
        for (int side = 0; side < 2; side++) {
            int a1 = (axis + 1) % 3, a2 = (axis + 2) % 3;
            double n[3] = {0, 0, 0}, p[3];
            n[axis] = side ? 1 : -1;
            uint32_t v[4];
            for (int c = 0; c < 4; c++) {
                p[axis] = side ? hi[axis] : lo[axis];
                p[a1] = (c == 1 || c == 2) ? hi[a1] : lo[a1];
                p[a2] = (c >= 2) ? hi[a2] : lo[a2];
                double pr[3], nr[3];
                shg_rig_vector(rig, hand, p, pr);
                shg_rig_vector(rig, hand, n, nr);
                for (int k = 0; k < 3; k++)
                    pr[k] += origin[k];
                v[c] = vert(m, pr, nr, 0);
            }
            /* counter-clockwise seen from outside (a mirror turns the order) */
            if (side != (hand == SHG_HAND_LEFT)) {
                tri(m, v[0], v[1], v[2]);
                tri(m, v[0], v[2], v[3]);
            } else {
                tri(m, v[0], v[2], v[1]);
                tri(m, v[0], v[3], v[2]);
            }
        }
}

/* segment radii (mm): proximal, middle, distal phalanx; thumb metacarpal,
 * proximal, distal (docs/avatar.md) */
static const double RADIUS[SHG_NFINGERS][4] = {
    {11.0, 10.0, 9.0, 8.0}, {9.5, 8.5, 7.8, 7.0}, {9.8, 8.8, 8.0, 7.2},
    {9.2, 8.2, 7.6, 6.9},   {8.2, 7.4, 6.8, 6.2}};

/* pos: rest positions in the hand's own frame; rp: in the rig's */
static int build_mesh(mesh *m, const double pos[SHG_NPOINTS][3], const double rp[SHG_NPOINTS][3],
                      const shg_rig *rig, int hand, const double origin[3])
{
    palm(m, pos, rig, hand, origin);
    for (int f = 0; f < SHG_NFINGERS; f++)
        for (int k = 0; k < 3; k++) {
            int j = 3 * f + k;
            int pa = shg_point_of_joint(j), pb = k < 2 ? shg_point_of_joint(j + 1) : shg_point_of_tip(f);
            capsule(m, rp[pa], rp[pb], RADIUS[f][k], RADIUS[f][k + 1], 1 + j);
        }
    return !m->bad;
}

static void mesh_free(mesh *m)
{
    free(m->pos), free(m->nrm), free(m->wgt), free(m->jnt), free(m->idx);
}

/* ---- the file ---------------------------------------------------------- */

static void pad4(shg_dbuf *b, char c)
{
    while (b->len % 4)
        shg_dbuf_add(b, &c, 1);
}

static void put_f32(shg_dbuf *b, double v)
{
    float f = (float)v;
    shg_dbuf_add(b, &f, 4); /* little-endian hosts (x86-64, arm64) */
}

/* a bufferView: its byte range in the BIN chunk */
typedef struct {
    size_t off, len;
} view;

typedef struct {
    view v[VPH];
    size_t nv, ni;
    int wide, T;
    float mn[3], mx[3];
    double tmax;
    double q0[SHG_NJOINTS][4];
} hand_bin;

/* "extras":{"fps":F,"hands":[{"side":..,"frames":T,"segments":[...]}]} */
static void put_extras(shg_dbuf *js, const shg_gltf_hand *hs, int nh)
{
    shg_dbuf_printf(js, "\"extras\":{\"fps\":%.9g,\"hands\":[", hs[0].fps);
    for (int h = 0; h < nh; h++) {
        shg_dbuf_printf(js, "%s{\"side\":\"%s\",\"frames\":%d,\"segments\":[", h ? "," : "",
                        hs[h].side ? "left" : "right", hs[h].T);
        for (int k = 0; k < hs[h].nmarks; k++) {
            shg_dbuf_puts(js, k ? ",{\"label\":" : "{\"label\":");
            shg_json_put_safe_string(js, hs[h].marks[k].label);
            shg_dbuf_printf(js, ",\"first\":%d,\"last\":%d}", hs[h].marks[k].first,
                            hs[h].marks[k].last);
        }
        shg_dbuf_puts(js, "]}");
    }
    shg_dbuf_puts(js, "]}");
}

/* The GLB container of js (the JSON chunk, padded here) and bin onto out;
 * both are cleared. */
static shg_status glb_finish(shg_dbuf *js, shg_dbuf *bin, shg_dbuf *out)
{
    pad4(js, ' ');
    pad4(bin, 0);
    shg_status st = bin->status ? bin->status : js->status;
    if (!st) {
        uint32_t hdr[5] = {0x46546C67u, 2, (uint32_t)(12 + 8 + js->len + 8 + bin->len),
                           (uint32_t)js->len, 0x4E4F534Au};
        uint32_t bh[2] = {(uint32_t)bin->len, 0x004E4942u};
        shg_dbuf_add(out, hdr, sizeof hdr);
        shg_dbuf_add(out, js->data, js->len);
        shg_dbuf_add(out, bh, sizeof bh);
        shg_dbuf_add(out, bin->data, bin->len);
        st = out->status;
    }
    shg_dbuf_clear(bin);
    shg_dbuf_clear(js);
    return st;
}

/* The rotation keys of h's 15 joints, joint after joint (T each, x y z w
 * float32), in the rig's axes for the file's own node tree, each in the
 * hemisphere of the key before so that LINEAR (slerp) takes the short
 * way; q0 (may be NULL) gets each joint's first key. */
static void put_joint_keys(shg_dbuf *bin, const shg_gltf_hand *h, double q0[][4])
{
    for (int j = 0; j < SHG_NJOINTS; j++) {
        double prev[4] = {0, 0, 0, 1};
        for (int t = 0; t < h->T; t++) {
            double q[4];
            shg_rig_local(h->rig, h->side, j, h->angles + (size_t)t * SHG_NCHAN + (size_t)(3 * j),
                          1, q);
            if (q[0] * prev[0] + q[1] * prev[1] + q[2] * prev[2] + q[3] * prev[3] < 0)
                for (int i = 0; i < 4; i++)
                    q[i] = -q[i];
            memcpy(prev, q, sizeof q);
            if (t == 0 && q0)
                memcpy(q0[j], q, sizeof q);
            for (int i = 0; i < 4; i++)
                put_f32(bin, q[i]);
        }
    }
}

/* The binary parts of one hand: mesh, skin, animation keys. */
static shg_status hand_data(const shg_gltf_hand *h, const shg_skeleton *sk, shg_dbuf *bin,
                            hand_bin *hb)
{
    const shg_rig *rig = h->rig;
    double zero[SHG_NCHAN] = {0}, hp[SHG_NPOINTS][3], pos[SHG_NPOINTS][3];
    shg_fk(sk, zero, hp, NULL);
    for (int p = 0; p < SHG_NPOINTS; p++) {
        shg_rig_vector(rig, h->side, hp[p], pos[p]);
        for (int k = 0; k < 3; k++)
            pos[p][k] += h->origin[k];
    }
    mesh m = {0};
    /* the mesh in the rig's axes, moved to the hand's place */
    if (!build_mesh(&m, hp, pos, rig, h->side, h->origin)) {
        mesh_free(&m);
        return SHG_ENOMEM;
    }
    hb->nv = m.nv;
    hb->ni = m.ni;
    hb->wide = m.nv > 65535;
    hb->T = h->T;
    const void *parts[4] = {m.pos, m.nrm, m.jnt, m.wgt};
    size_t sizes[4] = {m.nv * 12, m.nv * 12, m.nv * 4, m.nv * 16};
    for (int k = 0; k < 4; k++) {
        hb->v[k].off = bin->len;
        shg_dbuf_add(bin, parts[k], sizes[k]);
        hb->v[k].len = bin->len - hb->v[k].off;
    }
    hb->v[4].off = bin->len;
    for (size_t i = 0; i < m.ni; i++) {
        if (hb->wide) {
            shg_dbuf_add(bin, &m.idx[i], 4);
        } else {
            uint16_t x = (uint16_t)m.idx[i];
            shg_dbuf_add(bin, &x, 2);
        }
    }
    hb->v[4].len = bin->len - hb->v[4].off;
    pad4(bin, 0);
    for (int k = 0; k < 3; k++) {
        hb->mn[k] = 1e30f;
        hb->mx[k] = -1e30f;
    }
    for (size_t i = 0; i < m.nv; i++)
        for (int k = 0; k < 3; k++) {
            hb->mn[k] = fminf(hb->mn[k], m.pos[3 * i + (size_t)k]);
            hb->mx[k] = fmaxf(hb->mx[k], m.pos[3 * i + (size_t)k]);
        }
    mesh_free(&m);
    /* inverse bind matrices: without rest rotations each is the translation
     * to minus the joint's rest position; with them the inverse of the
     * bone's rest rotation G and position p: [G' | -G' p] (column-major) */
    hb->v[5].off = bin->len;
    for (int k = 0; k < NSKIN; k++) {
        int pt = k == 0 ? 0 : k <= SHG_NJOINTS ? shg_point_of_joint(k - 1)
                                               : shg_point_of_tip(k - 1 - SHG_NJOINTS);
        const double *p = pos[pt];
        double mat[16] = {1, 0, 0, 0, 0, 1, 0, 0, 0, 0, 1, 0, -p[0] / 1000, -p[1] / 1000, -p[2] / 1000, 1};
        if (rig->has_rest[h->side]) {
            double g[4], G[9];
            shg_rig_rest_world(rig, h->side, pt, g);
            shg_quat_mat(g, G);
            for (int i = 0; i < 3; i++) {
                for (int j = 0; j < 3; j++)
                    mat[4 * j + i] = G[3 * j + i]; /* (G')_ij = G_ji, column j */
                mat[12 + i] = -(G[i] * p[0] + G[3 + i] * p[1] + G[6 + i] * p[2]) / 1000;
            }
        }
        for (int i = 0; i < 16; i++)
            put_f32(bin, mat[i]);
    }
    hb->v[5].len = bin->len - hb->v[5].off;
    hb->v[6].off = bin->len;
    for (int t = 0; t < h->T; t++)
        put_f32(bin, t / h->fps);
    hb->v[6].len = bin->len - hb->v[6].off;
    hb->tmax = (float)((h->T - 1) / h->fps);
    hb->v[7].off = bin->len;
    put_joint_keys(bin, h, hb->q0);
    hb->v[7].len = bin->len - hb->v[7].off;
    return bin->status;
}

/* One hand's nodes, numbered from base: the wrist (at: its translation,
 * metres), its 15 joints, its 5 tips, in the rig's names and axes, each
 * translation in its parent's.  The joints' rotations are q0 (each one's
 * first key, so that a viewer that does not play shows the first frame) or,
 * q0 NULL, their rest; the wrist and the tips carry their rest rotation
 * where the rig has rest rotations, or always with always_rest.  lead
 * goes before the first. */
static void put_hand_nodes(shg_dbuf *js, const shg_gltf_hand *H, const shg_skeleton *sk,
                           int base, const char *lead, const double at[3], double q0[][4],
                           int always_rest)
{
    const shg_rig *rig = H->rig;
    int side = H->side, rest = always_rest || rig->has_rest[side];
    char nb[SHG_RIG_NAME_MAX];
    double g[4];
    shg_dbuf_printf(js, "%s{\"name\":\"%s\",\"translation\":[%.9g,%.9g,%.9g],", lead,
                    shg_rig_bone(rig, side, 0, nb), at[0], at[1], at[2]);
    if (rest) { /* the wrist's own axes at rest */
        shg_rig_rest_local(rig, side, 0, g);
        shg_dbuf_printf(js, "\"rotation\":[%.9g,%.9g,%.9g,%.9g],", (float)g[0], (float)g[1],
                        (float)g[2], (float)g[3]);
    }
    shg_dbuf_printf(js, "\"children\":[%d,%d,%d,%d,%d]}", base + 1, base + 4, base + 7, base + 10,
                    base + 13);
    for (int j = 0; j < SHG_NJOINTS; j++) {
        double o[3];
        int p = shg_point_of_joint(j);
        shg_rig_offset(rig, side, p, sk->joint_offset[j], o);
        if (q0)
            memcpy(g, q0[j], sizeof g);
        else
            shg_rig_rest_local(rig, side, p, g);
        int child = j % 3 < 2 ? base + 1 + j + 1 : base + 1 + SHG_NJOINTS + j / 3;
        shg_dbuf_printf(js,
                        ",{\"name\":\"%s\",\"translation\":[%.9g,%.9g,%.9g],"
                        "\"rotation\":[%.9g,%.9g,%.9g,%.9g],\"children\":[%d]}",
                        shg_rig_bone(rig, side, p, nb), o[0] / 1000, o[1] / 1000, o[2] / 1000,
                        (float)g[0], (float)g[1], (float)g[2], (float)g[3], child);
    }
    for (int f = 0; f < SHG_NFINGERS; f++) {
        double o[3];
        int p = shg_point_of_tip(f);
        shg_rig_offset(rig, side, p, sk->tip_offset[f], o);
        shg_dbuf_printf(js, ",{\"name\":\"%s\",\"translation\":[%.9g,%.9g,%.9g]",
                        shg_rig_bone(rig, side, p, nb), o[0] / 1000, o[1] / 1000, o[2] / 1000);
        if (rest) {
            shg_rig_rest_local(rig, side, p, g);
            shg_dbuf_printf(js, ",\"rotation\":[%.9g,%.9g,%.9g,%.9g]", (float)g[0], (float)g[1],
                            (float)g[2], (float)g[3]);
        }
        shg_dbuf_puts(js, "}");
    }
}

/* hands[0..nh) into hs, a hand without a rig given deflt: SHG_EINVAL for
 * no hand or more than two, no frame, no rate, or (vrm_axes) a rig
 * without VRM's rest axes */
static shg_status take_hands(const shg_gltf_hand *hands, int nh, const shg_rig *deflt,
                             int vrm_axes, shg_gltf_hand hs[2])
{
    if (nh < 1 || nh > 2)
        return SHG_EINVAL;
    for (int h = 0; h < nh; h++) {
        hs[h] = hands[h];
        if (!hs[h].rig)
            hs[h].rig = deflt;
        if (hs[h].T < 1 || !(hs[h].fps > 0) || (vrm_axes && !shg_rig_vrm_axes(hs[h].rig)))
            return SHG_EINVAL;
    }
    return SHG_OK;
}

shg_status shg_gltf_write_hands(const shg_gltf_hand *hands, int nh, const shg_skeleton *sk,
                                shg_dbuf *out)
{
    shg_rig own;
    shg_rig_default(&own);
    shg_gltf_hand hs[2];
    if (take_hands(hands, nh, &own, 0, hs))
        return SHG_EINVAL;
    shg_dbuf bin, js;
    shg_dbuf_init(&bin, (size_t)1 << 31);
    shg_dbuf_init(&js, (size_t)1 << 24);
    hand_bin hb[2];
    shg_status st = SHG_OK;
    for (int h = 0; h < nh && !st; h++)
        st = hand_data(&hs[h], sk, &bin, &hb[h]);
    if (st) {
        shg_dbuf_clear(&bin);
        shg_dbuf_clear(&js);
        return st;
    }
    shg_dbuf_puts(&js, "{\"asset\":{\"version\":\"2.0\",\"generator\":\"shigusa\"},\"scene\":0,"
                       "\"scenes\":[{\"name\":\"hands\",\"nodes\":[");
    for (int h = 0; h < nh; h++)
        shg_dbuf_printf(&js, "%s%d,%d", h ? "," : "", NODE_WRIST(h), NODE_MESH(h));
    shg_dbuf_puts(&js, "]}],\"nodes\":[");
    for (int h = 0; h < nh; h++) {
        const shg_gltf_hand *H = &hs[h];
        double at[3] = {H->origin[0] / 1000, H->origin[1] / 1000, H->origin[2] / 1000};
        put_hand_nodes(&js, H, sk, NODE_WRIST(h), h ? "," : "", at, hb[h].q0, 0);
        shg_dbuf_printf(&js, ",{\"name\":\"%s_hand_mesh\",\"mesh\":%d,\"skin\":%d}",
                        H->side ? "left" : "right", h, h);
    }
    shg_dbuf_puts(&js, "],\"meshes\":[");
    for (int h = 0; h < nh; h++)
        shg_dbuf_printf(&js,
                        "%s{\"name\":\"%s_hand\",\"primitives\":[{\"attributes\":{\"POSITION\":%d,"
                        "\"NORMAL\":%d,\"JOINTS_0\":%d,\"WEIGHTS_0\":%d},\"indices\":%d,"
                        "\"material\":0}]}",
                        h ? "," : "", hs[h].side ? "left" : "right", h * APH, h * APH + 1,
                        h * APH + 2, h * APH + 3, h * APH + 4);
    shg_dbuf_puts(&js, "],\"materials\":[{\"name\":\"skin\",\"pbrMetallicRoughness\":{"
                       "\"baseColorFactor\":[0.87,0.70,0.60,1],\"metallicFactor\":0,"
                       "\"roughnessFactor\":0.7}}],\"skins\":[");
    for (int h = 0; h < nh; h++) {
        shg_dbuf_printf(&js, "%s{\"name\":\"%s_hand\",\"inverseBindMatrices\":%d,\"skeleton\":%d,"
                             "\"joints\":[%d",
                        h ? "," : "", hs[h].side ? "left" : "right", h * APH + 5, NODE_WRIST(h),
                        NODE_WRIST(h));
        for (int j = 0; j < SHG_NJOINTS; j++)
            shg_dbuf_printf(&js, ",%d", NODE_JOINT(h, j));
        for (int f = 0; f < SHG_NFINGERS; f++)
            shg_dbuf_printf(&js, ",%d", NODE_TIP(h, f));
        shg_dbuf_puts(&js, "]}");
    }
    shg_dbuf_puts(&js, "],\"animations\":[{\"name\":\"gesture\",\"samplers\":[");
    for (int h = 0; h < nh; h++)
        for (int j = 0; j < SHG_NJOINTS; j++)
            shg_dbuf_printf(&js, "%s{\"input\":%d,\"output\":%d,\"interpolation\":\"LINEAR\"}",
                            h || j ? "," : "", h * APH + 6, h * APH + 7 + j);
    shg_dbuf_puts(&js, "],\"channels\":[");
    for (int h = 0; h < nh; h++)
        for (int j = 0; j < SHG_NJOINTS; j++)
            shg_dbuf_printf(&js, "%s{\"sampler\":%d,\"target\":{\"node\":%d,\"path\":\"rotation\"}}",
                            h || j ? "," : "", h * SHG_NJOINTS + j, NODE_JOINT(h, j));
    shg_dbuf_puts(&js, "],");
    put_extras(&js, hs, nh);
    shg_dbuf_puts(&js, "}],\"bufferViews\":[");
    static const int target[VPH] = {34962, 34962, 34962, 34962, 34963, 0, 0, 0};
    for (int h = 0; h < nh; h++)
        for (int k = 0; k < VPH; k++) {
            shg_dbuf_printf(&js, "%s{\"buffer\":0,\"byteOffset\":%zu,\"byteLength\":%zu",
                            h || k ? "," : "", hb[h].v[k].off, hb[h].v[k].len);
            if (target[k])
                shg_dbuf_printf(&js, ",\"target\":%d", target[k]);
            shg_dbuf_puts(&js, "}");
        }
    shg_dbuf_puts(&js, "],\"accessors\":[");
    for (int h = 0; h < nh; h++) {
        const hand_bin *b = &hb[h];
        int v = h * VPH;
        shg_dbuf_printf(&js,
                        "%s{\"bufferView\":%d,\"componentType\":5126,\"count\":%zu,"
                        "\"type\":\"VEC3\",\"min\":[%.9g,%.9g,%.9g],\"max\":[%.9g,%.9g,%.9g]},"
                        "{\"bufferView\":%d,\"componentType\":5126,\"count\":%zu,\"type\":\"VEC3\"},"
                        "{\"bufferView\":%d,\"componentType\":5121,\"count\":%zu,\"type\":\"VEC4\"},"
                        "{\"bufferView\":%d,\"componentType\":5126,\"count\":%zu,\"type\":\"VEC4\"},"
                        "{\"bufferView\":%d,\"componentType\":%d,\"count\":%zu,\"type\":\"SCALAR\"},"
                        "{\"bufferView\":%d,\"componentType\":5126,\"count\":%d,\"type\":\"MAT4\"},"
                        "{\"bufferView\":%d,\"componentType\":5126,\"count\":%d,\"type\":\"SCALAR\","
                        "\"min\":[0],\"max\":[%.9g]}",
                        h ? "," : "", v, b->nv, b->mn[0], b->mn[1], b->mn[2], b->mx[0], b->mx[1],
                        b->mx[2], v + 1, b->nv, v + 2, b->nv, v + 3, b->nv, v + 4,
                        b->wide ? 5125 : 5123, b->ni, v + 5, NSKIN, v + 6, b->T, b->tmax);
        for (int j = 0; j < SHG_NJOINTS; j++)
            shg_dbuf_printf(&js,
                            ",{\"bufferView\":%d,\"byteOffset\":%zu,\"componentType\":5126,"
                            "\"count\":%d,\"type\":\"VEC4\"}",
                            v + 7, (size_t)j * (size_t)b->T * 16, b->T);
    }
    shg_dbuf_printf(&js, "],\"buffers\":[{\"byteLength\":%zu}]}", bin.len);
    return glb_finish(&js, &bin, out);
}

shg_status shg_vrma_write_hands(const shg_gltf_hand *hands, int nh, const shg_skeleton *sk,
                                shg_dbuf *out)
{
    shg_rig vrm;
    shg_rig_vrm(&vrm);
    shg_gltf_hand hs[2];
    if (take_hands(hands, nh, &vrm, 1, hs))
        return SHG_EINVAL;
    /* nodes: 0 hips, then per hand the wrist, 15 joints, 5 tips */
#define VN_WRIST(h) (1 + (h) * (1 + SHG_NJOINTS + SHG_NFINGERS))
#define VN_JOINT(h, j) (VN_WRIST(h) + 1 + (j))
    shg_dbuf bin, js;
    shg_dbuf_init(&bin, (size_t)1 << 31);
    shg_dbuf_init(&js, (size_t)1 << 24);
    view tv[2], qv[2];
    for (int h = 0; h < nh; h++) {
        const shg_gltf_hand *H = &hs[h];
        tv[h].off = bin.len;
        for (int t = 0; t < H->T; t++)
            put_f32(&bin, t / H->fps);
        tv[h].len = bin.len - tv[h].off;
        qv[h].off = bin.len;
        put_joint_keys(&bin, H, NULL);
        qv[h].len = bin.len - qv[h].off;
    }
    shg_dbuf_puts(&js, "{\"asset\":{\"version\":\"2.0\",\"generator\":\"shigusa\"},"
                       "\"extensionsUsed\":[\"VRMC_vrm_animation\"],\"scene\":0,"
                       "\"scenes\":[{\"name\":\"hands\",\"nodes\":[0]}],\"nodes\":[");
    /* the hips at a T-pose's height, the wrists at its arms' ends */
    shg_dbuf_printf(&js, "{\"name\":\"hips\",\"translation\":[0,0.95,0],\"children\":[%d",
                    VN_WRIST(0));
    if (nh > 1)
        shg_dbuf_printf(&js, ",%d", VN_WRIST(1));
    shg_dbuf_puts(&js, "]}");
    for (int h = 0; h < nh; h++) { /* the wrists at a T-pose's arms' ends */
        double at[3] = {hs[h].side ? 0.7 : -0.7, 0.45, 0};
        put_hand_nodes(&js, &hs[h], sk, VN_WRIST(h), ",", at, NULL, 1);
    }
    shg_dbuf_puts(&js, "],\"animations\":[{\"name\":\"gesture\",\"samplers\":[");
    for (int h = 0; h < nh; h++)
        for (int j = 0; j < SHG_NJOINTS; j++)
            shg_dbuf_printf(&js, "%s{\"input\":%d,\"output\":%d,\"interpolation\":\"LINEAR\"}",
                            h || j ? "," : "", h * (1 + SHG_NJOINTS),
                            h * (1 + SHG_NJOINTS) + 1 + j);
    shg_dbuf_puts(&js, "],\"channels\":[");
    for (int h = 0; h < nh; h++)
        for (int j = 0; j < SHG_NJOINTS; j++)
            shg_dbuf_printf(&js, "%s{\"sampler\":%d,\"target\":{\"node\":%d,\"path\":\"rotation\"}}",
                            h || j ? "," : "", h * SHG_NJOINTS + j, VN_JOINT(h, j));
    shg_dbuf_puts(&js, "],");
    put_extras(&js, hs, nh);
    shg_dbuf_puts(&js, "}],\"extensions\":{\"VRMC_vrm_animation\":{\"specVersion\":\"1.0\","
                       "\"humanoid\":{\"humanBones\":{\"hips\":{\"node\":0}");
    for (int h = 0; h < nh; h++)
        for (int p = 0; p < SHG_NPOINTS; p++) {
            char vb[64];
            shg_vrm_bone_name(0, hs[h].side, p, vb, sizeof vb);
            if (vb[0])
                shg_dbuf_printf(&js, ",\"%s\":{\"node\":%d}", vb,
                                p == 0 ? VN_WRIST(h)
                                       : VN_JOINT(h, 3 * ((p - 1) / 4) + (p - 1) % 4));
        }
    shg_dbuf_puts(&js, "}}}},\"bufferViews\":[");
    for (int h = 0; h < nh; h++)
        shg_dbuf_printf(&js, "%s{\"buffer\":0,\"byteOffset\":%zu,\"byteLength\":%zu},"
                             "{\"buffer\":0,\"byteOffset\":%zu,\"byteLength\":%zu}",
                        h ? "," : "", tv[h].off, tv[h].len, qv[h].off, qv[h].len);
    shg_dbuf_puts(&js, "],\"accessors\":[");
    for (int h = 0; h < nh; h++) {
        shg_dbuf_printf(&js,
                        "%s{\"bufferView\":%d,\"componentType\":5126,\"count\":%d,"
                        "\"type\":\"SCALAR\",\"min\":[0],\"max\":[%.9g]}",
                        h ? "," : "", 2 * h, hs[h].T, (float)((hs[h].T - 1) / hs[h].fps));
        for (int j = 0; j < SHG_NJOINTS; j++)
            shg_dbuf_printf(&js,
                            ",{\"bufferView\":%d,\"byteOffset\":%zu,\"componentType\":5126,"
                            "\"count\":%d,\"type\":\"VEC4\"}",
                            2 * h + 1, (size_t)j * (size_t)hs[h].T * 16, hs[h].T);
    }
    shg_dbuf_printf(&js, "],\"buffers\":[{\"byteLength\":%zu}]}", bin.len);
#undef VN_WRIST
#undef VN_JOINT
    return glb_finish(&js, &bin, out);
}

shg_status shg_gltf_write(const double *angles, int T, double fps, const shg_skeleton *sk,
                          const shg_rig *rig, int hand, shg_dbuf *out)
{
    shg_gltf_hand h = {angles, T, fps, rig, hand, {0, 0, 0}, NULL, 0};
    return shg_gltf_write_hands(&h, 1, sk, out);
}
