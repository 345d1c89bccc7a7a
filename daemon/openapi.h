/*
 * openapi.h - the OpenAPI 3.1 description of the HTTP API (openapi.c),
 * served at GET /v1/openapi.json.
 */
#ifndef SHG_OPENAPI_H
#define SHG_OPENAPI_H

#include "server_impl.h"

/* The description as JSON text, built once from the route table (routes,
 * n rows: the server's, routes.c) and the options table; NULL when it cannot be (*why says why: a route method the
 * description has no row for, or a row no route has). */
const char *srv_openapi(const srv_route *routes, int n, const char **why);

#endif
