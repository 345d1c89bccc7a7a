/* bench_contact.c - what keeping the hand out of itself costs: synthesis
 * with the non-penetration constraints (the default) against the same
 * request with them off (allow_penetration), in the same process, on
 * three models: the six-shape corpus the contact check was first measured
 * on (#34's fixture), the default model (the shape protocol, as `make
 * model` trains it) and a six-shape corpus whose fists have the thumb
 * inside the middle finger (test_contact.c), trained as it is
 * (--keep-penetration: the solver's worst case) and as `shigusa train`
 * trains it by default, its recording cleaned first (clean.h).  Median of repeated runs;
 * prints a Markdown table, then #34's targets and whether each is met
 * (reported, not a failure: the bench measures); `make bench` runs it. */
#include "bench_util.h"
#include "check.h"
#include "rng.h"
#include "synth.h"
#include "train_util.h"

static double time_one(const shg_model *m, const shg_synth_label *l, int n, shg_synth_opts *o,
                       shg_synth_ws *ws, int runs, int *T)
{
    double v[64];
    for (int i = 0; i < runs; i++) {
        shg_synth_result *r = NULL;
        shg_err e;
        double t0 = bench_now();
        if (shg_synthesize(m, l, n, o, ws, &r, &e) != SHG_OK) {
            fprintf(stderr, "bench_contact: %s\n", e.msg);
            exit(1);
        }
        v[i] = (bench_now() - t0) * 1e3;
        *T = r->nframes;
        shg_synth_result_free(r);
    }
    return bench_median(v, runs);
}

/* ms with and without the check, frames, per request k (4) and gv */
typedef struct {
    double on[4][2], off[4][2];
    int T[4][2];
} bench_res;

static void bench_model(const char *name, const shg_model *m, shg_synth_ws *ws, bench_res *res)
{
    shg_rng rng;
    shg_rng_seed(&rng, 13);
    static const char *const L[6] = {"g", "c", "p", "1", "3", "4"};
    char random200[1200];
    int pos = 0;
    for (int i = 0; i < 200; i++)
        pos += snprintf(random200 + pos, sizeof random200 - (size_t)pos, "%s ", L[shg_rng_int(&rng, 6)]);
    const char *texts[4] = {"p", "c p c", "g 1 c 3 4 p", random200};
    const char *names[4] = {"p", "c p c", "g 1 c 3 4 p", "200 random labels"};
    for (int k = 0; k < 4; k++) {
        shg_synth_label *l = NULL;
        int n = 0;
        shg_err e;
        shg_labels_parse(texts[k], 1000, &l, &n, &e);
        for (int gv = 0; gv < 2; gv++) {
            shg_synth_opts o;
            shg_synth_default_opts(&o);
            o.gv = gv;
            int iters = 0, frames = 0, T = 0;
            long work = 0;
            o.contact_iters = &iters;
            o.contact_frames = &frames;
            o.contact_work = &work;
            int runs = k == 3 ? 5 : 31;
            double on = time_one(m, l, n, &o, ws, runs, &T);
            int it_on = iters, fr_on = frames;
            long wk_on = work;
            o.allow_penetration = 1;
            double off = time_one(m, l, n, &o, ws, runs, &T);
            printf("| %s | %s%s | %d | %d | %d | %.1f | %.2f | %.3f | %.3f | %.1fx |\n", name,
                   names[k], gv ? ", GV" : "", T, fr_on, it_on, (double)wk_on / T,
                   (on - off) * 1e3 / T, off, on, on / off);
            res->on[k][gv] = on;
            res->off[k][gv] = off;
            res->T[k][gv] = T;
        }
        free(l);
    }
}

static int targets_met, targets_n;

static void target(const char *measure, const char *model, double value, double limit)
{
    int met = value <= limit;
    targets_met += met;
    targets_n++;
    printf("| %s | %s | %.1fx | <= %.1fx | %s |\n", measure, model, value, limit,
           met ? "met" : "not met");
}

/* (contact - plain) per frame, 200 labels against the paper request */
static double per_frame(const bench_res *r)
{
    double a = (r->on[3][0] - r->off[3][0]) / r->T[3][0];
    double b = (r->on[2][0] - r->off[2][0]) / r->T[2][0];
    return a / b;
}

static void targets_of(const char *model, const bench_res *r, int penetrating)
{
    if (penetrating) {
        target("contact / plain, g 1 c 3 4 p", model, r->on[2][0] / r->off[2][0], 15);
        target("contact / plain, 200 random labels", model, r->on[3][0] / r->off[3][0], 15);
        return;
    }
    target("contact / plain, g 1 c 3 4 p", model, r->on[2][0] / r->off[2][0], 2);
    target("contact / plain, 200 random labels", model, r->on[3][0] / r->off[3][0], 3);
    target("contact / plain with GV, g 1 c 3 4 p", model, r->on[2][1] / r->off[2][1], 2);
    target("contact / plain with GV, 200 random labels", model, r->on[3][1] / r->off[3][1], 2);
    target("contact cost per frame, 200 labels / g 1 c 3 4 p", model, per_frame(r), 1.2);
}

int main(void)
{
    shg_err e;
    shg_model *six = util_train_default(NULL);
    shg_model *def = util_train_protocol(&e);
    shg_model *bad = util_train_on_kept(util_penetrating_recording(), NULL, 1);
    shg_model *cleaned = util_train_on(util_penetrating_recording(), NULL);
    if (!six || !def || !bad || !cleaned)
        return 1;
    shg_synth_ws *ws = NULL;
    shg_synth_ws_new(&ws);
    printf("| model | request | frames | frames constrained | ADMM iterations | work / frame | "
           "contact us / frame | unconstrained ms | constrained ms | ratio |\n"
           "|---|---|---:|---:|---:|---:|---:|---:|---:|---:|\n");
    bench_res r6, rd, rb, rc;
    bench_model("six-shape corpus", six, ws, &r6);
    bench_model("default (protocol)", def, ws, &rd);
    bench_model("penetrating corpus, kept", bad, ws, &rb);
    bench_model("penetrating corpus, cleaned", cleaned, ws, &rc);
    printf("\nThe training's probe (contact_work_per_frame; the cost estimate's contact "
           "factor, docs/daemon.md): six-shape %.2f, default %.2f, penetrating kept %.2f, "
           "cleaned %.2f\n",
           shg_model_contact_work(six), shg_model_contact_work(def), shg_model_contact_work(bad),
           shg_model_contact_work(cleaned));
    printf("\n#34's targets (in-process, this run; the HTTP ones: scripts/bench-http.sh)\n\n"
           "| measure | model | now | target | |\n|---|---|---:|---:|---|\n");
    targets_of("six-shape corpus", &r6, 0);
    targets_of("default (protocol)", &rd, 0);
    targets_of("penetrating corpus, kept", &rb, 1);
    targets_of("penetrating corpus, cleaned", &rc, 1);
    printf("\n%d of %d targets met\n", targets_met, targets_n);
    shg_synth_ws_free(ws);
    shg_model_free(six);
    shg_model_free(def);
    shg_model_free(bad);
    shg_model_free(cleaned);
    return 0;
}
