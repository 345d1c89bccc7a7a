/* common.c - what both stores use (common.h). */
#include "common.h"

#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <sys/random.h>
#include <time.h>
#include <unistd.h>

int shg_store_valid_id(const char *id)
{
    size_t n = strlen(id);
    if (n < 1 || n >= SHG_ID_MAX)
        return 0;
    for (size_t i = 0; i < n; i++)
        if (!((id[i] >= 'a' && id[i] <= 'z') || (id[i] >= '0' && id[i] <= '9') || id[i] == '-'))
            return 0;
    return 1;
}

static int cmp_label(const void *a, const void *b)
{
    return strcmp(*(const char *const *)a, *(const char *const *)b);
}

char *shg_store_labels_json(const shg_recording *r)
{
    const char **l = malloc((size_t)(r->nseg ? r->nseg : 1) * sizeof *l);
    if (!l)
        return NULL;
    for (int i = 0; i < r->nseg; i++)
        l[i] = r->seg[i].label;
    qsort(l, (size_t)r->nseg, sizeof *l, cmp_label);
    shg_dbuf b;
    shg_dbuf_init(&b, 1 << 24);
    shg_dbuf_puts(&b, "{");
    for (int i = 0; i < r->nseg;) {
        int k = i;
        while (k < r->nseg && !strcmp(l[k], l[i]))
            k++;
        shg_dbuf_printf(&b, "%s\"%s\":%d", i ? "," : "", l[i], k - i);
        i = k;
    }
    shg_dbuf_puts(&b, "}");
    free(l);
    if (b.status) {
        shg_dbuf_clear(&b);
        return NULL;
    }
    return shg_dbuf_take(&b, NULL);
}

void shg_store_new_id(char id[SHG_ID_MAX])
{
    unsigned char r[8];
    if (getrandom(r, sizeof r, 0) != (ssize_t)sizeof r) {
        unsigned long long x =
            (unsigned long long)time(NULL) ^ ((unsigned long long)getpid() << 32);
        memcpy(r, &x, sizeof r);
    }
    snprintf(id, SHG_ID_MAX, "rec-%02x%02x%02x%02x%02x%02x%02x%02x", r[0], r[1], r[2], r[3], r[4],
             r[5], r[6], r[7]);
}

void shg_store_free_recordings(shg_recording **r, int n)
{
    for (int i = 0; r && i < n; i++)
        shg_recording_free(r[i]);
    free(r);
}

shg_status shg_store_check_recording(const shg_recording *r, shg_err *err)
{
    shg_status st = shg_recording_check(r, err);
    if (st)
        shg_err_prefix(err, "the recording is not valid");
    return st;
}

int shg_store_valid_version(const char *v)
{
    if (strlen(v) != 16)
        return 0;
    for (int i = 0; i < 16; i++)
        if (!((v[i] >= '0' && v[i] <= '9') || (v[i] >= 'a' && v[i] <= 'f')))
            return 0;
    return 1;
}

int shg_store_version_of(const char *path, char v[17])
{
    const char *b = strrchr(path, '/');
    b = b ? b + 1 : path;
    size_t n = strlen(b);
    if (n != 20 || strcmp(b + 16, ".shg"))
        return 0;
    snprintf(v, 17, "%.16s", b);
    return shg_store_valid_version(v);
}
