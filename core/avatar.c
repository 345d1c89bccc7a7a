/* avatar.c - a user's glTF / GLB / VRM skeleton at rest (avatar.h). */
#include "avatar.h"

#include <jansson.h>
#include <math.h>
#include <stdint.h>
#include <stdlib.h>
#include <string.h>

#include "dbuf.h"

typedef struct {
    double R[9]; /* row-major, scale included */
    double t[3];
} xform;

static void xf_mul(const xform *a, const xform *b, xform *o)
{
    xform r;
    shg_mat3_mul(a->R, b->R, r.R);
    for (int i = 0; i < 3; i++)
        r.t[i] = a->R[3 * i] * b->t[0] + a->R[3 * i + 1] * b->t[1] + a->R[3 * i + 2] * b->t[2] +
                 a->t[i];
    *o = r;
}

/* n finite numbers of array v into out: 0 when v is not such an array */
static int numbers(const json_t *v, int n, double *out)
{
    if (!json_is_array(v) || (int)json_array_size(v) != n)
        return 0;
    for (int i = 0; i < n; i++) {
        const json_t *x = json_array_get(v, (size_t)i);
        if (!json_is_number(x))
            return 0;
        out[i] = json_number_value(x);
        if (!isfinite(out[i]) || fabs(out[i]) > 1e12)
            return 0;
    }
    return 1;
}

/* node k's local transform */
static shg_status local_xform(const json_t *node, int k, xform *x, shg_err *err)
{
    const json_t *m = json_object_get(node, "matrix");
    if (m) {
        double c[16];
        if (!numbers(m, 16, c))
            return shg_errf(err, SHG_EINVAL, "node %d: 'matrix' is not 16 finite numbers", k);
        for (int i = 0; i < 3; i++) { /* glTF matrices are column-major */
            for (int j = 0; j < 3; j++)
                x->R[3 * i + j] = c[4 * j + i];
            x->t[i] = c[12 + i];
        }
        return SHG_OK;
    }
    double t[3] = {0, 0, 0}, q[4] = {0, 0, 0, 1}, s[3] = {1, 1, 1};
    const json_t *jt = json_object_get(node, "translation"), *jr = json_object_get(node, "rotation"),
                 *js = json_object_get(node, "scale");
    if ((jt && !numbers(jt, 3, t)) || (jr && !numbers(jr, 4, q)) || (js && !numbers(js, 3, s)))
        return shg_errf(err, SHG_EINVAL,
                        "node %d: translation, rotation and scale must be 3, 4 and 3 finite "
                        "numbers",
                        k);
    double n = sqrt(q[0] * q[0] + q[1] * q[1] + q[2] * q[2] + q[3] * q[3]);
    if (!(n > 1e-6))
        return shg_errf(err, SHG_EINVAL, "node %d: its rotation is not a unit quaternion", k);
    double u[4] = {q[0] / n, q[1] / n, q[2] / n, q[3] / n}, R[9];
    shg_quat_mat(u, R);
    for (int i = 0; i < 3; i++) {
        for (int j = 0; j < 3; j++)
            x->R[3 * i + j] = R[3 * i + j] * s[j];
        x->t[i] = t[i];
    }
    return SHG_OK;
}

