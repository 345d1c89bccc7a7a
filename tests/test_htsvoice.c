/* test_htsvoice.c - hts_engine_API 1.10 as the judge of the whole model:
 * it loads the exported voice (shigusa export --htsvoice) and, given only
 * the label file (shigusa synth -f lab), generates durations and angles;
 * they must equal `shigusa synth --mode paper` (the paper's method, which
 * is what HTS means) for the default model: durations frame for frame,
 * angles to 1e-6 relative (the voice holds float32), on g 1 c 3 4 p, the
 * six single labels and 50 random sequences with the unseen labels; with
 * GV on g 1 c 3 4 p and 10 random sequences. */
#include <HTS_engine.h>
#include "hts_private.h"
#include <unistd.h>

#include "check.h"
#include "htsvoice.h"
#include "mlpg.h"
#include "output.h"
#include "rng.h"
#include "synth.h"
#include "train_util.h"


static shg_model *model;
static shg_synth_ws *ws;
static char voice[64];
static HTS_Engine engine;
static int loaded;

static void test_export_loads(void)
{
    model = util_train_default(NULL);
    shg_synth_ws_new(&ws);
    CHECK(model != NULL, "default model");
    CHECK_NEED(model && ws, "the default model (test_export_loads)");
    shg_dbuf b;
    shg_dbuf_init(&b, (size_t)1 << 28);
    shg_err e;
    shg_err_clear(&e);
    CHECK(shg_htsvoice_write(model, 1, &b, &e) == SHG_OK, "%s", e.msg);
    snprintf(voice, sizeof voice, "/tmp/shg-voice-%ld.htsvoice", (long)getpid());
    FILE *f = fopen(voice, "wb");
    CHECK(f && fwrite(b.data, 1, b.len, f) == b.len && fclose(f) == 0, "write %s", voice);
    shg_dbuf_clear(&b);
    HTS_Engine_initialize(&engine);
    char *voices[1] = {voice};
    loaded = HTS_Engine_load(&engine, voices, 1) == TRUE;
    CHECK(loaded, "HTS_Engine_load accepts the voice");
    if (loaded) {
        CHECK(HTS_Engine_get_nstate(&engine) == SHG_NSTATE, "5 states");
        CHECK(HTS_Engine_get_nvoices(&engine) == 1, "one voice");
        CHECK(HTS_Engine_get_fperiod(&engine) == 1000 &&
                  HTS_Engine_get_sampling_frequency(&engine) == 30000,
              "30 fps as 30000 samples / 1000");
    }
}

typedef struct {
    double worst_rel, worst_rel32;
    int cases, dur_mismatch;
} tally;

/* shigusa's MLPG + GV on the pdfs of r rounded to float32 as the voice
 * holds them, against hts_engine's x */
static double float_gv_rel(const shg_synth_result *r, const double *x, size_t T)
{
    size_t V = (size_t)SHG_NWIN * SHG_NCHAN;
    double *mean = malloc(T * V * sizeof *mean), *ivar = malloc(T * V * sizeof *ivar),
           *y = malloc(T * SHG_NCHAN * sizeof *y);
    for (size_t t = 0; t < T; t++)
        for (size_t k = 0; k < V; k++) {
            double v = r->pdf[t * 2 * V + V + k];
            mean[t * V + k] = (float)r->pdf[t * 2 * V + k];
            ivar[t * V + k] = isinf(v) ? 0 : 1.0 / (float)v;
        }
    const double *gm, *gv;
    shg_model_gv(model, &gm, &gv);
    double m32[SHG_NCHAN], p32[SHG_NCHAN];
    for (int c = 0; c < SHG_NCHAN; c++) {
        m32[c] = (float)gm[c];
        p32[c] = (float)(1.0 / gv[c]);
    }
    shg_mlpg_ws *w = NULL;
    shg_mlpg_ws_new(&w);
    shg_err e;
    double rel = 1;
    if (shg_mlpg(w, shg_model_windows(model), (int)T, SHG_NCHAN, mean, ivar, m32, p32, y, &e) ==
        SHG_OK)
        rel = check_max_rel(x, y, T * SHG_NCHAN);
    shg_mlpg_ws_free(w);
    free(mean), free(ivar), free(y);
    return rel;
}

