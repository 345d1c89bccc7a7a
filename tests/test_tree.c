/* test_tree.c - questions (parsing, glob, contexts) and decision-tree
 * clustering on constructed statistics with known gains. */
#include "check.h"
#include "question.h"
#include "tree.h"

static void test_glob_and_context(void)
{
    CHECK(shg_glob("*-g+*", "c-g+p"), "current g");
    CHECK(!shg_glob("*-g+*", "g-c+p"), "not current g");
    CHECK(shg_glob("g-*", "g-c+p") && !shg_glob("g-*", "c-g+p"), "previous g");
    CHECK(shg_glob("*+p", "g-c+p") && !shg_glob("*+p", "g-p+c"), "next p");
    CHECK(shg_glob("#-*", "#-g+c") && shg_glob("*+#", "g-c+#"), "any character");
    CHECK(shg_glob("?-?+?", "a-b+c") && !shg_glob("?-?+?", "ab-b+c"), "question marks");
    CHECK(shg_glob("*a*b*c*", "xxaxxbxxcxx") && !shg_glob("*a*b*c*", "xxaxxcxxbxx"), "stars");
    char ctx[SHG_CONTEXT_MAX], p[SHG_LABEL_MAX], c[SHG_LABEL_MAX], n[SHG_LABEL_MAX];
    shg_context_make(NULL, "g", "c", ctx);
    CHECK(!strcmp(ctx, "g-g+c"), "edge context %s", ctx);
    shg_context_make("p", "c", NULL, ctx);
    CHECK(!strcmp(ctx, "p-c+c"), "edge context %s", ctx);
    CHECK(shg_context_split("g_1-c+p", p, c, n) == SHG_OK && !strcmp(p, "g_1") && !strcmp(c, "c") &&
              !strcmp(n, "p"),
          "split");
    CHECK(shg_context_split("gcp", p, c, n) != SHG_OK, "bad context");
}

static void test_qset_parse(void)
{
    const char *txt = "# comment\n\nQS \"C-Fist\" {*-g+*,*-1+*}\n"
                      "QS \"L-Open\"   { \"p-*\" , \"3-*\" }\n";
    shg_qset *q = NULL;
    shg_err e;
    shg_err_clear(&e);
    CHECK(shg_qset_parse(txt, strlen(txt), &q, &e) == SHG_OK, "parse: %s", e.msg);
    if (q) {
        CHECK(q->n == 2, "two questions");
        CHECK(!strcmp(q->q[1].name, "L-Open") && q->q[1].npat == 2 && !strcmp(q->q[1].pat[0], "p-*"),
              "HTS-quoted patterns are unquoted");
        CHECK(shg_question_match(&q->q[0], "p-1+c") && !shg_question_match(&q->q[0], "1-c+g"),
              "match");
        char labels[8][SHG_LABEL_MAX];
        int nl = 0;
        shg_qset_labels(q, labels, &nl, 8);
        CHECK(nl == 4, "labels named: %d", nl);
        shg_qset_free(q);
    }
    static const struct {
        const char *text;
        int line;
        const char *msg;
    } bad[] = {
        {"QS C-Fist {*-g+*}\n", 1, "double quotes"},
        {"\nQS \"a\" *-g+*\n", 2, "'{'"},
        {"QS \"a\" {*-g+*\n", 1, "closed"},
        {"QS \"a\" {}\n", 1, "non-empty"},
        {"QS \"a\" {x}\nQS \"a\" {y}\n", 2, "duplicate"},
        {"QX \"a\" {x}\n", 1, "expected QS"},
        {"QS \"a\" {x} extra\n", 1, "after '}'"},
    };
    for (size_t i = 0; i < sizeof bad / sizeof bad[0]; i++) {
        shg_err_clear(&e);
        CHECK(shg_qset_parse(bad[i].text, strlen(bad[i].text), &q, &e) == SHG_EPARSE,
              "bad %zu accepted", i);
        CHECK(e.line == bad[i].line, "bad %zu: line %d (%s)", i, e.line, e.msg);
        CHECK(strstr(e.msg, bad[i].msg) != NULL, "bad %zu: '%s' lacks '%s'", i, e.msg, bad[i].msg);
    }
    CHECK(shg_qset_parse("# only\n", 7, &q, &e) == SHG_EINVAL, "empty set refused");
}

/* Items: 1-dim Gaussians.  Contexts a-g+a, a-c+a (low values) and a-p+a,
 * a-q+a (high values): the question separating them must win. */