/* the rotation of R (scale removed): 0 for a shear, a mirror or a zero scale */
static int rotation_of(const double R[9], double q[4])
{
    double c[3][3], m[9];
    for (int j = 0; j < 3; j++) {
        double n = sqrt(R[j] * R[j] + R[3 + j] * R[3 + j] + R[6 + j] * R[6 + j]);
        if (!(n > 1e-12) || !isfinite(n))
            return 0;
        for (int i = 0; i < 3; i++)
            c[j][i] = R[3 * i + j] / n;
    }
    for (int a = 0; a < 3; a++)
        for (int b = a + 1; b < 3; b++)
            if (fabs(c[a][0] * c[b][0] + c[a][1] * c[b][1] + c[a][2] * c[b][2]) > 1e-4)
                return 0;
    double det = c[0][0] * (c[1][1] * c[2][2] - c[1][2] * c[2][1]) -
                 c[1][0] * (c[0][1] * c[2][2] - c[0][2] * c[2][1]) +
                 c[2][0] * (c[0][1] * c[1][2] - c[0][2] * c[1][1]);
    if (!(det > 0))
        return 0;
    for (int i = 0; i < 3; i++)
        for (int j = 0; j < 3; j++)
            m[3 * i + j] = c[j][i];
    shg_mat3_quat(m, q);
    double n = sqrt(q[0] * q[0] + q[1] * q[1] + q[2] * q[2] + q[3] * q[3]);
    for (int i = 0; i < 4; i++)
        q[i] /= n;
    return 1;
}

static void humanoid_map(const json_t *root, int n, shg_avatar *a)
{
    for (int s = 0; s < 2; s++)
        for (int p = 0; p < SHG_NPOINTS; p++)
            a->humanoid[s][p] = -1;
    const json_t *ext = json_object_get(root, "extensions");
    const json_t *v1 = json_object_get(json_object_get(json_object_get(ext, "VRMC_vrm"), "humanoid"),
                                       "humanBones");
    const json_t *v0 = json_object_get(json_object_get(json_object_get(ext, "VRM"), "humanoid"),
                                       "humanBones");
    for (int s = 0; s < 2; s++)
        for (int p = 0; p < SHG_NPOINTS; p++) {
            char nm[64];
            json_int_t node = -1;
            if (json_is_object(v1)) {
                shg_vrm_bone_name(0, s, p, nm, sizeof nm);
                const json_t *b = nm[0] ? json_object_get(v1, nm) : NULL;
                if (json_is_integer(json_object_get(b, "node")))
                    node = json_integer_value(json_object_get(b, "node"));
            } else if (json_is_array(v0)) {
                shg_vrm_bone_name(1, s, p, nm, sizeof nm);
                size_t i;
                const json_t *b;
                json_array_foreach(v0, i, b)
                {
                    const char *bn = json_string_value(json_object_get(b, "bone"));
                    if (nm[0] && bn && !strcmp(bn, nm) &&
                        json_is_integer(json_object_get(b, "node")))
                        node = json_integer_value(json_object_get(b, "node"));
                }
            }
            if (node >= 0 && node < n)
                a->humanoid[s][p] = (int)node;
        }
}

