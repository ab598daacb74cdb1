/* Drives the sidecar handle of roadmap_monitor_capi.h (rm_monitor_connect) against a real
 * `roadmap-monitor sidecar --scene boxes-2d` process: usage `sidecar SERVICE PID`, PID the
 * sidecar's (this program stops, resumes and finally kills it).
 *
 * - Bad connects: each refused with its status and a message, *out NULL.
 * - The same calls on an in-process handle and a sidecar handle (the sidecar gets the
 *   in-process handle's witnesses): every checkpoint's report equal field for field, bit
 *   for bit; every bad call refused by both with the same status and message, nothing
 *   changed.
 * - What only the sidecar can judge (no bounds at connect) comes back as RM_ERR_REJECTED.
 * - A stopped sidecar: RM_ERR_TIMEOUT, the refused call changes nothing; resumed, all is
 *   well again. A killed sidecar: RM_ERR_DISCONNECTED from every call, quickly.
 *
 * Prints {"compared": n} per checkpoint compared and {"failures": n} at the end; a failed
 * expectation prints "FAIL ..." and the program exits 1. */
#define _POSIX_C_SOURCE 200809L
#include "roadmap_monitor_capi.h"

#include <math.h>
#include <pthread.h>
#include <signal.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <sys/types.h>
#include <time.h>

typedef struct box { double lower[2], upper[2]; } box;
/* The built-in scene boxes-2d (src/space/load.rs). */
static const box OBSTACLES[9] = {
    {{0.30, 0.0}, {0.36, 0.60}},  {{0.30, 0.63}, {0.36, 1.0}}, {{0.64, 0.0}, {0.70, 0.20}},
    {{0.64, 0.225}, {0.70, 1.0}}, {{0.08, 0.15}, {0.22, 0.25}}, {{0.10, 0.55}, {0.18, 0.90}},
    {{0.45, 0.35}, {0.55, 0.45}}, {{0.78, 0.55}, {0.92, 0.62}}, {{0.80, 0.75}, {0.86, 1.0}},
};
static const double LOWER[2] = {0.0, 0.0}, UPPER[2] = {1.0, 1.0};

