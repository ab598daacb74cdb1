/*
 * roadmap_monitor_capi.h: the C ABI of the roadmap-monitor crate (feature `capi`, on by
 * default): the monitor for planners written in C and C++, in process (rm_monitor_create)
 * or in a `roadmap-monitor sidecar` process (rm_monitor_connect), through the same calls.
 *
 * Link with libroadmap_monitor.so (cdylib) or libroadmap_monitor.a (staticlib; then also
 * -lpthread -ldl -lm). docs/c-and-cpp.md gives the rules; in short:
 *
 *  - Every call returns an rm_status; rm_last_error() then names what was wrong ("" after a
 *    success), per thread. A refused call changes nothing.
 *  - No Rust panic crosses the boundary: it becomes RM_ERR_PANIC and poisons the monitor.
 *  - The visibility callback returns 1 (visible), 0 (not) or anything else (an error, which
 *    aborts the asking call with RM_ERR_CALLBACK). It must not throw a C++ exception. It is
 *    called one call at a time unless options.thread_safe is nonzero, possibly from threads
 *    other than the caller's. Only rm_monitor_checkpoint, rm_monitor_figures and
 *    rm_monitor_create (when sampling witnesses) call it.
 *  - A monitor handle is used by one thread at a time (a sidecar handle by the thread
 *    that connected it only: RM_ERR_WRONG_THREAD otherwise); the library owns it until
 *    rm_monitor_free. Pointers passed in are only read during the call.
 *  - A sidecar handle checks at the call what it can (dimension, NaN, the bounds given at
 *    connect, duplicate and unknown ids, self-loops, missing edges: the same statuses as in
 *    process); a dead sidecar gives RM_ERR_DISCONNECTED, a stuck one RM_ERR_TIMEOUT.
 *
 * Checked against the library by tests/capi.rs.
 */
#ifndef ROADMAP_MONITOR_CAPI_H
#define ROADMAP_MONITOR_CAPI_H

#include <stddef.h>
#include <stdint.h>

