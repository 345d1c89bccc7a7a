/*
 * schema.h - the protocol's JSON Schemas (draft 2020-12, as OpenAPI 3.1
 * uses them), made from the tables the parsers check against: the
 * synthesis request from the options table (options.h), so that a field,
 * a bound or a choice is written once.  The daemon puts them into its
 * OpenAPI description (daemon/openapi.c).
 */
#ifndef SHG_SCHEMA_H
#define SHG_SCHEMA_H

#include <jansson.h>

/* The body of POST /v1/synthesize: an object with every JSON field of the
 * options table (type, bounds, choices, help as description), "labels"
 * required, no other member.  A new reference, NULL when out of memory. */
json_t *shg_schema_synth_request(void);

/* The schema of one option's value (by JSON field), or NULL. */
json_t *shg_schema_synth_option(const char *field);

/* application/problem+json (RFC 9457) as shigusa writes it. */
json_t *shg_schema_problem(void);

#endif
