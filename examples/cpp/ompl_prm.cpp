// OMPL's own PRM (libompl-dev 1.5) linked to the roadmap monitor through its C ABI.
//
// The scene is the built-in `boxes-2d` (src/space/load.rs) as a RealVectorStateSpace; the
// monitor's visibility is OMPL's MotionValidator (an exact segment-versus-box test, the
// same arithmetic as the crate's BoxesSpace); PRM grows its roadmap in slices of
// growRoadmap under a PlannerTerminationCondition that is true once the monitor says stop,
// and after each slice the new vertices and edges of PRM's graph are streamed to the
// monitor and a checkpoint is taken.
//
// With --threaded the monitor works on a thread of its own (rm_monitor_create_threaded):
// after each slice the planner queues the slice and asks for a checkpoint without waiting
// (rm_monitor_request_checkpoint), and goes on growing while the thread takes it. One
// checkpoint is in flight at most: before asking for the next, the planner reads the
// previous one's report (rm_monitor_latest_report), waiting only if the thread is still
// at it, so it stops one slice later than in process, on the same reports. At the end it
// waits for the last slice's report.
//
// With --sidecar SERVICE the same calls go to a `roadmap-monitor sidecar --scene boxes-2d
// --service SERVICE` process instead (rm_monitor_connect rather than rm_monitor_create).
// Its visibility is the scene's own BoxesSpace, the very function the MotionValidator below
// computes, so both modes give the same verdict when the sidecar samples the same
// witnesses (`--witness-count N --seed S` as this program's --witnesses N --seed S) under
// the same criterion (its --criterion; this program's --criterion is then unused).
//
// Prints one JSON object: OMPL's vertex and edge counts beside the monitor's, the final
// figures, stopped_by, and the monitor's time against the whole solve's. With --out DIR it
// writes DIR/roadmap.json (SPEC §5) and, in process, DIR/witnesses.json, so that
// `roadmap-monitor eval --scene boxes-2d --roadmap DIR/roadmap.json --witnesses
// DIR/witnesses.json` can be compared (ci/cpp-e2e.sh does).
//
// Build: see ci/cpp-e2e.sh or docs/c-and-cpp.md.

#include "roadmap_monitor_capi.h"

#include <ompl/base/MotionValidator.h>
#include <ompl/base/PlannerData.h>
#include <ompl/base/PlannerTerminationCondition.h>
#include <ompl/base/ProblemDefinition.h>
#include <ompl/base/ScopedState.h>
#include <ompl/base/SpaceInformation.h>
#include <ompl/base/spaces/RealVectorStateSpace.h>
#include <ompl/geometric/planners/prm/PRM.h>
#include <ompl/util/Console.h>
#include <ompl/util/RandomNumbers.h>

#include <atomic>
#include <chrono>
#include <thread>
#include <cstdio>
#include <cstdlib>
#include <cstring>
#include <fstream>
#include <memory>
#include <stdexcept>
#include <string>
#include <vector>

namespace ob = ompl::base;
namespace og = ompl::geometric;

