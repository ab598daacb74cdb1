/* Drives every call of roadmap_monitor_capi.h, each bad input included, against the
 * reference space of docs/metrics.md §4 (the unit square, a wall with a door). Prints the events it
 * sent and each checkpoint's report as JSON lines, for tests/capi.rs to replay through the
 * Rust monitor; a failed expectation prints "FAIL ..." and exits 1. */
#include "roadmap_monitor_capi.h"

#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

typedef struct box { double lower[2], upper[2]; } box;
static const box WALLS[2] = {{{0.45, 0.0}, {0.55, 0.4}}, {{0.45, 0.6}, {0.55, 1.0}}};

/* The closed segment p-q meets the closed box: the same slab test as the Rust BoxesSpace. */
static int meets(const box *b, const double *p, const double *q, size_t d) {
    double enter = 0.0, exit = 1.0;
    for (size_t i = 0; i < d; i++) {
        double delta = q[i] - p[i];
        if (delta == 0.0) {
            if (p[i] < b->lower[i] || p[i] > b->upper[i]) return 0;
            continue;
        }
        double t0 = (b->lower[i] - p[i]) / delta, t1 = (b->upper[i] - p[i]) / delta;
        if (t0 > t1) { double t = t0; t0 = t1; t1 = t; }
        if (t0 > enter) enter = t0;
        if (t1 < exit) exit = t1;
        if (enter > exit) return 0;
    }
    return 1;
}

typedef struct planner {
    long calls;
    long fail_after; /* < 0: never */
} planner;

static int free_segment(const double *p, const double *q) {
    for (int i = 0; i < 2; i++)
        if (meets(&WALLS[i], p, q, 2)) return 0;
    return 1;
}

/* The monitor's callback: counts its calls and fails (-7) from call fail_after on. */
static int visible(void *user, const double *p, const double *q, size_t d) {
    planner *pl = (planner *)user;
    if (d != 2) return -2;
    if (pl->fail_after >= 0 && pl->calls >= pl->fail_after) return -7;
    pl->calls++;
    return free_segment(p, q);
}