/* The closed segment p-q meets the closed box: the same slab test as the Rust BoxesSpace. */
static int meets(const box *b, const double *p, const double *q) {
    double enter = 0.0, exit = 1.0;
    for (int i = 0; i < 2; i++) {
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

static int free_segment(const double *p, const double *q) {
    for (int i = 0; i < 2; i++)
        if (p[i] < LOWER[i] || p[i] > UPPER[i] || q[i] < LOWER[i] || q[i] > UPPER[i]) return 0;
    for (int i = 0; i < 9; i++)
        if (meets(&OBSTACLES[i], p, q)) return 0;
    return 1;
}

static int visible(void *user, const double *p, const double *q, size_t d) {
    (void)user;
    return d == 2 ? free_segment(p, q) : -2;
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

static double now(void) {
    struct timespec t;
    clock_gettime(CLOCK_MONOTONIC, &t);
    return t.tv_sec + t.tv_nsec * 1e-9;
}

/* The report of checkpoint `number` or a later one through rm_monitor_latest_report,
 * polled for 20 s at most: the status it came with (RM_ERR_TIMEOUT when it did not). */
static rm_status latest_of(rm_monitor *m, uint64_t number, rm_checkpoint *out) {
    double deadline = now() + 20.0;
    for (;;) {
        int arrived = 0;
        rm_status status = rm_monitor_latest_report(m, out, &arrived);
        if (status != RM_OK && status != RM_ERR_REJECTED) return status;
        if (arrived && out->numbers.checkpoint >= number) return status;
        if (now() > deadline) return RM_ERR_TIMEOUT;
        struct timespec pause = {0, 1000000};
        nanosleep(&pause, NULL);
    }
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

static void base_connect(rm_connect_options *c) {
    EXPECT(rm_connect_options_default(c), RM_OK);
    c->dimension = 2;
    c->lower = LOWER;
    c->upper = UPPER;
}

static void bad_connects(const char *service) {
    rm_connect_options c;
    int dummy = 0;
    rm_monitor *m = (rm_monitor *)&dummy; /* must be reset to NULL on failure */
    EXPECT(rm_connect_options_default(NULL), RM_ERR_NULL);
    base_connect(&c);
    CHECK(c.connect_timeout == 10.0 && c.batch_nodes == 256 && c.batch_edges == 1024);
    EXPECT(rm_monitor_connect(NULL, &c, &m), RM_ERR_NULL);
    CHECK(m == NULL);
    EXPECT(rm_monitor_connect(service, NULL, &m), RM_ERR_NULL);
    EXPECT(rm_monitor_connect(service, &c, NULL), RM_ERR_NULL);
#define BAD_CONNECT(name, field_change, status)                                           \
    do {                                                                                  \
        base_connect(&c);                                                                 \
        field_change;                                                                     \
        m = (rm_monitor *)&dummy;                                                         \
        EXPECT(rm_monitor_connect(name, &c, &m), status);                                 \
        CHECK(m == NULL);                                                                 \
        print_refusal(rm_last_error());                                                   \
    } while (0)
    BAD_CONNECT(service, c.dimension = 0, RM_ERR_CONFIG);
    BAD_CONNECT(service, c.dimension = 33, RM_ERR_CONFIG);
    BAD_CONNECT(service, c.upper = NULL, RM_ERR_CONFIG);
    static const double inverted[2] = {2.0, 0.0}, nan_bound[2] = {NAN, 0.0};
    BAD_CONNECT(service, c.lower = inverted, RM_ERR_CONFIG);
    BAD_CONNECT(service, c.lower = nan_bound, RM_ERR_CONFIG);
    static const double nan_witness[4] = {0.1, 0.1, 0.9, NAN}, outside[4] = {0.1, 0.1, 1.5, 0.5};
    BAD_CONNECT(service, (c.witnesses = nan_witness, c.witness_count = 2), RM_ERR_NOT_FINITE);
    BAD_CONNECT(service, (c.witnesses = outside, c.witness_count = 2), RM_ERR_OUT_OF_BOUNDS);
    BAD_CONNECT(service, c.witness_count = 2, RM_ERR_NULL);
    BAD_CONNECT(service, c.connect_timeout = -1.0, RM_ERR_CONFIG);
    BAD_CONNECT(service, c.report_timeout = NAN, RM_ERR_CONFIG);
    BAD_CONNECT(service, c.send_timeout = INFINITY, RM_ERR_CONFIG);
    BAD_CONNECT(service, c.batch_nodes = 0, RM_ERR_CONFIG);
    BAD_CONNECT("\xff\xfe", (void)0, RM_ERR_CONFIG);
    /* No sidecar on the name: refused once the timeout is over, not later. */
    char nobody[200];
    snprintf(nobody, sizeof nobody, "%s-nobody", service);
    double t0 = now();
    BAD_CONNECT(nobody, c.connect_timeout = 0.3, RM_ERR_CONNECT);
    CHECK(now() - t0 < 5.0);
    /* The sidecar's refusals: its scene is 2-D, and not this fingerprint. */
    BAD_CONNECT(service, (c.dimension = 3, c.lower = NULL, c.upper = NULL), RM_ERR_CONNECT);
    CHECK(strstr(rm_last_error(), "dimension") != NULL);
    BAD_CONNECT(service, c.scene_fingerprint = 12345, RM_ERR_CONNECT);
    CHECK(strstr(rm_last_error(), "refused") != NULL);
}

/* A deterministic cloud of points (a Weyl sequence). */
static void point(int i, double *q) {
    q[0] = fmod(0.013 + i * 0.6180339887498949, 1.0);
    q[1] = fmod(0.029 + i * 0.7548776662466927, 1.0);
}

static int same(const rm_checkpoint *a, const rm_checkpoint *b) {
    return memcmp(&a->numbers.figures, &b->numbers.figures, sizeof a->numbers.figures) == 0 &&
           a->numbers.revealing == b->numbers.revealing && a->numbers.trapped == b->numbers.trapped &&
           a->numbers.new_nodes == b->numbers.new_nodes && a->numbers.checkpoint == b->numbers.checkpoint &&
           a->numbers.oracle_calls == b->numbers.oracle_calls && a->converged == b->converged &&
           a->stopped == b->stopped && strcmp(a->stopped_by, b->stopped_by) == 0;
}

/* The call on both handles: the same status, and the same message. */
#define BOTH(call_of_m, status)                                                           \
    do {                                                                                  \
        char local_message_[512];                                                         \
        rm_monitor *m = local;                                                            \
        EXPECT(call_of_m, status);                                                        \
        snprintf(local_message_, sizeof local_message_, "%s", rm_last_error());           \
        m = remote;                                                                       \
        EXPECT(call_of_m, status);                                                        \
        if (strcmp(local_message_, rm_last_error()) != 0) {                               \
            printf("FAIL line %d: %s: in process \"%s\", sidecar \"%s\"\n", __LINE__,     \
                   #call_of_m, local_message_, rm_last_error());                          \
            failures++;                                                                   \
        }                                                                                 \
        if ((status) != RM_OK) print_refusal(rm_last_error());                            \
    } while (0)

typedef struct thread_call { rm_monitor *m; rm_status status; char message[512]; } thread_call;
static void *add_from_another_thread(void *arg) {
    thread_call *t = (thread_call *)arg;
    double q[2] = {0.05, 0.05};
    t->status = rm_monitor_add_node(t->m, 777777, q, 2);
    snprintf(t->message, sizeof t->message, "%s", rm_last_error());
    return NULL;
}

static void bad_calls(rm_monitor *local, rm_monitor *remote) {
    uint64_t counts[2][3], after[2][3];
    EXPECT(rm_monitor_counts(local, &counts[0][0], &counts[0][1], &counts[0][2]), RM_OK);
    EXPECT(rm_monitor_counts(remote, &counts[1][0], &counts[1][1], &counts[1][2]), RM_OK);
    double ok[2] = {0.2, 0.5}, wide[3] = {0.2, 0.5, 0.5}, nan[2] = {0.2, NAN},
           out[2] = {1.2, 0.5}, inf[2] = {INFINITY, 0.1};
    BOTH(rm_monitor_add_node(m, 9000, NULL, 2), RM_ERR_NULL);
    BOTH(rm_monitor_add_node(m, 9000, wide, 3), RM_ERR_DIMENSION);
    BOTH(rm_monitor_add_node(m, 9000, ok, 1), RM_ERR_DIMENSION);
    BOTH(rm_monitor_add_node(m, 9000, ok, 0), RM_ERR_DIMENSION);
    BOTH(rm_monitor_add_node(m, 9000, nan, 2), RM_ERR_NOT_FINITE);
    BOTH(rm_monitor_add_node(m, 9000, inf, 2), RM_ERR_NOT_FINITE);
    BOTH(rm_monitor_add_node(m, 9000, out, 2), RM_ERR_OUT_OF_BOUNDS);
    BOTH(rm_monitor_add_node(m, 0, ok, 2), RM_ERR_DUPLICATE_ID);
    uint64_t ids[3] = {9001, 9002, 9003};
    double qs[6] = {0.2, 0.5, 0.2, NAN, 0.3, 0.5};
    BOTH(rm_monitor_add_nodes(m, ids, qs, 3, 2), RM_ERR_NOT_FINITE);
    uint64_t repeated[3] = {9001, 9002, 9001};
    double fine[6] = {0.2, 0.5, 0.21, 0.5, 0.3, 0.5};
    BOTH(rm_monitor_add_nodes(m, repeated, fine, 3, 2), RM_ERR_DUPLICATE_ID);
    uint64_t existing[2] = {9001, 0};
    BOTH(rm_monitor_add_nodes(m, existing, fine, 2, 2), RM_ERR_DUPLICATE_ID);
    BOTH(rm_monitor_add_nodes(m, NULL, fine, 2, 2), RM_ERR_NULL);
    BOTH(rm_monitor_add_nodes(m, ids, NULL, 2, 2), RM_ERR_NULL);
    BOTH(rm_monitor_add_nodes(m, ids, fine, 2, 0), RM_ERR_DIMENSION);
    BOTH(rm_monitor_add_nodes(m, ids, fine, 2, 3), RM_ERR_DIMENSION);
    BOTH(rm_monitor_add_nodes(m, ids, fine, 0, 2), RM_OK);
    int added = -1;
    BOTH(rm_monitor_add_edge(m, 0, 123456, &added), RM_ERR_UNKNOWN_NODE);
    CHECK(added == -1);
    BOTH(rm_monitor_add_edge(m, 123456, 0, NULL), RM_ERR_UNKNOWN_NODE);
    BOTH(rm_monitor_add_edge(m, 0, 0, NULL), RM_ERR_SELF_LOOP);
    uint64_t others[3] = {1, 2, 123456}, n_added = 77;
    BOTH(rm_monitor_add_edges(m, 0, others, 3, &n_added), RM_ERR_UNKNOWN_NODE);
    CHECK(n_added == 77);
    uint64_t with_self[2] = {1, 0};
    BOTH(rm_monitor_add_edges(m, 0, with_self, 2, NULL), RM_ERR_SELF_LOOP);
    BOTH(rm_monitor_add_edges(m, 0, NULL, 2, NULL), RM_ERR_NULL);
    BOTH(rm_monitor_remove_edge(m, 0, 123456), RM_ERR_UNKNOWN_NODE);
    BOTH(rm_monitor_remove_edge(m, 0, 0), RM_ERR_NO_SUCH_EDGE);
    BOTH(rm_monitor_remove_node(m, 123456), RM_ERR_UNKNOWN_NODE);
    BOTH(rm_monitor_checkpoint(m, NULL), RM_ERR_NULL);
    BOTH(rm_monitor_converged(m, NULL), RM_ERR_NULL);
    BOTH(rm_monitor_should_stop(m, NULL), RM_ERR_NULL);
    BOTH(rm_monitor_witnesses(m, NULL, 0, NULL), RM_ERR_NULL);
    /* Only in process: the figures between checkpoints. */
    rm_figures figures;
    EXPECT(rm_monitor_figures(remote, &figures), RM_ERR_UNSUPPORTED);
    /* A sidecar handle stays on its thread. */
    thread_call t = {remote, RM_OK, ""};
    pthread_t thread;
    CHECK(pthread_create(&thread, NULL, add_from_another_thread, &t) == 0);
    CHECK(pthread_join(thread, NULL) == 0);
    CHECK(t.status == RM_ERR_WRONG_THREAD && strstr(t.message, "thread") != NULL);
    EXPECT(rm_monitor_counts(local, &after[0][0], &after[0][1], &after[0][2]), RM_OK);
    EXPECT(rm_monitor_counts(remote, &after[1][0], &after[1][1], &after[1][2]), RM_OK);
    CHECK(memcmp(counts, after, sizeof counts) == 0);
}

/* The same PRM-like roadmap through an in-process and a sidecar handle: batches of nodes,
 * each joined to the visible ones within 0.25, a removal and a return, a checkpoint per
 * batch whose reports must be equal. */
static void same_as_in_process(const char *service) {
    rm_options o;
    EXPECT(rm_options_default(&o), RM_OK);
    o.dimension = 2;
    o.visible = visible;
    o.thread_safe = 1;
    o.lower = LOWER;
    o.upper = UPPER;
    o.sample_witnesses = 40;
    o.seed = 7;
    o.criterion = "spec3b:window=2"; /* the sidecar's --criterion */
    o.node_cap = 60;
    rm_monitor *local = NULL, *remote = NULL;
    EXPECT(rm_monitor_create(&o, &local), RM_OK);
    static double witnesses[80];
    size_t count = 0;
    EXPECT(rm_monitor_witnesses(local, witnesses, 40, &count), RM_OK);
    CHECK(count == 40);
    rm_connect_options c;
    base_connect(&c);
    c.witnesses = witnesses;
    c.witness_count = count;
    c.node_cap = 60;
    EXPECT(rm_monitor_connect(service, &c, &remote), RM_OK);
    if (remote == NULL) {
        rm_monitor_free(local);
        return;
    }
    static double back[80];
    size_t back_count = 0;
    EXPECT(rm_monitor_witnesses(remote, back, 40, &back_count), RM_OK);
    CHECK(back_count == 40 && memcmp(back, witnesses, sizeof back) == 0);

    static double qs[200][2];
    int n = 0, stopped_at = -1;
    for (int round = 0; round < 8; round++) {
        uint64_t ids[10];
        double batch[20];
        int k = 0;
        for (int tries = 0; k < 10 && tries < 200; tries++) {
            double q[2];
            point(n * 7 + tries + round * 1000, q);
            if (!free_segment(q, q)) continue;
            ids[k] = (uint64_t)(n + k);
            batch[2 * k] = q[0];
            batch[2 * k + 1] = q[1];
            k++;
        }
        BOTH(rm_monitor_add_nodes(m, ids, batch, (size_t)k, 2), RM_OK);
        for (int j = 0; j < k; j++) {
            qs[n + j][0] = batch[2 * j];
            qs[n + j][1] = batch[2 * j + 1];
        }
        for (int j = 0; j < k; j++) {
            int a = n + j;
            uint64_t others[200];
            size_t count_others = 0;
            for (int b = 0; b < a; b++) {
                double dx = qs[a][0] - qs[b][0], dy = qs[a][1] - qs[b][1];
                if (dx * dx + dy * dy < 0.0625 && free_segment(qs[a], qs[b]))
                    others[count_others++] = (uint64_t)b;
            }
            uint64_t added[2] = {0, 0};
            rm_monitor *m = local;
            EXPECT(rm_monitor_add_edges(m, (uint64_t)a, others, count_others, &added[0]), RM_OK);
            m = remote;
            EXPECT(rm_monitor_add_edges(m, (uint64_t)a, others, count_others, &added[1]), RM_OK);
            CHECK(added[0] == count_others && added[1] == count_others);
            if (count_others > 0) {
                int again[2] = {7, 7};
                EXPECT(rm_monitor_add_edge(local, others[0], (uint64_t)a, &again[0]), RM_OK);
                EXPECT(rm_monitor_add_edge(remote, others[0], (uint64_t)a, &again[1]), RM_OK);
                CHECK(again[0] == 0 && again[1] == 0);
            }
        }
        n += k;
        if (round == 3) {
            BOTH(rm_monitor_remove_node(m, 5), RM_OK);
            double moved[2] = {qs[5][0] + 0.001, qs[5][1]};
            BOTH(rm_monitor_add_node(m, 5, moved, 2), RM_ERR_DUPLICATE_ID);
            int removed = 0;
            for (int b = 0; b < n && !removed; b++)
                for (int c2 = b + 1; c2 < n && !removed; c2++)
                    if (b != 5 && c2 != 5 && rm_monitor_remove_edge(local, b, c2) == RM_OK) {
                        EXPECT(rm_monitor_remove_edge(remote, b, c2), RM_OK);
                        BOTH(rm_monitor_remove_edge(m, b, c2), RM_ERR_NO_SUCH_EDGE);
                        removed = 1;
                    }
            CHECK(removed);
            uint64_t again[1] = {5};
            BOTH(rm_monitor_add_nodes(m, again, qs[5], 1, 2), RM_OK);
        }
        rm_checkpoint a, b;
        if (round % 2 == 1) {
            /* Asked for without waiting: the sidecar's report arrives later. */
            int arrived = 0;
            EXPECT(rm_monitor_request_checkpoint(local), RM_OK);
            EXPECT(rm_monitor_latest_report(local, &a, &arrived), RM_OK);
            CHECK(arrived == 1);
            EXPECT(rm_monitor_request_checkpoint(remote), RM_OK);
            EXPECT(latest_of(remote, a.numbers.checkpoint, &b), RM_OK);
        } else {
            EXPECT(rm_monitor_checkpoint(local, &a), RM_OK);
            EXPECT(rm_monitor_checkpoint(remote, &b), RM_OK);
        }
        if (!same(&a, &b))
            printf("FAIL checkpoint %d: in process %llu nodes, coverage %.17g, oracle %llu, "
                   "stopped_by '%s'; sidecar %llu nodes, coverage %.17g, oracle %llu, '%s'\n",
                   round, (unsigned long long)a.numbers.figures.nodes, a.numbers.figures.coverage,
                   (unsigned long long)a.numbers.oracle_calls, a.stopped_by,
                   (unsigned long long)b.numbers.figures.nodes, b.numbers.figures.coverage,
                   (unsigned long long)b.numbers.oracle_calls, b.stopped_by),
                failures++;
        else
            printf("{\"compared\": %llu, \"nodes\": %llu, \"stopped_by\": \"%s\"}\n",
                   (unsigned long long)a.numbers.checkpoint, (unsigned long long)a.numbers.figures.nodes,
                   a.stopped_by);
        int flags[4] = {-1, -1, -1, -1};
        EXPECT(rm_monitor_converged(local, &flags[0]), RM_OK);
        EXPECT(rm_monitor_converged(remote, &flags[1]), RM_OK);
        EXPECT(rm_monitor_should_stop(local, &flags[2]), RM_OK);
        EXPECT(rm_monitor_should_stop(remote, &flags[3]), RM_OK);
        CHECK(flags[0] == flags[1] && flags[2] == flags[3] && flags[3] == b.stopped);
        if (b.stopped && stopped_at < 0) stopped_at = round;
    }
    CHECK(stopped_at >= 0); /* the node cap (60) at the latest */
    uint64_t counts[2][3];
    EXPECT(rm_monitor_counts(local, &counts[0][0], &counts[0][1], &counts[0][2]), RM_OK);
    EXPECT(rm_monitor_counts(remote, &counts[1][0], &counts[1][1], &counts[1][2]), RM_OK);
    CHECK(memcmp(counts[0], counts[1], sizeof counts[0]) == 0);
    bad_calls(local, remote);
    rm_monitor_free(local);
    rm_monitor_free(remote);
}

/* Without bounds at connect, the sidecar alone sees that a node lies outside its scene. */
static void only_the_sidecar_judges(const char *service) {
    rm_connect_options c;
    base_connect(&c);
    c.lower = c.upper = NULL;
    rm_monitor *m = NULL;
    EXPECT(rm_monitor_connect(service, &c, &m), RM_OK);
    if (m == NULL) return;
    rm_checkpoint r;
    int arrived = 7;
    EXPECT(rm_monitor_latest_report(m, &r, &arrived), RM_OK);
    CHECK(arrived == 0); /* none yet in this session */
    size_t witnesses = 0;
    EXPECT(rm_monitor_witnesses(m, NULL, 0, &witnesses), RM_OK);
    CHECK(witnesses == 25); /* the sidecar's --witness-count */
    double w[2];
    EXPECT(rm_monitor_witnesses(m, w, 1, &witnesses), RM_ERR_UNSUPPORTED);
    double inside[2] = {0.05, 0.05}, outside[2] = {1.5, 0.5};
    EXPECT(rm_monitor_add_node(m, 1, inside, 2), RM_OK);
    EXPECT(rm_monitor_add_node(m, 2, outside, 2), RM_OK);
    memset(&r, 0, sizeof r);
    EXPECT(rm_monitor_checkpoint(m, &r), RM_ERR_REJECTED);
    CHECK(strstr(rm_last_error(), "refused 1 record") != NULL);
    print_refusal(rm_last_error());
    CHECK(r.numbers.checkpoint == 1 && r.numbers.figures.nodes == 1 && r.numbers.figures.witnesses == 25);
    EXPECT(rm_monitor_checkpoint(m, &r), RM_OK); /* each refusal is told once */
    CHECK(r.numbers.checkpoint == 2);
    /* The same through a checkpoint not waited for: the report with the refusal, once. */
    EXPECT(rm_monitor_add_node(m, 3, outside, 2), RM_OK);
    EXPECT(rm_monitor_request_checkpoint(m), RM_OK);
    EXPECT(latest_of(m, 3, &r), RM_ERR_REJECTED);
    CHECK(strstr(rm_last_error(), "refused 1 record") != NULL && r.numbers.checkpoint == 3);
    EXPECT(rm_monitor_latest_report(m, &r, &arrived), RM_OK);
    CHECK(arrived == 1 && r.numbers.checkpoint == 3);
    rm_monitor_free(m);
}

/* A stopped sidecar takes nothing: the call that finds its buffers full waits
 * send_timeout, then is refused and changes nothing; a report that does not come is a
 * timeout. Resumed, the session goes on. */
static void stuck_sidecar(const char *service, pid_t pid) {
    rm_connect_options c;
    base_connect(&c);
    c.batch_nodes = 1;
    /* Long enough for a resumed sidecar on a loaded machine to drain and report. */
    c.send_timeout = 2.0;
    c.report_timeout = 3.0;
    rm_monitor *m = NULL;
    EXPECT(rm_monitor_connect(service, &c, &m), RM_OK);
    if (m == NULL) return;
    double pa[2] = {0.02, 0.02}, pb[2] = {0.03, 0.02};
    EXPECT(rm_monitor_add_node(m, 900000, pa, 2), RM_OK);
    EXPECT(rm_monitor_add_node(m, 900001, pb, 2), RM_OK);
    EXPECT(rm_monitor_add_edge(m, 900000, 900001, NULL), RM_OK);
    CHECK(kill(pid, SIGSTOP) == 0);
    int taken = 0;
    rm_status status = RM_OK;
    double q[2], t0 = now();
    for (; taken < 100000; taken++) {
        point(taken + 50000, q);
        q[0] = 0.01 + 0.2 * q[0]; /* the first room, left of the wall */
        status = rm_monitor_add_node(m, (uint64_t)taken, q, 2);
        if (status != RM_OK) break;
    }
    CHECK(status == RM_ERR_TIMEOUT && strstr(rm_last_error(), "took nothing") != NULL);
    print_refusal(rm_last_error());
    CHECK(now() - t0 < 30.0);
    /* Removals wait for what is pending before them: refused alike, nothing taken. */
    EXPECT(rm_monitor_remove_edge(m, 900000, 900001), RM_ERR_TIMEOUT);
    EXPECT(rm_monitor_remove_node(m, 900000), RM_ERR_TIMEOUT);
    rm_checkpoint r;
    EXPECT(rm_monitor_checkpoint(m, &r), RM_ERR_TIMEOUT);
    uint64_t nodes = 0, edges = 0;
    EXPECT(rm_monitor_counts(m, &nodes, &edges, NULL), RM_OK);
    CHECK(nodes == (uint64_t)taken + 2 && edges == 1);
    CHECK(kill(pid, SIGCONT) == 0);
    EXPECT(rm_monitor_remove_edge(m, 900000, 900001), RM_OK);
    EXPECT(rm_monitor_add_node(m, (uint64_t)taken, q, 2), RM_OK);
    EXPECT(rm_monitor_checkpoint(m, &r), RM_OK);
    CHECK(r.numbers.checkpoint == 1 && r.numbers.figures.nodes == (uint64_t)taken + 3 && r.numbers.figures.edges == 0);
    CHECK(kill(pid, SIGSTOP) == 0);
    EXPECT(rm_monitor_checkpoint(m, &r), RM_ERR_TIMEOUT);
    CHECK(strstr(rm_last_error(), "no report of checkpoint 2") != NULL);
    CHECK(kill(pid, SIGCONT) == 0);
    EXPECT(rm_monitor_checkpoint(m, &r), RM_OK);
    CHECK(r.numbers.checkpoint == 3 && r.numbers.figures.nodes == (uint64_t)taken + 3);
    rm_monitor_free(m);
}

/* A killed sidecar: every call says so, soon, and freeing does not wait for it. */
static void killed_sidecar(const char *service, pid_t pid) {
    rm_connect_options c;
    base_connect(&c);
    rm_monitor *m = NULL;
    EXPECT(rm_monitor_connect(service, &c, &m), RM_OK);
    if (m == NULL) return;
    double a[2] = {0.05, 0.05}, b[2] = {0.1, 0.1};
    EXPECT(rm_monitor_add_node(m, 1, a, 2), RM_OK);
    EXPECT(rm_monitor_add_node(m, 2, b, 2), RM_OK);
    EXPECT(rm_monitor_add_edge(m, 1, 2, NULL), RM_OK);
    rm_checkpoint r;
    EXPECT(rm_monitor_checkpoint(m, &r), RM_OK);
    CHECK(r.numbers.figures.nodes == 2 && r.numbers.figures.edges == 1);
    CHECK(kill(pid, SIGKILL) == 0);
    double t0 = now();
    double q[2] = {0.15, 0.15};
    /* The node may still be batched before the death is seen; the checkpoint sees it. */
    rm_status status = rm_monitor_add_node(m, 3, q, 2);
    if (status == RM_OK) status = rm_monitor_checkpoint(m, &r);
    CHECK(status == RM_ERR_DISCONNECTED && strstr(rm_last_error(), "gone") != NULL);
    CHECK(now() - t0 < 5.0);
    EXPECT(rm_monitor_add_node(m, 4, q, 2), RM_ERR_DISCONNECTED);
    EXPECT(rm_monitor_add_edge(m, 1, 2, NULL), RM_ERR_DISCONNECTED);
    EXPECT(rm_monitor_checkpoint(m, &r), RM_ERR_DISCONNECTED);
    int flag = -1;
    EXPECT(rm_monitor_should_stop(m, &flag), RM_ERR_DISCONNECTED);
    CHECK(flag == -1);
    print_refusal(rm_last_error());
    t0 = now();
    rm_monitor_free(m);
    CHECK(now() - t0 < 5.0);
}

int main(int argc, char **argv) {
    if (argc != 3) {
        fprintf(stderr, "usage: sidecar SERVICE SIDECAR_PID\n");
        return 2;
    }
    const char *service = argv[1];
    pid_t pid = (pid_t)atol(argv[2]);
    bad_connects(service);
    same_as_in_process(service);
    only_the_sidecar_judges(service);
    stuck_sidecar(service, pid);
    killed_sidecar(service, pid);
    printf("{\"failures\": %d}\n", failures);
    return failures == 0 ? 0 : 1;
}