namespace {

struct Box {
    double lower[2], upper[2];
};

// boxes-2d: three rooms in a row, joined by narrow doors in two thick walls, with clutter.
const Box kObstacles[] = {
    {{0.30, 0.0}, {0.36, 0.60}},  {{0.30, 0.63}, {0.36, 1.0}}, {{0.64, 0.0}, {0.70, 0.20}},
    {{0.64, 0.225}, {0.70, 1.0}}, {{0.08, 0.15}, {0.22, 0.25}}, {{0.10, 0.55}, {0.18, 0.90}},
    {{0.45, 0.35}, {0.55, 0.45}}, {{0.78, 0.55}, {0.92, 0.62}}, {{0.80, 0.75}, {0.86, 1.0}},
};
const double kLower[2] = {0.0, 0.0}, kUpper[2] = {1.0, 1.0};

// The closed segment p-q meets the closed box (touching counts): BoxesSpace's slab test,
// operation for operation, so that both give the same answer bit for bit.
bool meets(const Box &b, const double *p, const double *q) {
    double enter = 0.0, exit = 1.0;
    for (int i = 0; i < 2; i++) {
        double delta = q[i] - p[i];
        if (delta == 0.0) {
            if (p[i] < b.lower[i] || p[i] > b.upper[i]) return false;
            continue;
        }
        double t0 = (b.lower[i] - p[i]) / delta, t1 = (b.upper[i] - p[i]) / delta;
        if (t0 > t1) std::swap(t0, t1);
        enter = std::max(enter, t0);
        exit = std::min(exit, t1);
        if (enter > exit) return false;
    }
    return true;
}

bool inside(const double *q) {
    return q[0] >= kLower[0] && q[0] <= kUpper[0] && q[1] >= kLower[1] && q[1] <= kUpper[1];
}

bool segment_free(const double *p, const double *q) {
    if (!inside(p) || !inside(q)) return false;
    for (const Box &b : kObstacles)
        if (meets(b, p, q)) return false;
    return true;
}

const double *values(const ob::State *s) {
    return s->as<ob::RealVectorStateSpace::StateType>()->values;
}

class BoxesValidityChecker : public ob::StateValidityChecker {
public:
    using ob::StateValidityChecker::StateValidityChecker;
    bool isValid(const ob::State *s) const override {
        return segment_free(values(s), values(s));
    }
};

// The exact local planner as an OMPL MotionValidator.
class BoxesMotionValidator : public ob::MotionValidator {
public:
    using ob::MotionValidator::MotionValidator;
    bool checkMotion(const ob::State *s1, const ob::State *s2) const override {
        return segment_free(values(s1), values(s2));
    }
    bool checkMotion(const ob::State *s1, const ob::State *s2,
                     std::pair<ob::State *, double> &last_valid) const override {
        bool ok = checkMotion(s1, s2);
        if (!ok) {
            if (last_valid.first) si_->copyState(last_valid.first, s1);
            last_valid.second = 0.0;
        }
        return ok;
    }
};

// The monitor's visibility callback: OMPL's MotionValidator on two configurations.
int visible(void *user, const double *p, const double *q, size_t dimension) {
    auto *si = static_cast<ob::SpaceInformation *>(user);
    if (dimension != si->getStateDimension()) return -1;
    try {
        ob::State *a = si->allocState(), *b = si->allocState();
        std::copy(p, p + dimension, a->as<ob::RealVectorStateSpace::StateType>()->values);
        std::copy(q, q + dimension, b->as<ob::RealVectorStateSpace::StateType>()->values);
        bool ok = si->getMotionValidator()->checkMotion(a, b);
        si->freeState(a);
        si->freeState(b);
        return ok ? 1 : 0;
    } catch (...) {
        return -2;  // an exception must not cross into the library
    }
}

using Clock = std::chrono::steady_clock;

// A status that is not RM_OK ends the program with the library's message.
void check(rm_status status, const char *what) {
    if (status != RM_OK) {
        std::fprintf(stderr, "ompl_prm: %s: status %d: %s\n", what, (int)status, rm_last_error());
        std::exit(1);
    }
}

std::string number(double x) {
    char buf[40];
    std::snprintf(buf, sizeof buf, "%.17g", x);
    return buf;
}

std::string figures_json(const rm_figures &f) {
    std::string s = "{";
    auto u = [&](const char *k, uint64_t v, bool comma = true) {
        s += std::string("\"") + k + "\": " + std::to_string(v) + (comma ? ", " : "");
    };
    auto d = [&](const char *k, double v, bool comma = true) {
        s += std::string("\"") + k + "\": " + number(v) + (comma ? ", " : "");
    };
    u("nodes", f.nodes);
    u("edges", f.edges);
    u("components", f.components);
    u("usable_components", f.usable_components);
    u("largest_component", f.largest_component);
    u("witnesses", f.witnesses);
    u("witness_connectable", f.witness_connectable);
    d("coverage", f.coverage);
    u("witness_queries", f.witness_queries);
    d("connectivity", f.connectivity);
    d("efficiency", f.efficiency);
    d("coverage_low", f.coverage_low);
    d("coverage_high", f.coverage_high);
    d("connectivity_low", f.connectivity_low);
    d("connectivity_high", f.connectivity_high, false);
    return s + "}";
}

struct Args {
    std::string criterion = "confident";
    size_t witnesses = 200;
    uint64_t seed = 1;
    unsigned slice = 100;
    uint64_t max_nodes = 20000;
    double max_seconds = 60.0;
    std::string out;
    std::string sidecar;  // empty: the monitor in process
    bool threaded = false;  // in process, on the monitor's own thread
};

Args parse(int argc, char **argv) {
    Args a;
    for (int i = 1; i < argc; i++) {
        std::string flag = argv[i];
        if (flag == "--threaded") {
            a.threaded = true;
            continue;
        }
        if (i + 1 >= argc) {
            std::fprintf(stderr, "ompl_prm: %s needs a value\n", flag.c_str());
            std::exit(2);
        }
        std::string v = argv[++i];
        try {
            if (flag == "--criterion") a.criterion = v;
            else if (flag == "--witnesses") a.witnesses = std::stoul(v);
            else if (flag == "--seed") a.seed = std::stoull(v);
            else if (flag == "--slice") a.slice = std::stoul(v);
            else if (flag == "--max-nodes") a.max_nodes = std::stoull(v);
            else if (flag == "--max-seconds") a.max_seconds = std::stod(v);
            else if (flag == "--out") a.out = v;
            else if (flag == "--sidecar") a.sidecar = v;
            else {
                std::fprintf(stderr, "ompl_prm: unknown flag %s\n", flag.c_str());
                std::exit(2);
            }
        } catch (const std::exception &) {
            std::fprintf(stderr, "ompl_prm: %s: %s is not a number\n", flag.c_str(), v.c_str());
            std::exit(2);
        }
    }
    if (a.threaded && !a.sidecar.empty()) {
        std::fprintf(stderr, "ompl_prm: --threaded is for the monitor in process, not --sidecar\n");
        std::exit(2);
    }
    if (a.slice == 0) {
        std::fprintf(stderr, "ompl_prm: --slice must be at least 1\n");
        std::exit(2);
    }
    return a;
}

}  // namespace