#ifdef __cplusplus
extern "C" {
#endif

#define RM_CAPI_VERSION 2u /* the in-process calls and the sidecar handle (statuses 14-19) */
#define RM_STOPPED_BY_LEN 128

typedef enum rm_status {
    RM_OK = 0,
    RM_ERR_NULL = 1,          /* a pointer the call needs is null */
    RM_ERR_CONFIG = 2,        /* rm_monitor_create: the options are refused */
    RM_ERR_DIMENSION = 3,     /* a configuration of the wrong dimension */
    RM_ERR_NOT_FINITE = 4,    /* NaN or an infinity in a configuration */
    RM_ERR_OUT_OF_BOUNDS = 5, /* a configuration outside the bounds */
    RM_ERR_DUPLICATE_ID = 6,  /* the id exists (or a removed id came back elsewhere) */
    RM_ERR_UNKNOWN_NODE = 7,  /* an id that is not a node */
    RM_ERR_SELF_LOOP = 8,     /* an edge from a node to itself */
    RM_ERR_NO_SUCH_EDGE = 9,  /* both nodes exist, no edge joins them */
    RM_ERR_CALLBACK = 10,     /* the visibility callback reported an error */
    RM_ERR_POISONED = 11,     /* an earlier failure left the monitor unusable: free it */
    RM_ERR_PANIC = 12,        /* a bug in the library, caught */
    RM_ERR_FULL = 13,         /* the roadmap holds the most nodes it can index */
    RM_ERR_CONNECT = 14,      /* rm_monitor_connect: no sidecar answered, or it refused */
    RM_ERR_DISCONNECTED = 15, /* the sidecar is gone (died or ended the session): free it */
    RM_ERR_TIMEOUT = 16,      /* the sidecar took no events, or sent no report, in time */
    RM_ERR_REJECTED = 17,     /* rm_monitor_checkpoint: the sidecar refused input only it
                                 could judge; the report is still filled */
    RM_ERR_WRONG_THREAD = 18, /* a sidecar handle used off the thread that connected it */
    RM_ERR_UNSUPPORTED = 19   /* not on this kind of handle (a sidecar's figures between
                                 checkpoints, the values of its own witnesses) */
} rm_status;

/* The local planner: 1 visible, 0 not visible, anything else an error. */
typedef int (*rm_visible_fn)(void *user, const double *p, const double *q, size_t dimension);

typedef struct rm_options {
    size_t dimension;           /* >= 1 */
    rm_visible_fn visible;      /* required */
    void *user;                 /* passed to visible */
    int thread_safe;            /* nonzero: visible may run on several threads at once */
    const double *lower;        /* bounds, dimension values each, or both NULL */
    const double *upper;
    const double *witnesses;    /* witness_count * dimension values, or NULL */
    size_t witness_count;
    size_t sample_witnesses;    /* witnesses NULL: sample this many within the bounds,
                                   valid where visible(q, q) == 1 */
    uint64_t seed;              /* of the witness sampler (ChaCha8, as in Rust) */
    double usable_fraction;     /* [0, 1], default 0.01 */
    int usable_basis;           /* 0 largest component (default), 1 all nodes */
    const char *criterion;      /* as on the CLI: "confident:bound=0.002", "spec3b", "none";
                                   NULL: the default ("confident") */
    uint64_t node_cap;          /* nonzero: also stop at this many nodes */
    double confidence;          /* of the intervals, (0, 1), default 0.95 */
    int rollback_on_callback_error; /* nonzero: a failing callback leaves the monitor as it
                                       was (one copy of it per checkpoint); zero: poisons it */
} rm_options;

#ifndef RM_REPORT_NUMBERS_DEFINED
#define RM_REPORT_NUMBERS_DEFINED
/* The figures of one roadmap and their intervals (shared with roadmap_monitor.h /
 * roadmap_monitor_capi.h: either header defines them once). */
typedef struct rm_figures {
    uint64_t nodes;
    uint64_t edges;
    uint64_t components;
    uint64_t usable_components;
    uint64_t largest_component;
    uint64_t witnesses;
    uint64_t witness_connectable;
    double coverage;
    uint64_t witness_queries;
    double connectivity;
    double efficiency;
    double coverage_low;
    double coverage_high;
    double connectivity_low;
    double connectivity_high;
} rm_figures;

/* Every number of a checkpoint's report, as the core lays them out: embedded by the C
 * ABI's rm_checkpoint and the wire's rm_report_record. */
typedef struct rm_checkpoint_numbers {
    uint64_t checkpoint;        /* 1-based (0 for the sidecar's answer to a hello) */
    rm_figures figures;
    uint64_t revealing;
    uint64_t trapped;
    uint64_t new_nodes;
    uint64_t oracle_calls;
} rm_checkpoint_numbers;
#endif /* RM_REPORT_NUMBERS_DEFINED */

typedef struct rm_checkpoint {
    rm_checkpoint_numbers numbers;
    int converged;              /* 1 when the convergence criterion holds */
    int stopped;                /* 1 when a criterion says stop; stopped_by names it */
    char stopped_by[RM_STOPPED_BY_LEN]; /* NUL-terminated, "" when not stopped */
} rm_checkpoint;

/* How to open a session with a `roadmap-monitor sidecar` process (rm_monitor_connect).
 * The criterion, usable fraction, basis and confidence are the sidecar's command line's. */
typedef struct rm_connect_options {
    size_t dimension;           /* 1 to 32; the sidecar refuses another than its scene's */
    uint64_t scene_fingerprint; /* of the sidecar's scene; 0: not checked */
    const double *lower;        /* bounds checked at each call, dimension values each, or
                                   both NULL (then a node outside the sidecar's scene comes
                                   back as RM_ERR_REJECTED at the next checkpoint) */
    const double *upper;
    const double *witnesses;    /* witness_count * dimension values, or NULL: the sidecar's */
    size_t witness_count;
    uint64_t node_cap;          /* nonzero: also stop at this many nodes */
    double connect_timeout;     /* seconds to wait for the sidecar's answer, default 10 */
    double send_timeout;        /* seconds a call waits while the sidecar's buffers are
                                   full, default 10 */
    double report_timeout;      /* seconds rm_monitor_checkpoint waits for the report,
                                   default 60 */
    double liveness_interval;   /* seconds between looks at whether the sidecar lives, 0.1 */
    double report_spin;         /* seconds of polling for a report before blocking, 0.0002 */
    size_t batch_nodes;         /* nodes per batch, default 256 */
    size_t batch_edges;         /* edges per batch, default 1024 */
} rm_connect_options;

typedef struct rm_monitor rm_monitor; /* opaque: in process or a sidecar session */

uint32_t rm_abi_version(void);
/* Never NULL; valid until this thread's next call into the library. */
const char *rm_last_error(void);

rm_status rm_options_default(rm_options *options);
/* *out is NULL on failure. */
rm_status rm_monitor_create(const rm_options *options, rm_monitor **out);
/* As rm_monitor_create, the monitor's work on a thread of its own (docs/background.md):
 * calls are queued for it; a refused add or remove is reported by a later call on the
 * handle (its message names the refused call's number), which was itself made;
 * rm_monitor_checkpoint, rm_monitor_figures and rm_monitor_counts wait for the thread.
 * *added of the edge calls is the number of edges given. rm_monitor_free waits for it. */
rm_status rm_monitor_create_threaded(const rm_options *options, rm_monitor **out);
rm_status rm_connect_options_default(rm_connect_options *options);
/* A session with the sidecar serving `service` (its --service NAME), *out NULL on failure.
 * The handle takes every call below, on the thread that connected it only; events are
 * batched and sent when a batch is full or at rm_monitor_checkpoint, which waits for the
 * sidecar's report. Needs the library's feature `ipc` (on by default). */
rm_status rm_monitor_connect(const char *service, const rm_connect_options *options,
                             rm_monitor **out);
/* NULL is a no-op. On a sidecar handle: sends what is pending and ends the session. */
void rm_monitor_free(rm_monitor *monitor);

rm_status rm_monitor_add_node(rm_monitor *monitor, uint64_t id, const double *q, size_t dimension);
/* All or none: ids[i] at qs[i * dimension]. */
rm_status rm_monitor_add_nodes(rm_monitor *monitor, const uint64_t *ids, const double *qs,
                               size_t count, size_t dimension);
/* *added (may be NULL): 1 if the edge was new. */
rm_status rm_monitor_add_edge(rm_monitor *monitor, uint64_t a, uint64_t b, int *added);
/* All or none: edges a-others[i]; *added (may be NULL): how many were new. */
rm_status rm_monitor_add_edges(rm_monitor *monitor, uint64_t a, const uint64_t *others,
                               size_t count, uint64_t *added);
rm_status rm_monitor_remove_edge(rm_monitor *monitor, uint64_t a, uint64_t b);
rm_status rm_monitor_remove_node(rm_monitor *monitor, uint64_t id);

rm_status rm_monitor_checkpoint(rm_monitor *monitor, rm_checkpoint *out);
rm_status rm_monitor_figures(rm_monitor *monitor, rm_figures *out);
/* Each out pointer may be NULL. */
rm_status rm_monitor_counts(rm_monitor *monitor, uint64_t *nodes, uint64_t *edges,
                            uint64_t *oracle_calls);
rm_status rm_monitor_converged(rm_monitor *monitor, int *out);
rm_status rm_monitor_should_stop(rm_monitor *monitor, int *out);
/* Up to capacity witnesses into out (capacity * dimension values); *count = all of them. */
rm_status rm_monitor_witnesses(rm_monitor *monitor, double *out, size_t capacity, size_t *count);

#ifdef __cplusplus
}
#endif

#endif /* ROADMAP_MONITOR_CAPI_H */
