/* test_config.c - the configuration table: defaults, the shipped file,
 * errors naming file, line and key, overrides and reload rules. */
#include "check.h"
#include "config.h"

static void test_defaults_and_shipped_file(void)
{
    shg_config d, f;
    shg_config_defaults(&d);
    CHECK(!strcmp(d.listen_address, "127.0.0.1"), "binds to loopback by default");
    CHECK(d.port == 8080 && d.workers == 0 && d.queue_size == 64 && d.max_body_bytes == 1048576,
          "defaults");
    shg_err e;
    shg_err_clear(&e);
    shg_config_defaults(&f);
    CHECK(shg_config_load(&f, "config/shigusad.conf", &e) == SHG_OK, "shipped file: %s", e.msg);
    CHECK(!memcmp(&d, &f, sizeof d), "the shipped file holds exactly the defaults");
    /* print -> parse round trip */
    shg_dbuf b;
    shg_dbuf_init(&b, 1 << 20);
    shg_config_print(&d, &b);
    shg_config g;
    shg_config_defaults(&g);
    g.port = 1;
    CHECK(shg_config_parse(&g, b.data, b.len, "printed", &e) == SHG_OK, "%s", e.msg);
    CHECK(!memcmp(&d, &g, sizeof d), "printed configuration parses back");
    shg_dbuf_clear(&b);
}

static void test_errors(void)
{
    static const struct {
        const char *text, *msg;
        int line;
    } bad[] = {
        {"port = 8081\nprot = 1\n", "t.conf:2: unknown key 'prot'", 2},
        {"port = 70000\n", "t.conf:1: key 'port': '70000' is outside [0, 65535]", 1},
        {"port = eighty\n", "not an integer", 1},
        {"workers = -1\n", "outside", 1},
        {"max_label_seconds = abc\n", "not a number", 1},
        {"log_requests = maybe\n", "not true or false", 1},
        {"\n\nport 8080\n", "t.conf:3: expected 'key = value'", 3},
        {"port = 1\nport = 2\n", "set twice", 2},
        {"model = \"unterminated\n", "unbalanced quote", 1},
        {" = 5\n", "missing key", 1},
    };
    for (size_t i = 0; i < sizeof bad / sizeof bad[0]; i++) {
        shg_config c;
        shg_config_defaults(&c);
        shg_err e;
        shg_err_clear(&e);
        CHECK(shg_config_parse(&c, bad[i].text, strlen(bad[i].text), "t.conf", &e) == SHG_EINVAL,
              "case %zu accepted", i);
        CHECK(strstr(e.msg, bad[i].msg) != NULL, "case %zu: '%s' lacks '%s'", i, e.msg, bad[i].msg);
        CHECK(e.line == bad[i].line, "case %zu: line %d", i, e.line);
    }
    shg_config c;
    shg_config_defaults(&c);
    shg_err e;
    CHECK(shg_config_load(&c, "/nonexistent.conf", &e) != SHG_OK && strstr(e.msg, "nonexistent"),
          "missing file named");
}

static void test_values(void)
{
    shg_config c;
    shg_config_defaults(&c);
    shg_err e;
    const char *t = "# comment\nport = 9000   # trailing comment\nmodel = \"/a b/#c.shg\"\n"
                    "log_requests = no\nmax_label_seconds = 2.5\ncors_origins = \"http://a http://b\"\n";
    CHECK(shg_config_parse(&c, t, strlen(t), "t", &e) == SHG_OK, "%s", e.msg);
    CHECK(c.port == 9000 && !strcmp(c.model, "/a b/#c.shg") && c.log_requests == 0 &&
              c.max_label_seconds == 2.5 && !strcmp(c.cors_origins, "http://a http://b"),
          "values");
    CHECK(shg_config_set(&c, "port", "0", "--port", 0, &e) == SHG_OK && c.port == 0, "override");
    CHECK(shg_config_set(&c, "nope", "1", "--set", 0, &e) == SHG_EINVAL && strstr(e.msg, "--set"),
          "override of an unknown key: %s", e.msg);
}

static void test_reload_rules(void)
{
    CHECK(shg_config_reloadable("model") == 1 && shg_config_reloadable("port") == 0 &&
              shg_config_reloadable("nope") == -1,
          "reloadable flags");
    shg_config cur, next;
    shg_config_defaults(&cur);
    next = cur;
    next.port = 9999;
    next.max_labels = 5;
    snprintf(next.model, sizeof next.model, "/m2.shg");
    shg_dbuf ch;
    shg_dbuf_init(&ch, 1024);
    CHECK(shg_config_apply_reload(&cur, &next, &ch) == 1, "one restart-only key changed");
    CHECK(ch.data && !strcmp(ch.data, "port"), "named: %s", ch.data ? ch.data : "");
    CHECK(cur.port == 8080 && cur.max_labels == 5 && !strcmp(cur.model, "/m2.shg"),
          "reloadable applied, the other kept");
    shg_dbuf_clear(&ch);
}

CHECK_MAIN("config", T(test_defaults_and_shipped_file), T(test_errors), T(test_values),
           T(test_reload_rules))