static shg_status parse_root(const json_t *root, shg_avatar *a, shg_err *err)
{
    memset(a, 0, sizeof *a);
    const json_t *nodes = json_object_get(root, "nodes");
    if (!json_is_object(root) || !json_is_array(nodes) || json_array_size(nodes) == 0)
        return shg_errf(err, SHG_EINVAL, "the glTF has no 'nodes' array: no skeleton to read");
    size_t nn = json_array_size(nodes);
    if (nn > SHG_AVATAR_MAX_NODES)
        return shg_errf(err, SHG_ELIMIT, "the glTF has %zu nodes, more than %d", nn,
                        SHG_AVATAR_MAX_NODES);
    int n = (int)nn;
    a->v = calloc(nn, sizeof *a->v);
    xform *loc = malloc(nn * sizeof *loc), *world = malloc(nn * sizeof *world);
    int *stack = malloc(nn * sizeof *stack), *done = calloc(nn, sizeof *done);
    shg_status st = SHG_OK;
    if (!a->v || !loc || !world || !stack || !done) {
        st = SHG_ENOMEM;
        goto out;
    }
    a->n = n;
    for (int k = 0; k < n; k++)
        a->v[k].parent = -1;
    for (int k = 0; k < n && !st; k++) {
        const json_t *node = json_array_get(nodes, (size_t)k);
        if (!json_is_object(node)) {
            st = shg_errf(err, SHG_EINVAL, "node %d is not an object", k);
            break;
        }
        const char *nm = json_string_value(json_object_get(node, "name"));
        if (nm && strlen(nm) < SHG_RIG_NAME_MAX)
            memcpy(a->v[k].name, nm, strlen(nm) + 1);
        st = local_xform(node, k, &loc[k], err);
        const json_t *ch = json_object_get(node, "children");
        if (st || !ch)
            continue;
        if (!json_is_array(ch)) {
            st = shg_errf(err, SHG_EINVAL, "node %d: 'children' is not an array", k);
            break;
        }
        size_t i;
        const json_t *c;
        json_array_foreach(ch, i, c)
        {
            json_int_t ci = json_is_integer(c) ? json_integer_value(c) : -1;
            if (ci < 0 || ci >= n || ci == k) {
                st = shg_errf(err, SHG_EINVAL, "node %d: child %zu is not another node's index",
                              k, i);
                break;
            }
            if (a->v[ci].parent >= 0) {
                st = shg_errf(err, SHG_EINVAL, "node %d has two parents (%d and %d)", (int)ci,
                              a->v[ci].parent, k);
                break;
            }
            a->v[ci].parent = k;
        }
    }
    if (st)
        goto out;
    /* world transforms from the roots down; a node never reached is in a cycle */
    int top = 0, reached = 0;
    for (int k = 0; k < n; k++)
        if (a->v[k].parent < 0)
            stack[top++] = k;
    while (top > 0) {
        int k = stack[--top];
        int p = a->v[k].parent;
        if (p < 0)
            world[k] = loc[k];
        else
            xf_mul(&world[p], &loc[k], &world[k]);
        done[k] = 1;
        reached++;
        const json_t *ch = json_object_get(json_array_get(nodes, (size_t)k), "children");
        size_t i;
        const json_t *c;
        json_array_foreach(ch, i, c) stack[top++] = (int)json_integer_value(c);
    }
    if (reached < n) {
        for (int k = 0; k < n; k++)
            if (!done[k]) {
                st = shg_errf(err, SHG_EINVAL, "node %d is in a cycle of children", k);
                break;
            }
        goto out;
    }
    for (int k = 0; k < n; k++) {
        memcpy(a->v[k].pos, world[k].t, sizeof world[k].t);
        if (!rotation_of(world[k].R, a->v[k].rot)) {
            /* only a bone's chain needs rotations: mark it, refuse when used */
            a->v[k].rot[0] = a->v[k].rot[1] = a->v[k].rot[2] = a->v[k].rot[3] = NAN;
        }
    }
    humanoid_map(root, n, a);
out:
    free(loc);
    free(world);
    free(stack);
    free(done);
    if (st)
        shg_avatar_free(a);
    return st;
}

/* The JSON text of a .gltf (data itself) or of a GLB's first chunk. */
static shg_status json_chunk(const void *data, size_t len, const char **js, size_t *jlen,
                             shg_err *err)
{
    const unsigned char *d = data;
    *js = data;
    *jlen = len;
    if (len > SHG_AVATAR_MAX_BYTES)
        return shg_errf(err, SHG_ELIMIT, "the skeleton file is over %zu MiB",
                        SHG_AVATAR_MAX_BYTES >> 20);
    if (len >= 4 && !memcmp(d, "glTF", 4)) {
        uint32_t h[5];
        if (len < 20)
            return shg_errf(err, SHG_EPARSE, "a binary glTF shorter than its header");
        memcpy(h, d, sizeof h);
        if (h[1] != 2)
            return shg_errf(err, SHG_EPARSE, "binary glTF version %u (only 2 is read)", h[1]);
        if (h[2] > len || h[2] < 20)
            return shg_errf(err, SHG_EPARSE, "the binary glTF says it is %u bytes; the file has %zu",
                            h[2], len);
        if (h[4] != 0x4E4F534Au || h[3] > h[2] - 20)
            return shg_errf(err, SHG_EPARSE, "the binary glTF's first chunk is not JSON within "
                                             "the file");
        *js = (const char *)d + 20;
        *jlen = h[3];
    }
    if (*jlen > SHG_AVATAR_MAX_JSON)
        return shg_errf(err, SHG_ELIMIT, "the glTF's JSON is over %zu MiB",
                        SHG_AVATAR_MAX_JSON >> 20);
    return SHG_OK;
}