int main(int argc, char **argv) {
    Args args = parse(argc, argv);
    ompl::msg::setLogLevel(ompl::msg::LOG_WARN);
    ompl::RNG::setSeed(args.seed);

    auto space = std::make_shared<ob::RealVectorStateSpace>(2);
    ob::RealVectorBounds bounds(2);
    for (int i = 0; i < 2; i++) {
        bounds.setLow(i, kLower[i]);
        bounds.setHigh(i, kUpper[i]);
    }
    space->setBounds(bounds);
    auto si = std::make_shared<ob::SpaceInformation>(space);
    si->setStateValidityChecker(std::make_shared<BoxesValidityChecker>(si));
    si->setMotionValidator(std::make_shared<BoxesMotionValidator>(si));
    si->setup();
    auto pdef = std::make_shared<ob::ProblemDefinition>(si);
    ob::ScopedState<> start(space), goal(space);
    start[0] = 0.05, start[1] = 0.05, goal[0] = 0.95, goal[1] = 0.95;
    pdef->setStartAndGoalStates(start, goal);
    og::PRM prm(si);
    prm.setProblemDefinition(pdef);
    prm.setup();

    const auto solve_start = Clock::now();
    Clock::duration monitor_time{};
    auto timed = [&](auto &&call) {
        auto t = Clock::now();
        call();
        monitor_time += Clock::now() - t;
    };

    rm_monitor *monitor = nullptr;
    if (args.sidecar.empty()) {
        rm_options options;
        check(rm_options_default(&options), "rm_options_default");
        options.dimension = 2;
        options.visible = visible;
        options.user = si.get();
        options.thread_safe = 1;  // the validator is a pure function of its two states
        options.lower = kLower;
        options.upper = kUpper;
        options.sample_witnesses = args.witnesses;
        options.seed = args.seed;
        options.criterion = args.criterion.c_str();
        options.node_cap = args.max_nodes;
        timed([&] {
            if (args.threaded)
                check(rm_monitor_create_threaded(&options, &monitor), "rm_monitor_create_threaded");
            else
                check(rm_monitor_create(&options, &monitor), "rm_monitor_create");
        });
    } else {
        // The sidecar's scene, witnesses and criterion; the bounds are checked at each call.
        rm_connect_options options;
        check(rm_connect_options_default(&options), "rm_connect_options_default");
        options.dimension = 2;
        options.lower = kLower;
        options.upper = kUpper;
        options.node_cap = args.max_nodes;
        timed([&] {
            check(rm_monitor_connect(args.sidecar.c_str(), &options, &monitor),
                  "rm_monitor_connect");
        });
    }

    // True once the monitor says stop; PRM runs under it (or the time budget).
    std::atomic<bool> monitor_says_stop{false};
    const auto deadline = solve_start + std::chrono::duration<double>(args.max_seconds);
    ob::PlannerTerminationCondition stop([&] {
        return monitor_says_stop.load() || Clock::now() >= deadline;
    });

    const og::PRM::Graph &graph = prm.getRoadmap();
    auto state_of = boost::get(og::PRM::vertex_state_t(), graph);
    size_t streamed = 0;  // vertices of PRM's graph already sent
    rm_checkpoint report{};
    uint64_t requested = 0;  // checkpoints asked for without waiting (--threaded)
    // The report of checkpoint `number` (none for 0) into `report`, polled until it arrives
    // (a monitor that stopped makes the call fail; a minute bounds the rest).
    auto report_of = [&](uint64_t number) {
        const auto give_up = Clock::now() + std::chrono::seconds(60);
        for (;;) {
            int arrived = 0;
            check(rm_monitor_latest_report(monitor, &report, &arrived), "rm_monitor_latest_report");
            if (report.numbers.checkpoint >= number) return;
            if (Clock::now() > give_up) {
                std::fprintf(stderr, "ompl_prm: no report of checkpoint %llu within a minute\n",
                             (unsigned long long)number);
                std::exit(1);
            }
            std::this_thread::sleep_for(std::chrono::microseconds(100));
        }
    };
    std::vector<uint64_t> ids;
    std::vector<double> qs;
    std::vector<uint64_t> neighbours;
    while (!stop()) {
        const size_t target = prm.milestoneCount() + args.slice;
        ob::PlannerTerminationCondition slice([&] {
            return stop() || prm.milestoneCount() >= target;
        });
        prm.growRoadmap(slice);
        const size_t n = boost::num_vertices(graph);
        ids.clear();
        qs.clear();
        for (size_t v = streamed; v < n; v++) {
            ids.push_back(v);
            const double *q = values(state_of[v]);
            qs.insert(qs.end(), q, q + 2);
        }
        timed([&] {
            check(rm_monitor_add_nodes(monitor, ids.data(), qs.data(), ids.size(), 2),
                  "rm_monitor_add_nodes");
        });
        // growRoadmap adds edges only at new milestones: each new one to lower vertices.
        for (size_t v = streamed; v < n; v++) {
            neighbours.clear();
            for (auto [e, end] = boost::out_edges(v, graph); e != end; ++e) {
                size_t u = boost::target(*e, graph);
                if (u < v) neighbours.push_back(u);
            }
            timed([&] {
                check(rm_monitor_add_edges(monitor, v, neighbours.data(), neighbours.size(),
                                           nullptr),
                      "rm_monitor_add_edges");
            });
        }
        streamed = n;
        int should_stop = 0;
        timed([&] {
            if (args.threaded) {
                report_of(requested);  // the previous slice's, taken while PRM grew this one
                // Its verdict, read before the next request (whose report may come at once).
                should_stop = report.stopped;
                // Queued: the thread takes it while PRM grows the next slice.
                check(rm_monitor_request_checkpoint(monitor), "rm_monitor_request_checkpoint");
                requested++;
            } else {
                check(rm_monitor_checkpoint(monitor, &report), "rm_monitor_checkpoint");
                check(rm_monitor_should_stop(monitor, &should_stop), "rm_monitor_should_stop");
            }
        });
        monitor_says_stop = should_stop != 0;
    }
    // Threaded: the report of the last slice, once the thread has taken it.
    if (args.threaded) timed([&] { report_of(requested); });
    const double solve_seconds = std::chrono::duration<double>(Clock::now() - solve_start).count();

    ob::PlannerData data(si);
    prm.getPlannerData(data);
    uint64_t m_nodes = 0, m_edges = 0, oracle_calls = 0;
    check(rm_monitor_counts(monitor, &m_nodes, &m_edges, &oracle_calls), "rm_monitor_counts");

    if (!args.out.empty()) {
        std::ofstream roadmap(args.out + "/roadmap.json");
        roadmap << "{\"nodes\": [";
        for (size_t v = 0; v < streamed; v++) {
            const double *q = values(state_of[v]);
            roadmap << (v ? ", " : "") << "{\"id\": " << v << ", \"q\": [" << number(q[0]) << ", "
                    << number(q[1]) << "]}";
        }
        roadmap << "], \"edges\": [";
        bool first = true;
        for (auto [e, end] = boost::edges(graph); e != end; ++e) {
            roadmap << (first ? "" : ", ") << "[" << boost::source(*e, graph) << ", "
                    << boost::target(*e, graph) << "]";
            first = false;
        }
        roadmap << "]}\n";
        bool written = bool(roadmap);
        // A sidecar's own witnesses do not reach the planner (only their number).
        if (args.sidecar.empty()) {
            size_t count = 0;
            check(rm_monitor_witnesses(monitor, nullptr, 0, &count), "rm_monitor_witnesses");
            std::vector<double> w(count * 2);
            check(rm_monitor_witnesses(monitor, w.data(), count, &count),
                  "rm_monitor_witnesses");
            std::ofstream witnesses(args.out + "/witnesses.json");
            witnesses << "{\"witnesses\": [";
            for (size_t i = 0; i < count; i++)
                witnesses << (i ? ", " : "") << "[" << number(w[2 * i]) << ", "
                          << number(w[2 * i + 1]) << "]";
            witnesses << "]}\n";
            written = written && bool(witnesses);
        }
        if (!written) {
            std::fprintf(stderr, "ompl_prm: --out %s: could not write the files\n", args.out.c_str());
            return 1;
        }
    }

    const double monitor_seconds = std::chrono::duration<double>(monitor_time).count();
    std::printf(
        "{\"ompl\": {\"milestones\": %lu, \"edges\": %lu, \"planner_data_vertices\": %u, "
        "\"planner_data_edges\": %u}, \"monitor\": {\"nodes\": %llu, \"edges\": %llu, "
        "\"oracle_calls\": %llu}, \"checkpoints\": %llu, \"figures\": %s, \"revealing\": %llu, "
        "\"trapped\": %llu, \"ruled_out_chance\": %s, \"quiet_nodes\": %llu, "
        "\"converged\": %s, \"stopped_by\": %s, \"criterion\": %s, "
        "\"monitor_in\": \"%s\", "
        "\"monitor_seconds\": %s, \"solve_seconds\": %s, \"monitor_share\": %s}\n",
        prm.milestoneCount(), prm.edgeCount(), data.numVertices(), data.numEdges(),
        (unsigned long long)m_nodes, (unsigned long long)m_edges,
        (unsigned long long)oracle_calls, (unsigned long long)report.numbers.checkpoint,
        figures_json(report.numbers.figures).c_str(), (unsigned long long)report.numbers.revealing,
        (unsigned long long)report.numbers.trapped,
        number(report.numbers.ruled_out_chance).c_str(),
        (unsigned long long)report.numbers.quiet_nodes, report.converged ? "true" : "false",
        report.stopped ? ("\"" + std::string(report.stopped_by) + "\"").c_str() : "null",
        args.sidecar.empty() ? ("\"" + args.criterion + "\"").c_str() : "null",
        args.threaded ? "thread" : args.sidecar.empty() ? "process" : "sidecar",
        number(monitor_seconds).c_str(),
        number(solve_seconds).c_str(),
        number(solve_seconds > 0 ? monitor_seconds / solve_seconds : 0).c_str());
    rm_monitor_free(monitor);
    return 0;
}
