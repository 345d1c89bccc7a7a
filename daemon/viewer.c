/* viewer.c - the viewer's files (see viewer.h). */
#include "viewer.h"

#include <stdio.h>
#include <string.h>
#include <unistd.h>

/* the three.js files index.html loads, by their path in libjs-three */
static const struct {
    const char *name, *rel;
} three_files[] = {
    {"three.min.js", "three.min.js"},
    {"GLTFLoader.js", "examples/js/loaders/GLTFLoader.js"},
    {"OrbitControls.js", "examples/js/controls/OrbitControls.js"},
};
#define NTHREE ((int)(sizeof three_files / sizeof three_files[0]))

const shg_www_file *shg_viewer_file(const char *name)
{
    for (int i = 0; i < shg_www_nfiles; i++)
        if (!strcmp(shg_www_files[i].name, name))
            return &shg_www_files[i];
    return NULL;
}

const char *shg_viewer_ctype(const char *name)
{
    const char *dot = strrchr(name, '.');
    if (dot && !strcmp(dot, ".html"))
        return "text/html; charset=utf-8";
    if (dot && !strcmp(dot, ".js"))
        return "text/javascript; charset=utf-8";
    if (dot && !strcmp(dot, ".css"))
        return "text/css; charset=utf-8";
    return "application/octet-stream";
}

int shg_viewer_three_path(const char *name, const char *three_dir, char *path, size_t cap)
{
    for (int i = 0; i < NTHREE; i++)
        if (!strcmp(three_files[i].name, name)) {
            int n = snprintf(path, cap, "%s/%s", three_dir, three_files[i].rel);
            return n >= 0 && (size_t)n < cap;
        }
    return 0;
}

int shg_viewer_three_missing(const char *three_dir, shg_dbuf *out)
{
    int n = 0;
    for (int i = 0; i < NTHREE; i++) {
        char path[2048];
        if (!shg_viewer_three_path(three_files[i].name, three_dir, path, sizeof path) ||
            access(path, R_OK)) {
            shg_dbuf_printf(out, "%s%s (%s)", n ? ", " : "", three_files[i].name, path);
            n++;
        }
    }
    return n;
}

void shg_viewer_missing_page(const char *three_dir, const char *missing, shg_dbuf *out)
{
    shg_dbuf_puts(out, "<!doctype html>\n<html lang=\"en\"><head><meta charset=\"utf-8\">"
                       "<title>shigusa viewer: three.js missing</title></head><body>\n"
                       "<h1>The viewer needs three.js</h1>\n<p>The viewer draws the hand with "
                       "three.js from Debian's <code>libjs-three</code> package, and these of "
                       "its files are not readable: ");
    shg_xml_put_text(out, missing);
    shg_dbuf_puts(out, ".</p>\n<p>Install it (<code>apt-get install libjs-three</code>), or set "
                       "<code>viewer_three_dir</code> in shigusad.conf to where three.js is "
                       "(now <code>");
    shg_xml_put_text(out, three_dir);
    shg_dbuf_puts(out, "</code>) and reload the daemon.</p>\n<p>Only the viewer is affected: "
                       "the API (<code>POST /v1/synthesize</code>, ...) and "
                       "<code>/readyz</code> work as before.</p>\n</body></html>\n");
}

void shg_viewer_names(shg_dbuf *out)
{
    for (int i = 0; i < shg_www_nfiles; i++)
        if (strcmp(shg_www_files[i].name, "index.html"))
            shg_dbuf_printf(out, "%s ", shg_www_files[i].name);
    for (int i = 0; i < NTHREE; i++)
        shg_dbuf_printf(out, "%s%s", three_files[i].name, i + 1 < NTHREE ? " " : "");
}