static json_t *load_json(const void *data, size_t len, shg_err *err)
{
    const char *js;
    size_t jlen;
    if (json_chunk(data, len, &js, &jlen, err))
        return NULL;
    json_error_t je;
    json_t *root = json_loadb(js, jlen, JSON_REJECT_DUPLICATES, &je);
    if (!root)
        shg_errf(err, SHG_EPARSE, "not glTF: %s at line %d, column %d", je.text, je.line,
                 je.column);
    return root;
}

shg_status shg_avatar_parse(const void *data, size_t len, shg_avatar *a, shg_err *err)
{
    memset(a, 0, sizeof *a);
    json_t *root = load_json(data, len, err);
    if (!root)
        return err->code ? err->code : SHG_EPARSE;
    shg_status st = parse_root(root, a, err);
    json_decref(root);
    return st;
}

shg_status shg_avatar_skeleton_json(const void *data, size_t len, shg_dbuf *out, shg_err *err)
{
    json_t *root = load_json(data, len, err);
    if (!root)
        return err->code ? err->code : SHG_EPARSE;
    shg_avatar a;
    shg_status st = parse_root(root, &a, err); /* what the daemon will accept */
    shg_avatar_free(&a);
    json_t *o = st ? NULL : json_object(), *nodes = st ? NULL : json_array();
    static const char *const keep[] = {"name", "children", "matrix", "translation", "rotation",
                                       "scale"};
    size_t i;
    const json_t *n;
    if (!st && (!o || !nodes))
        st = SHG_ENOMEM;
    json_array_foreach(st ? NULL : json_object_get(root, "nodes"), i, n)
    {
        json_t *m = json_object();
        for (size_t k = 0; m && k < sizeof keep / sizeof keep[0]; k++) {
            json_t *v = json_object_get(n, keep[k]);
            if (v)
                json_object_set(m, keep[k], v);
        }
        if (!m || json_array_append_new(nodes, m))
            st = SHG_ENOMEM;
    }
    if (!st) {
        json_object_set_new(o, "nodes", nodes);
        nodes = NULL;
        const json_t *ext = json_object_get(root, "extensions");
        json_t *e2 = json_object();
        for (int k = 0; e2 && k < 2; k++) {
            const char *name = k ? "VRM" : "VRMC_vrm";
            const json_t *h = json_object_get(json_object_get(ext, name), "humanoid");
            if (h) {
                json_t *w = json_object();
                json_object_set(w, "humanoid", (json_t *)h);
                json_object_set_new(e2, name, w);
            }
        }
        if (e2 && json_object_size(e2))
            json_object_set_new(o, "extensions", e2);
        else
            json_decref(e2);
        char *text = json_dumps(o, JSON_COMPACT);
        if (!text)
            st = SHG_ENOMEM;
        else
            shg_dbuf_puts(out, text);
        free(text);
        if (!st)
            st = out->status;
    }
    json_decref(nodes);
    json_decref(o);
    json_decref(root);
    return st;
}

void shg_avatar_free(shg_avatar *a)
{
    free(a->v);
    a->v = NULL;
    a->n = 0;
}

/* node of point p on side s: by the rig's name, else the humanoid map */
static int find_point(const shg_rig *r, const shg_avatar *a, int s, int p)
{
    char nb[SHG_RIG_NAME_MAX];
    if (r->bone[s][p][0]) {
        const char *want = shg_rig_bone(r, s, p, nb);
        for (int k = 0; k < a->n; k++)
            if (!strcmp(a->v[k].name, want))
                return k;
    }
    return a->humanoid[s][p];
}

