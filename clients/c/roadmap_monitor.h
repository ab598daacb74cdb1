/*
 * roadmap_monitor.h: the shared-memory records of roadmap-monitor's sidecar, for C and
 * C++ planners that use iceoryx2's C or C++ bindings.
 *
 * Services (all under "roadmap-monitor/NAME/", see docs/ipc.md for buffers and policy):
 *   hello    publish-subscribe, payload slice of rm_witness_record, user header rm_hello
 *   nodes    publish-subscribe, payload slice of rm_node_word,      user header rm_batch_header
 *   edges    publish-subscribe, payload slice of rm_edge_record,    user header rm_batch_header
 *   control  publish-subscribe, payload rm_control_record
 *   report   publish-subscribe, payload rm_report_record (sidecar -> planner, history 1)
 *   answer   publish-subscribe, payload rm_report_record (sidecar -> planner: the answer to
 *            a hello, kind accepted or refused; subscribe only until yours has come)
 *   wake     event (planner -> sidecar: notify after every send)
 *   verdict  event (sidecar -> planner: 1 = report published, 2 = converged)
 *
 * Each type's iceoryx2 type name is RM_*_TYPE_NAME (C++: the IOX2_TYPE_NAME member);
 * the layouts equal the Rust types in roadmap_monitor::client (checked by a test).
 */
#ifndef ROADMAP_MONITOR_H
#define ROADMAP_MONITOR_H

#include <stdint.h>