/* One case: shigusa --mode paper vs hts_engine on the label file. */
static void judge(const char *text, int gv, tally *tl)
{
    shg_synth_label *l = NULL;
    int n = 0;
    shg_err e;
    shg_err_clear(&e);
    shg_synth_result *r = NULL;
    shg_synth_opts o;
    shg_synth_default_opts(&o);
    o.mode = SHG_SYNTH_PAPER;
    o.gv = gv;
    o.keep_pdf = gv;
    if (shg_labels_parse(text, 1000, &l, &n, &e) || shg_synthesize(model, l, n, &o, ws, &r, &e)) {
        CHECK(0, "'%s': %s", text, e.msg);
        free(l);
        return;
    }
    free(l);
    shg_dbuf lab;
    shg_dbuf_init(&lab, 1 << 20);
    shg_result_write(r, NULL, SHG_FMT_LAB, 0, &lab);
    char *lines[1000];
    int nl = 0;
    for (char *p = lab.data, *q; p < lab.data + lab.len && nl < 1000; p = q + 1) {
        q = strchr(p, '\n');
        *q = '\0';
        lines[nl++] = p;
    }
    HTS_Boolean ok = HTS_Engine_generate_state_sequence_from_strings(&engine, lines, (size_t)nl);
    CHECK(ok, "'%s': state sequence", text);
    int dur_ok = 1;
    for (int k = 0; ok && k < n; k++)
        for (int i = 0; i < SHG_NSTATE; i++)
            dur_ok &= HTS_Engine_get_state_duration(&engine, (size_t)(k * SHG_NSTATE + i)) ==
                      (size_t)r->seg[k].dur[i];
    tl->dur_mismatch += !dur_ok;
    CHECK(dur_ok, "'%s' gv %d: state durations frame for frame", text, gv);
    if (ok && dur_ok) {
        if (!gv) /* the voice has GV: switch it off for every state, as no-GV synthesis */
            for (int s = 0; s < SHG_NSTREAM; s++)
                for (int q = 0; q < n * SHG_NSTATE; q++)
                    HTS_SStreamSet_set_gv_switch(&engine.sss, (size_t)s, (size_t)q, FALSE);
        ok = HTS_Engine_generate_parameter_sequence(&engine);
        CHECK(ok, "'%s': parameter sequence", text);
        size_t T = ok ? HTS_PStreamSet_get_total_frame(&engine.pss) : 0;
        CHECK(T == (size_t)r->nframes, "'%s': %zu frames, shigusa %d", text, T, r->nframes);
        if (ok && T == (size_t)r->nframes) {
            double *x = malloc(T * SHG_NCHAN * sizeof *x);
            for (size_t t = 0; t < T; t++)
                for (int s = 0; s < SHG_NSTREAM; s++)
                    for (int c = 0; c < 9; c++)
                        x[t * SHG_NCHAN + (size_t)(s * 9 + c)] =
                            HTS_PStreamSet_get_parameter(&engine.pss, (size_t)s, t, (size_t)c);
            double rel = check_max_rel(x, r->angles, T * SHG_NCHAN);
            if (rel > tl->worst_rel)
                tl->worst_rel = rel;
            if (!gv) {
                CHECK(rel < 1e-6, "'%s': relative difference %.3g", text, rel);
            } else {
                /* GV's 5 nonlinear steps (the step size follows comparisons
                 * of the objective) carry the float32 rounding of the voice
                 * further; on the float32 values themselves shigusa's GV is
                 * hts_engine's to rounding */
                CHECK(rel < 1e-4, "'%s' gv: relative difference %.3g", text, rel);
                double r32 = float_gv_rel(r, x, T);
                if (r32 > tl->worst_rel32)
                    tl->worst_rel32 = r32;
                CHECK(r32 < 1e-9, "'%s' gv on the voice's float32 values: %.3g", text, r32);
            }
            free(x);
        }
    }
    tl->cases++;
    HTS_Engine_refresh(&engine);
    shg_dbuf_clear(&lab);
    shg_synth_result_free(r);
}

static void random_text(shg_rng *g, int minlen, char *buf, size_t cap)
{
    static const char *const L[6] = {"g", "c", "p", "1", "3", "4"};
    int n = minlen + shg_rng_int(g, 12 - minlen + 1);
    size_t at = 0;
    for (int k = 0; k < n && at + 3 < cap; k++)
        at += (size_t)snprintf(buf + at, cap - at, "%s%s", k ? " " : "", L[shg_rng_int(g, 6)]);
}

static void test_same_as_shigusa(void)
{
    CHECK_NEED(loaded, "the exported voice, loaded by hts_engine_API (test_export_loads)");
    tally tl = {0};
    judge("g 1 c 3 4 p", 0, &tl);
    static const char *const singles[6] = {"g", "c", "p", "1", "3", "4"};
    for (int i = 0; i < 6; i++)
        judge(singles[i], 0, &tl);
    shg_rng g;
    shg_rng_seed(&g, 2026);
    for (int i = 0; i < 50; i++) {
        char text[64];
        random_text(&g, 1, text, sizeof text);
        judge(text, 0, &tl);
    }
    printf("  plain: %d cases, worst relative difference %.3g, %d duration mismatches\n",
           tl.cases, tl.worst_rel, tl.dur_mismatch);
    tally tg = {0};
    judge("g 1 c 3 4 p", 1, &tg);
    for (int i = 0; i < 10; i++) {
        char text[64];
        random_text(&g, 3, text, sizeof text);
        judge(text, 1, &tg);
    }
    printf("  GV: %d cases, worst relative difference %.3g (%.3g on the voice's float32 values)\n",
           tg.cases, tg.worst_rel, tg.worst_rel32);
    HTS_Engine_clear(&engine);
    unlink(voice);
    shg_synth_ws_free(ws);
    shg_model_free(model);
}

CHECK_MAIN("htsvoice", FIXTURE(test_export_loads), T(test_same_as_shigusa))