shg_status shg_rig_apply_avatar(shg_rig *r, const shg_avatar *a, int want, shg_err *err)
{
    int given[2][SHG_NPOINTS] = {{0}}, pgiven[2][SHG_NPOINTS] = {{0}}, sides = 0;
    char nb[SHG_RIG_NAME_MAX];
    for (int s = 0; s < 2; s++) {
        int node[SHG_NPOINTS];
        for (int p = 0; p < SHG_NPOINTS; p++)
            node[p] = find_point(r, a, s, p);
        if (node[0] < 0) {
            if (want & (1 << s))
                return shg_errf(err, SHG_ENOTFOUND,
                                "the skeleton has no node named '%s' (the rig's %s wrist) and no "
                                "VRM humanoid %sHand",
                                shg_rig_bone(r, s, 0, nb), s ? "left" : "right",
                                s ? "left" : "right");
            continue;
        }
        for (int p = 0; p < SHG_NPOINTS; p++) {
            int tip = p > 0 && (p - 1) % 4 == 3;
            if (node[p] < 0) {
                if (tip)
                    continue;
                return shg_errf(err, SHG_ENOTFOUND,
                                "the skeleton has the %s wrist but no node named '%s' (%s) nor a "
                                "VRM humanoid bone for it",
                                s ? "left" : "right", shg_rig_bone(r, s, p, nb), shg_point_name(p));
            }
            const shg_avatar_node *v = &a->v[node[p]];
            if (isnan(v->rot[0]))
                return shg_errf(err, SHG_EINVAL,
                                "node '%s' (%s): its chain has a shear, a mirror or a zero scale; "
                                "only rotations and uniform scales can be retargeted",
                                v->name, shg_point_name(p));
            memcpy(r->rest[s][p], v->rot, sizeof v->rot);
            given[s][p] = 1;
            /* the node the bone hangs from, when it is not the parent point's */
            int pp = shg_point_parent(p), up = v->parent;
            if (p > 0 && up >= 0 && up != node[pp]) {
                if (isnan(a->v[up].rot[0]))
                    return shg_errf(err, SHG_EINVAL,
                                    "node '%s', parent of %s: a shear, a mirror or a zero scale",
                                    a->v[up].name, shg_point_name(p));
                memcpy(r->rest_parent[s][p], a->v[up].rot, sizeof a->v[up].rot);
                pgiven[s][p] = 1;
            }
        }
        /* the fingers' direction at rest against the rig's axes */
        const double *w = a->v[node[0]].pos, *m = a->v[node[shg_point_of_joint(6)]].pos;
        double d[3] = {m[0] - w[0], m[1] - w[1], m[2] - w[2]}, y[3] = {0, 1, 0}, f[3];
        double n = sqrt(d[0] * d[0] + d[1] * d[1] + d[2] * d[2]);
        shg_rig_vector(r, s, y, f);
        if (!(n > 0) || (d[0] * f[0] + d[1] * f[1] + d[2] * f[2]) / n < cos(M_PI / 4))
            return shg_errf(err, SHG_EINVAL,
                            "the skeleton's %s fingers point along (%.2f, %.2f, %.2f) at rest, "
                            "but rig '%s' has them along (%g, %g, %g): choose the rig whose "
                            "axes match the avatar's (or a .rig file with its own)",
                            s ? "left" : "right", n > 0 ? d[0] / n : 0, n > 0 ? d[1] / n : 0,
                            n > 0 ? d[2] / n : 0, r->name, f[0], f[1], f[2]);
        r->has_rest[s] = 1;
        sides |= 1 << s;
    }
    if (!sides) {
        char nb2[SHG_RIG_NAME_MAX];
        return shg_errf(err, SHG_ENOTFOUND,
                        "the skeleton has neither wrist: no node named '%s' or '%s' and no VRM "
                        "humanoid",
                        shg_rig_bone(r, 0, 0, nb), shg_rig_bone(r, 1, 0, nb2));
    }
    shg_rig_fill_rest(r, given, pgiven);
    return SHG_OK;
}