static void test_expected_split(void)
{
    const char *ctx[4] = {"a-g+a", "a-c+a", "a-p+a", "a-q+a"};
    /* occupancy 100 each; means -1, -1, +1, +1; variance 0.25 within */
    double occ[4], sum[4], sq[4], floor[1] = {1e-6};
    double mu[4] = {-1, -1, 1, 1};
    for (int i = 0; i < 4; i++) {
        occ[i] = 100;
        sum[i] = 100 * mu[i];
        sq[i] = 100 * (0.25 + mu[i] * mu[i]);
    }
    const char *qtxt = "QS \"C-g\" {*-g+*}\nQS \"C-gc\" {*-g+*,*-c+*}\nQS \"C-gp\" {*-g+*,*-p+*}\n";
    shg_qset *q = NULL;
    shg_err e;
    shg_err_clear(&e);
    shg_qset_parse(qtxt, strlen(qtxt), &q, &e);
    shg_cluster_data d = {4, 1, ctx, occ, sum, sq, floor};
    /* gain by hand: root var = 1.25, children var = 0.25 each (occ 200) */
    double Lroot = -0.5 * 400 * (1 + log(2 * M_PI * 1.25));
    double Lchild = -0.5 * 200 * (1 + log(2 * M_PI * 0.25));
    double gain = 2 * Lchild - Lroot;
    CHECK_NEAR(shg_node_ll(1, (double[]){400}, (double[]){0}, (double[]){500}, floor), Lroot, 1e-9);
    /* MDL threshold alpha * 1/2 * K * log(400), K = 2 */
    double unit = 0.5 * 2 * log(400.0);
    shg_cluster_opts o = {gain / unit * 0.999, 10};
    shg_tree *t = NULL;
    int leaf[4];
    shg_cluster_report rep;
    CHECK(shg_tree_build(&d, q, &o, &t, leaf, &rep, &e) == SHG_OK, "%s", e.msg);
    if (t) {
        CHECK(t->node[0].question == 1, "root asks C-gc (question %d)", t->node[0].question);
        CHECK(t->nleaves == 2, "one split only (%d leaves)", t->nleaves);
        CHECK(leaf[0] == leaf[1] && leaf[2] == leaf[3] && leaf[0] != leaf[2], "grouping");
        CHECK_NEAR(rep.final_ll - rep.root_ll, gain, 1e-6);
        CHECK_NEAR(rep.threshold, gain * 0.999, 1e-6);
        /* every context, seen or not, reaches one leaf */
        CHECK(shg_tree_find(t, q, "x-g+y") == leaf[0] && shg_tree_find(t, q, "x-z+y") == leaf[2],
              "unseen contexts routed");
        CHECK(shg_tree_validate(t, q->n, &e) == SHG_OK, "%s", e.msg);
        shg_tree_free(t);
    }
    /* MDL just above the gain: no split */
    o.mdl_alpha = gain / unit * 1.001;
    CHECK(shg_tree_build(&d, q, &o, &t, leaf, &rep, &e) == SHG_OK, "%s", e.msg);
    if (t) {
        CHECK(t->nleaves == 1, "MDL stops the split (%d leaves)", t->nleaves);
        shg_tree_free(t);
    }
    /* minimum occupancy: a child of 200 is not allowed under min_occ 201 */
    o = (shg_cluster_opts){0, 201};
    CHECK(shg_tree_build(&d, q, &o, &t, leaf, &rep, &e) == SHG_OK, "%s", e.msg);
    if (t) {
        CHECK(t->nleaves == 1, "min occupancy stops the split (%d leaves)", t->nleaves);
        shg_tree_free(t);
    }
    /* alpha 0, min_occ 1: grows until no question separates anything more:
     * C-g splits {g} from {c}, C-gp splits p from q: 4 leaves */
    o = (shg_cluster_opts){0, 1};
    for (int i = 0; i < 4; i++)
        sum[i] += i * 3.0; /* make every item distinct */
    CHECK(shg_tree_build(&d, q, &o, &t, leaf, &rep, &e) == SHG_OK, "%s", e.msg);
    if (t) {
        CHECK(t->nleaves == 4 && rep.splits == 3, "%d leaves", t->nleaves);
        CHECK(leaf[0] != leaf[1] && leaf[2] != leaf[3], "all separated");
        shg_tree_free(t);
    }
    shg_qset_free(q);
}

static void test_tree_validate_rejects(void)
{
    shg_tree *t = NULL;
    shg_tree_new(3, &t);
    t->nleaves = 2;
    t->node[0] = (shg_tree_node){0, 1, 2, -1};
    t->node[1] = (shg_tree_node){-1, 0, 0, 0};
    t->node[2] = (shg_tree_node){-1, 0, 0, 1};
    shg_err e;
    CHECK(shg_tree_validate(t, 1, &e) == SHG_OK, "valid: %s", e.msg);
    CHECK(shg_tree_validate(t, 0, &e) != SHG_OK, "question out of range");
    t->node[0].no = 1;
    CHECK(shg_tree_validate(t, 1, &e) != SHG_OK, "node reached twice");
    t->node[0].no = 0;
    CHECK(shg_tree_validate(t, 1, &e) != SHG_OK, "cycle");
    t->node[0].no = 2;
    t->node[2].leaf = 0;
    CHECK(shg_tree_validate(t, 1, &e) != SHG_OK, "leaf numbered twice");
    shg_tree_free(t);
}

CHECK_MAIN("tree", T(test_glob_and_context), T(test_qset_parse), T(test_expected_split),
           T(test_tree_validate_rejects))
