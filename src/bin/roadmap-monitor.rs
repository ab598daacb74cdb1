//! The `roadmap-monitor` command-line tool; see `roadmap-monitor --help`.

fn main() {
    std::process::exit(roadmap_monitor::cli::main());
}