static int failures = 0;
#define EXPECT(call, status)                                                              \
    do {                                                                                  \
        rm_status got_ = (call);                                                          \
        if (got_ != (status)) {                                                           \
            printf("FAIL line %d: %s gave %d, expected %d (%s)\n", __LINE__, #call,       \
                   (int)got_, (int)(status), rm_last_error());                            \
            failures++;                                                                   \
        } else if ((status) != RM_OK && rm_last_error()[0] == '\0') {                     \
            printf("FAIL line %d: %s refused without a message\n", __LINE__, #call);      \
            failures++;                                                                   \
        } else if ((status) == RM_OK && rm_last_error()[0] != '\0') {                     \
            printf("FAIL line %d: %s kept a stale message\n", __LINE__, #call);           \
            failures++;                                                                   \
        }                                                                                 \
    } while (0)
#define CHECK(cond)                                                                       \
    do {                                                                                  \
        if (!(cond)) {                                                                    \
            printf("FAIL line %d: %s\n", __LINE__, #cond);                                \
            failures++;                                                                   \
        }                                                                                 \
    } while (0)

static const double LOWER[2] = {0.0, 0.0}, UPPER[2] = {1.0, 1.0};

static void base_options(rm_options *o, planner *pl) {
    EXPECT(rm_options_default(o), RM_OK);
    o->dimension = 2;
    o->visible = visible;
    o->user = pl;
    o->lower = LOWER;
    o->upper = UPPER;
    o->sample_witnesses = 40;
    o->seed = 7;
}

static void print_report(const rm_checkpoint *c) {
    const rm_figures *f = &c->numbers.figures;
    printf("{\"report\": {\"checkpoint\": %llu, \"nodes\": %llu, \"edges\": %llu, "
           "\"components\": %llu, \"usable_components\": %llu, \"largest_component\": %llu, "
           "\"witnesses\": %llu, \"witness_connectable\": %llu, \"coverage\": %.17g, "
           "\"witness_queries\": %llu, \"connectivity\": %.17g, \"efficiency\": %.17g, "
           "\"coverage_low\": %.17g, \"coverage_high\": %.17g, \"connectivity_low\": %.17g, "
           "\"connectivity_high\": %.17g, \"revealing\": %llu, \"trapped\": %llu, "
           "\"new_nodes\": %llu, \"oracle_calls\": %llu, \"ruled_out_chance\": %.17g, "
           "\"quiet_nodes\": %llu, \"witness_unreached\": %llu, \"converged\": %s, "
           "\"stopped_by\": ",
           (unsigned long long)c->numbers.checkpoint, (unsigned long long)f->nodes,
           (unsigned long long)f->edges, (unsigned long long)f->components,
           (unsigned long long)f->usable_components, (unsigned long long)f->largest_component,
           (unsigned long long)f->witnesses, (unsigned long long)f->witness_connectable,
           f->coverage, (unsigned long long)f->witness_queries, f->connectivity, f->efficiency,
           f->coverage_low, f->coverage_high, f->connectivity_low, f->connectivity_high,
           (unsigned long long)c->numbers.revealing, (unsigned long long)c->numbers.trapped,
           (unsigned long long)c->numbers.new_nodes, (unsigned long long)c->numbers.oracle_calls,
           c->numbers.ruled_out_chance, (unsigned long long)c->numbers.quiet_nodes,
           (unsigned long long)c->numbers.witness_unreached, c->converged ? "true" : "false");
    if (c->stopped) printf("\"%s\"}}\n", c->stopped_by); else printf("null}}\n");
}

/* A deterministic cloud of free points (a Weyl sequence). */
static void point(int i, double *q) {
    q[0] = fmod(0.013 + i * 0.6180339887498949, 1.0);
    q[1] = fmod(0.029 + i * 0.7548776662466927, 1.0);
}


/* {"refused": message} with the message escaped as a JSON string. */
static void print_refusal(const char *message) {
    printf("{\"refused\": \"");
    for (const char *c = message; *c; c++) {
        if (*c == '"' || *c == '\\') putchar('\\');
        if ((unsigned char)*c >= 0x20) putchar(*c);
    }
    printf("\"}\n");
}

static void bad_creates(void) {
    planner pl = {0, -1};
    rm_options o;
    rm_monitor *m = (rm_monitor *)&pl; /* must be reset to NULL on failure */
    EXPECT(rm_options_default(NULL), RM_ERR_NULL);
    base_options(&o, &pl);
    EXPECT(rm_monitor_create(NULL, &m), RM_ERR_NULL);
    CHECK(m == NULL);
    EXPECT(rm_monitor_create(&o, NULL), RM_ERR_NULL);
#define BAD_CREATE(field_change, status)                                                  \
    do {                                                                                  \
        base_options(&o, &pl);                                                            \
        field_change;                                                                     \
        m = (rm_monitor *)&pl;                                                            \
        EXPECT(rm_monitor_create(&o, &m), status);                                        \
        CHECK(m == NULL);                                                                 \
        print_refusal(rm_last_error());                                                   \
    } while (0)
    BAD_CREATE(o.visible = NULL, RM_ERR_NULL);
    BAD_CREATE(o.dimension = 0, RM_ERR_CONFIG);
    BAD_CREATE(o.upper = NULL, RM_ERR_CONFIG);
    static const double inverted[2] = {2.0, 0.0};
    BAD_CREATE(o.lower = inverted, RM_ERR_CONFIG);
    static const double nan_bound[2] = {NAN, 0.0};
    BAD_CREATE(o.lower = nan_bound, RM_ERR_CONFIG);
    BAD_CREATE((o.lower = NULL, o.upper = NULL), RM_ERR_CONFIG); /* sampling needs bounds */
    static const double two[4] = {0.1, 0.1, 0.9, 0.9};
    BAD_CREATE((o.witnesses = two, o.witness_count = 2), RM_ERR_CONFIG); /* and sampling */
    BAD_CREATE((o.sample_witnesses = 0, o.witness_count = 2), RM_ERR_NULL);
    static const double nan_witness[4] = {0.1, 0.1, 0.9, NAN};
    BAD_CREATE((o.sample_witnesses = 0, o.witnesses = nan_witness, o.witness_count = 2),
               RM_ERR_NOT_FINITE);
    static const double outside[4] = {0.1, 0.1, 1.5, 0.5};
    BAD_CREATE((o.sample_witnesses = 0, o.witnesses = outside, o.witness_count = 2),
               RM_ERR_OUT_OF_BOUNDS);
    BAD_CREATE(o.criterion = "fastest", RM_ERR_CONFIG);
    BAD_CREATE(o.criterion = "confident:delta=2", RM_ERR_CONFIG);
    BAD_CREATE(o.criterion = "\xff\xfe", RM_ERR_CONFIG);
    BAD_CREATE(o.confidence = 1.0, RM_ERR_CONFIG);
    BAD_CREATE(o.usable_fraction = NAN, RM_ERR_CONFIG);
    BAD_CREATE(o.usable_basis = 5, RM_ERR_CONFIG);
    BAD_CREATE(pl.fail_after = 3, RM_ERR_CALLBACK); /* the sampler asks visible(q, q) */
    pl.fail_after = -1;
    /* Good options after all these: a monitor. */
    base_options(&o, &pl);
    EXPECT(rm_monitor_create(&o, &m), RM_OK);
    CHECK(m != NULL);
    rm_monitor_free(m);
    rm_monitor_free(NULL);
}

/* Bad calls on a live monitor: each refused, nothing changed. */
static void bad_calls(rm_monitor *m) {
    uint64_t nodes, edges, calls, nodes2, edges2, calls2;
    EXPECT(rm_monitor_counts(m, &nodes, &edges, &calls), RM_OK);
    double ok[2] = {0.2, 0.5}, wide[3] = {0.2, 0.5, 0.5}, nan[2] = {0.2, NAN},
           out[2] = {1.2, 0.5}, inf[2] = {INFINITY, 0.1};
    EXPECT(rm_monitor_add_node(NULL, 9000, ok, 2), RM_ERR_NULL);
    EXPECT(rm_monitor_add_node(m, 9000, NULL, 2), RM_ERR_NULL);
    EXPECT(rm_monitor_add_node(m, 9000, wide, 3), RM_ERR_DIMENSION);
    EXPECT(rm_monitor_add_node(m, 9000, ok, 1), RM_ERR_DIMENSION);
    EXPECT(rm_monitor_add_node(m, 9000, ok, 0), RM_ERR_DIMENSION);
    EXPECT(rm_monitor_add_node(m, 9000, nan, 2), RM_ERR_NOT_FINITE);
    EXPECT(rm_monitor_add_node(m, 9000, inf, 2), RM_ERR_NOT_FINITE);
    EXPECT(rm_monitor_add_node(m, 9000, out, 2), RM_ERR_OUT_OF_BOUNDS);
    EXPECT(rm_monitor_add_node(m, 0, ok, 2), RM_ERR_DUPLICATE_ID);
    uint64_t ids[3] = {9001, 9002, 9003};
    double qs[6] = {0.2, 0.5, 0.2, NAN, 0.3, 0.5};
    EXPECT(rm_monitor_add_nodes(m, ids, qs, 3, 2), RM_ERR_NOT_FINITE);
    uint64_t repeated[3] = {9001, 9002, 9001};
    double fine[6] = {0.2, 0.5, 0.21, 0.5, 0.3, 0.5};
    EXPECT(rm_monitor_add_nodes(m, repeated, fine, 3, 2), RM_ERR_DUPLICATE_ID);
    uint64_t existing[2] = {9001, 0};
    EXPECT(rm_monitor_add_nodes(m, existing, fine, 2, 2), RM_ERR_DUPLICATE_ID);
    EXPECT(rm_monitor_add_nodes(m, NULL, fine, 2, 2), RM_ERR_NULL);
    EXPECT(rm_monitor_add_nodes(m, ids, NULL, 2, 2), RM_ERR_NULL);
    EXPECT(rm_monitor_add_nodes(m, ids, fine, 2, 0), RM_ERR_DIMENSION);
    EXPECT(rm_monitor_add_nodes(m, ids, fine, 2, 3), RM_ERR_DIMENSION);
    EXPECT(rm_monitor_add_nodes(m, ids, fine, 0, 2), RM_OK); /* an empty batch */
    int added = -1;
    EXPECT(rm_monitor_add_edge(m, 0, 123456, &added), RM_ERR_UNKNOWN_NODE);
    CHECK(added == -1);
    EXPECT(rm_monitor_add_edge(m, 0, 0, NULL), RM_ERR_SELF_LOOP);
    EXPECT(rm_monitor_add_edge(NULL, 0, 1, NULL), RM_ERR_NULL);
    uint64_t others[3] = {1, 2, 123456}, n_added = 77;
    EXPECT(rm_monitor_add_edges(m, 0, others, 3, &n_added), RM_ERR_UNKNOWN_NODE);
    CHECK(n_added == 77);
    uint64_t with_self[2] = {1, 0};
    EXPECT(rm_monitor_add_edges(m, 0, with_self, 2, NULL), RM_ERR_SELF_LOOP);
    EXPECT(rm_monitor_add_edges(m, 0, NULL, 2, NULL), RM_ERR_NULL);
    EXPECT(rm_monitor_remove_edge(m, 0, 123456), RM_ERR_UNKNOWN_NODE);
    EXPECT(rm_monitor_remove_node(m, 123456), RM_ERR_UNKNOWN_NODE);
    EXPECT(rm_monitor_remove_node(NULL, 1), RM_ERR_NULL);
    EXPECT(rm_monitor_checkpoint(m, NULL), RM_ERR_NULL);
    EXPECT(rm_monitor_request_checkpoint(NULL), RM_ERR_NULL);
    rm_checkpoint untouched;
    int arrived = 7;
    EXPECT(rm_monitor_latest_report(m, NULL, &arrived), RM_ERR_NULL);
    EXPECT(rm_monitor_latest_report(m, &untouched, NULL), RM_ERR_NULL);
    EXPECT(rm_monitor_latest_report(NULL, &untouched, &arrived), RM_ERR_NULL);
    CHECK(arrived == 7);
    EXPECT(rm_monitor_checkpoint(NULL, NULL), RM_ERR_NULL);
    EXPECT(rm_monitor_figures(m, NULL), RM_ERR_NULL);
    EXPECT(rm_monitor_converged(m, NULL), RM_ERR_NULL);
    EXPECT(rm_monitor_should_stop(m, NULL), RM_ERR_NULL);
    EXPECT(rm_monitor_witnesses(m, NULL, 0, NULL), RM_ERR_NULL);
    EXPECT(rm_monitor_counts(NULL, NULL, NULL, NULL), RM_ERR_NULL);
    EXPECT(rm_monitor_counts(m, &nodes2, &edges2, &calls2), RM_OK);
    CHECK(nodes == nodes2 && edges == edges2 && calls == calls2);
}

/* Streams a PRM-like roadmap: batches of nodes, each joined to the visible ones within
 * 0.25, a removal now and then, a checkpoint per batch. Returns the monitor's last
 * report in *last. */
static int same(const rm_checkpoint *a, const rm_checkpoint *b);

static void stream(rm_monitor *m, int rounds, int print, rm_checkpoint *last) {
    static double qs[2000][2];
    int n = 0;
    for (int round = 0; round < rounds; round++) {
        uint64_t ids[10];
        double batch[20];
        int k = 0;
        for (int tries = 0; k < 10 && tries < 100; tries++) {
            double q[2];
            point(n * 7 + tries + round * 1000, q);
            if (!free_segment(q, q)) continue;
            ids[k] = (uint64_t)(n + k);
            batch[2 * k] = q[0];
            batch[2 * k + 1] = q[1];
            k++;
        }
        EXPECT(rm_monitor_add_nodes(m, ids, batch, (size_t)k, 2), RM_OK);
        for (int j = 0; j < k; j++) {
            qs[n + j][0] = batch[2 * j];
            qs[n + j][1] = batch[2 * j + 1];
            if (print)
                printf("{\"op\": \"node\", \"id\": %llu, \"q\": [%.17g, %.17g]}\n",
                       (unsigned long long)ids[j], batch[2 * j], batch[2 * j + 1]);
        }
        for (int j = 0; j < k; j++) {
            int a = n + j;
            uint64_t others[2000];
            size_t count = 0;
            for (int b = 0; b < a; b++) {
                double dx = qs[a][0] - qs[b][0], dy = qs[a][1] - qs[b][1];
                if (dx * dx + dy * dy < 0.0625 && free_segment(qs[a], qs[b]))
                    others[count++] = (uint64_t)b;
            }
            uint64_t added = 0;
            EXPECT(rm_monitor_add_edges(m, (uint64_t)a, others, count, &added), RM_OK);
            CHECK(added == count);
            if (print)
                for (size_t e = 0; e < count; e++)
                    printf("{\"op\": \"edge\", \"a\": %d, \"b\": %llu}\n", a,
                           (unsigned long long)others[e]);
            if (count > 0) {
                int again = 7;
                EXPECT(rm_monitor_add_edge(m, others[0], (uint64_t)a, &again), RM_OK);
                CHECK(again == 0);
            }
        }
        n += k;
        if (round == 3) {
            /* A lazy planner drops an edge, a pruner a node (which comes back). */
            EXPECT(rm_monitor_remove_node(m, 5), RM_OK);
            double moved[2] = {qs[5][0] + 0.001, qs[5][1]};
            EXPECT(rm_monitor_add_node(m, 5, moved, 2), RM_ERR_DUPLICATE_ID);
            uint64_t back[1] = {5};
            EXPECT(rm_monitor_add_nodes(m, back, moved, 1, 2), RM_ERR_DUPLICATE_ID);
            if (print) printf("{\"op\": \"remove_node\", \"id\": 5}\n");
            int removed = 0;
            for (int b = 0; b < n && !removed; b++)
                for (int c = b + 1; c < n && !removed; c++)
                    if (b != 5 && c != 5 && rm_monitor_remove_edge(m, b, c) == RM_OK) {
                        if (print) printf("{\"op\": \"remove_edge\", \"a\": %d, \"b\": %d}\n", b, c);
                        EXPECT(rm_monitor_remove_edge(m, b, c), RM_ERR_NO_SUCH_EDGE);
                        removed = 1;
                    }
            CHECK(removed);
            EXPECT(rm_monitor_add_nodes(m, back, qs[5], 1, 2), RM_OK);
            if (print)
                printf("{\"op\": \"node\", \"id\": 5, \"q\": [%.17g, %.17g]}\n", qs[5][0], qs[5][1]);
        }
        rm_figures before;
        EXPECT(rm_monitor_figures(m, &before), RM_OK);
        int arrived = 7;
        if (round % 2 == 1) {
            /* Asked for without waiting: in process it is taken at once. */
            EXPECT(rm_monitor_request_checkpoint(m), RM_OK);
            EXPECT(rm_monitor_latest_report(m, last, &arrived), RM_OK);
            CHECK(arrived == 1);
        } else {
            EXPECT(rm_monitor_checkpoint(m, last), RM_OK);
            rm_checkpoint latest;
            EXPECT(rm_monitor_latest_report(m, &latest, &arrived), RM_OK);
            CHECK(arrived == 1 && same(&latest, last));
        }
        CHECK(before.nodes == last->numbers.figures.nodes && before.coverage == last->numbers.figures.coverage);
        if (print) {
            printf("{\"op\": \"checkpoint\"}\n");
            print_report(last);
        }
        int converged = -1, stop = -1;
        EXPECT(rm_monitor_converged(m, &converged), RM_OK);
        EXPECT(rm_monitor_should_stop(m, &stop), RM_OK);
        CHECK(converged == last->converged && stop == last->stopped);
    }
}

static int same(const rm_checkpoint *a, const rm_checkpoint *b) {
    return memcmp(&a->numbers.figures, &b->numbers.figures, sizeof a->numbers.figures) == 0 &&
           a->numbers.revealing == b->numbers.revealing && a->numbers.trapped == b->numbers.trapped &&
           a->numbers.new_nodes == b->numbers.new_nodes && a->numbers.checkpoint == b->numbers.checkpoint &&
           a->converged == b->converged && strcmp(a->stopped_by, b->stopped_by) == 0;
}

int main(void) {
    CHECK(rm_abi_version() == RM_CAPI_VERSION);
    bad_creates();

    planner pl = {0, -1};
    rm_options o;
    base_options(&o, &pl);
    o.criterion = "spec3b:window=2";
    o.node_cap = 1000;
    rm_monitor *m = NULL;
    EXPECT(rm_monitor_create(&o, &m), RM_OK);
    size_t count = 0;
    static double witnesses[80];
    EXPECT(rm_monitor_witnesses(m, NULL, 0, &count), RM_OK);
    CHECK(count == 40);
    EXPECT(rm_monitor_witnesses(m, witnesses, 40, &count), RM_OK);
    printf("{\"witnesses\": [");
    for (size_t i = 0; i < count; i++)
        printf("%s[%.17g, %.17g]", i ? ", " : "", witnesses[2 * i], witnesses[2 * i + 1]);
    printf("]}\n");
    rm_checkpoint last;
    stream(m, 8, 1, &last);
    bad_calls(m);
    rm_monitor_free(m);

    /* A callback error in a checkpoint, with rollback: refused, the monitor as before,
     * and the same run then ends as one that never failed. */
    planner healthy = {0, -1}, flaky = {0, -1};
    rm_monitor *reference = NULL, *rolled = NULL, *poisoned = NULL;
    base_options(&o, &healthy);
    EXPECT(rm_monitor_create(&o, &reference), RM_OK);
    base_options(&o, &flaky);
    o.rollback_on_callback_error = 1;
    EXPECT(rm_monitor_create(&o, &rolled), RM_OK);
    rm_checkpoint a, b;
    stream(reference, 2, 0, &a);
    stream(rolled, 2, 0, &b);
    double corner[2] = {0.05, 0.95};
    EXPECT(rm_monitor_add_node(reference, 100000, corner, 2), RM_OK);
    EXPECT(rm_monitor_add_node(rolled, 100000, corner, 2), RM_OK);
    uint64_t calls_before, calls_after;
    EXPECT(rm_monitor_counts(rolled, NULL, NULL, &calls_before), RM_OK);
    flaky.fail_after = flaky.calls + 2; /* two answers, then an error */
    EXPECT(rm_monitor_checkpoint(rolled, &b), RM_ERR_CALLBACK);
    CHECK(strstr(rm_last_error(), "-7") != NULL);
    EXPECT(rm_monitor_counts(rolled, NULL, NULL, &calls_after), RM_OK);
    CHECK(calls_after == calls_before);
    flaky.fail_after = -1;
    EXPECT(rm_monitor_checkpoint(reference, &a), RM_OK);
    EXPECT(rm_monitor_checkpoint(rolled, &b), RM_OK);
    CHECK(same(&a, &b) && a.numbers.oracle_calls == b.numbers.oracle_calls);
    rm_monitor_free(reference);
    rm_monitor_free(rolled);

    /* Without rollback: refused, then poisoned. */
    planner bad = {0, -1};
    base_options(&o, &bad);
    o.thread_safe = 1; /* the rayon path: failures on worker threads come back too */
    EXPECT(rm_monitor_create(&o, &poisoned), RM_OK);
    stream(poisoned, 1, 0, &a);
    bad.fail_after = bad.calls;
    double q[2] = {0.05, 0.05};
    EXPECT(rm_monitor_add_node(poisoned, 100000, q, 2), RM_OK);
    EXPECT(rm_monitor_checkpoint(poisoned, &a), RM_ERR_CALLBACK);
    EXPECT(rm_monitor_add_node(poisoned, 100001, q, 2), RM_ERR_POISONED);
    CHECK(strstr(rm_last_error(), "free it") != NULL);
    EXPECT(rm_monitor_checkpoint(poisoned, &a), RM_ERR_POISONED);
    int flag;
    EXPECT(rm_monitor_converged(poisoned, &flag), RM_ERR_POISONED);
    rm_monitor_free(poisoned);

    /* The node cap stops the run. */
    planner capped_pl = {0, -1};
    base_options(&o, &capped_pl);
    o.criterion = "none";
    o.node_cap = 20;
    rm_monitor *capped = NULL;
    EXPECT(rm_monitor_create(&o, &capped), RM_OK);
    stream(capped, 3, 0, &a);
    CHECK(a.stopped == 1 && a.converged == 0 && strcmp(a.stopped_by, "node_cap") == 0);
    rm_monitor_free(capped);

    printf("{\"failures\": %d}\n", failures);
    return failures == 0 ? 0 : 1;
}
