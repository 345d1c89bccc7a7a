/*
 * viewer.h - the viewer: GET / (daemon/www/index.html) and GET
 * /static/{name}.  The page's own files (index.html, viewer.js,
 * viewer.css) are compiled into the binary (scripts/embed.sh); three.js
 * comes from Debian's libjs-three, read from the directory of the
 * viewer_three_dir key at each request (no CDN, nothing downloaded).
 * When three.js is missing, GET / answers a page that says what to
 * install; the API and /readyz do not depend on it.
 */
#ifndef SHG_VIEWER_H
#define SHG_VIEWER_H

#include <stddef.h>

#include "dbuf.h"

/* The embedded files (generated: $(BUILD)/daemon/www.c). */
typedef struct {
    const char *name;
    const unsigned char *data;
    size_t len;
} shg_www_file;
extern const shg_www_file shg_www_files[];
extern const int shg_www_nfiles;

/* The embedded file called name, or NULL. */
const shg_www_file *shg_viewer_file(const char *name);

/* The Content-Type for a file name (by its extension). */
const char *shg_viewer_ctype(const char *name);

/* Is name one of the three.js files the page loads?  Then 1, with its
 * path under three_dir in path[cap]. */
int shg_viewer_three_path(const char *name, const char *three_dir, char *path, size_t cap);

/* The three.js files missing (unreadable) under three_dir, as a list in
 * out ("GLTFLoader.js (DIR/examples/js/loaders/GLTFLoader.js), ..."):
 * their number. */
int shg_viewer_three_missing(const char *three_dir, shg_dbuf *out);

/* The HTML page GET / answers when three.js is missing. */
void shg_viewer_missing_page(const char *three_dir, const char *missing, shg_dbuf *out);

/* The names GET /static/ serves, space-separated (for a 404's detail). */
void shg_viewer_names(shg_dbuf *out);

#endif
