/*
 * question.h - contexts and HTS-style context questions.
 *
 * A context is "prev-cur+next" (HTS label style, the paper's a-b-c).  The
 * boundary context at a sequence edge is the pattern itself, held: the
 * first label g of "g 1 c" has the context "g-g+1", the last "1-c+c".  The
 * hand rests in the first pose before it moves and in the last after, as
 * the recordings begin and end (docs/training.md), and every finger's
 * questions then place the edge where that pose belongs.
 *
 * A question file holds lines `QS "name" {pattern,pattern,...}` (spaces
 * around braces and commas allowed, blank lines and '#' comment lines
 * skipped).  A pattern is a glob over the context string: '*' any run of
 * characters, '?' one character.  So `*-g+*` asks "is the current pattern
 * g?", `g-*` the previous one and `*+g` the next one.
 *
 * Question sets are immutable once parsed; thread-safe for readers.
 */
#ifndef SHG_QUESTION_H
#define SHG_QUESTION_H

#include <stddef.h>

#include "recording.h"
#include "shg_status.h"

#define SHG_CONTEXT_MAX (3 * SHG_LABEL_MAX + 40) /* with a shape table: /L:CODE/C:CODE/R:CODE (shapes.h) */
#define SHG_QS_MAX_QUESTIONS 1024
#define SHG_QS_MAX_PATTERNS 256
#define SHG_QS_NAME_MAX 64

typedef struct {
    char name[SHG_QS_NAME_MAX];
    int npat;
    char **pat;
} shg_question;

typedef struct {
    int n;
    shg_question *q;
} shg_qset;

/* Build "prev-cur+next"; NULL prev/next mean a sequence edge (the pattern
 * itself). */
void shg_context_make(const char *prev, const char *cur, const char *next,
                      char out[SHG_CONTEXT_MAX]);
/* Split a context into its three parts (each SHG_LABEL_MAX bytes). */
shg_status shg_context_split(const char *ctx, char prev[SHG_LABEL_MAX], char cur[SHG_LABEL_MAX],
                             char next[SHG_LABEL_MAX]);

/* Glob match of pattern against s ('*', '?'). */
int shg_glob(const char *pattern, const char *s);

/* Parse a question file's text; errors give the line.  *out is new. */
shg_status shg_qset_parse(const char *text, size_t len, shg_qset **out, shg_err *err);
shg_status shg_qset_load(const char *path, shg_qset **out, shg_err *err);
void shg_qset_free(shg_qset *q);
/* Does question q match context ctx? */
int shg_question_match(const shg_question *q, const char *ctx);
/* Append the question set in HTS syntax (parseable by shg_qset_parse). */
shg_status shg_qset_write(const shg_qset *q, shg_dbuf *b);

/* Every label named in the set's patterns (maximal runs of [A-Za-z0-9_]),
 * added to labels[0..*n) without duplicates, up to cap entries. */
void shg_qset_labels(const shg_qset *q, char (*labels)[SHG_LABEL_MAX], int *n, int cap);

#endif