#ifdef __cplusplus
extern "C" {
#endif

#define RM_MAX_DIMENSION 32
#define RM_PROTOCOL_VERSION 4u

#define RM_BATCH_ADD 1u
#define RM_BATCH_REMOVE 2u

#define RM_CONTROL_CHECKPOINT 1u
#define RM_CONTROL_GOODBYE 2u

#define RM_REPORT_ACCEPTED 1u
#define RM_REPORT_REFUSED 2u
#define RM_REPORT_CHECKPOINT 3u
#define RM_REPORT_FINAL 4u

#define RM_STATUS_OK 0u
#define RM_STATUS_DIMENSION_MISMATCH 1u
#define RM_STATUS_SCENE_MISMATCH 2u
#define RM_STATUS_PROTOCOL_MISMATCH 3u
#define RM_STATUS_BAD_WITNESSES 4u
#define RM_STATUS_BUSY 5u

#define RM_VERDICT_REPORT 1u
#define RM_VERDICT_CONVERGED 2u

#define RM_STOPPED_BY_LEN 64
#define RM_MESSAGE_LEN 256

/* Subscriber buffers (messages) and port limits the services are created with. */
#define RM_HELLO_BUFFER 4
#define RM_NODE_BUFFER 16
#define RM_EDGE_BUFFER 32
#define RM_CONTROL_BUFFER 64
#define RM_REPORT_BUFFER 16
#define RM_MAX_PORTS 4
#define RM_MAX_REPORT_SUBSCRIBERS 16

#define RM_NODE_WORD_TYPE_NAME "roadmap_monitor::NodeWord"
#define RM_EDGE_RECORD_TYPE_NAME "roadmap_monitor::EdgeRecord"
#define RM_BATCH_HEADER_TYPE_NAME "roadmap_monitor::BatchHeader"
#define RM_CONTROL_RECORD_TYPE_NAME "roadmap_monitor::ControlRecord"
#define RM_WITNESS_RECORD_TYPE_NAME "roadmap_monitor::WitnessRecord"
#define RM_HELLO_TYPE_NAME "roadmap_monitor::Hello"
#define RM_REPORT_RECORD_TYPE_NAME "roadmap_monitor::ReportRecord"

#ifdef __cplusplus
#define RM_TYPE_NAME(name) static constexpr const char* IOX2_TYPE_NAME = name;
#else
#define RM_TYPE_NAME(name)
#endif

/* One 8-byte word of a node batch: a node id, or the IEEE-754 bits of one value.
 * With d the hello's dimension, an add batch (RM_BATCH_ADD) of `count` nodes is
 * count * (1 + d) words: each node's id, then its d values (as doubles); a removal batch
 * (RM_BATCH_REMOVE) is `count` words, ids only. Any other length is refused. 8 bytes. */
typedef struct rm_node_word {
    RM_TYPE_NAME(RM_NODE_WORD_TYPE_NAME)
    uint64_t bits;
} rm_node_word;

/* The length, in words, of a node batch (0 for an unknown kind). */
static inline uint64_t rm_node_batch_words(uint32_t kind, uint32_t count, uint32_t dimension) {
    if (kind == RM_BATCH_ADD) return (uint64_t)count * (1u + (uint64_t)dimension);
    if (kind == RM_BATCH_REMOVE) return count;
    return 0;
}

/* An undirected edge. 16 bytes. */
typedef struct rm_edge_record {
    RM_TYPE_NAME(RM_EDGE_RECORD_TYPE_NAME)
    uint64_t a;
    uint64_t b;
} rm_edge_record;

/* Header of a node or edge batch; `sequence` numbers batches and control records of a
 * session together, from 0; `count` is the number of nodes or edges (an edge batch's
 * slice length; a node batch's is rm_node_batch_words). 24 bytes. */
typedef struct rm_batch_header {
    RM_TYPE_NAME(RM_BATCH_HEADER_TYPE_NAME)
    uint64_t session;
    uint64_t sequence;
    uint32_t kind;
    uint32_t count;
} rm_batch_header;

/* A checkpoint marker or the end of a session. 32 bytes. */
typedef struct rm_control_record {
    RM_TYPE_NAME(RM_CONTROL_RECORD_TYPE_NAME)
    uint64_t session;
    uint64_t sequence;
    uint64_t number;
    uint32_t kind;
    uint32_t reserved;
} rm_control_record;

/* A witness the planner sends in its hello. 264 bytes. */
typedef struct rm_witness_record {
    RM_TYPE_NAME(RM_WITNESS_RECORD_TYPE_NAME)
    uint32_t dimension;
    uint32_t reserved;
    double values[RM_MAX_DIMENSION];
} rm_witness_record;

/* Opens a session (user header of the hello; the payload is witness_count witnesses).
 * 48 bytes. */
typedef struct rm_hello {
    RM_TYPE_NAME(RM_HELLO_TYPE_NAME)
    uint64_t session;
    uint64_t scene_fingerprint;
    uint64_t planner_node_high;
    uint64_t planner_node_low;
    uint32_t protocol_version;
    uint32_t dimension;
    uint32_t witness_count;
    uint32_t flags;
} rm_hello;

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
    double ruled_out_chance;    /* smallest per-node chance of progress the quiet run rules
                                   out at the criterion's confidence; 1 when none yet */
    uint64_t quiet_nodes;       /* nodes since the last checkpoint that made progress */
} rm_checkpoint_numbers;
#endif /* RM_REPORT_NUMBERS_DEFINED */

/* The sidecar's answer: docs/metrics.md §6 replay figures, converged, rejected counts.
 * Text fields are UTF-8, NUL-padded. 576 bytes. */
typedef struct rm_report_record {
    RM_TYPE_NAME(RM_REPORT_RECORD_TYPE_NAME)
    uint64_t session;
    rm_checkpoint_numbers numbers;
    uint64_t accepted_events;
    uint64_t rejected_nodes;
    uint64_t rejected_edges;
    uint64_t rejected_removals;
    uint64_t rejected_messages;
    uint64_t sidecar_node_high;
    uint64_t sidecar_node_low;
    uint32_t kind;
    uint32_t status;
    uint32_t converged;
    uint32_t dimension;
    uint8_t stopped_by[RM_STOPPED_BY_LEN];
    uint8_t message[RM_MESSAGE_LEN];
} rm_report_record;

#undef RM_TYPE_NAME

#ifdef __cplusplus
}
#endif

#endif /* ROADMAP_MONITOR_H */
