//! The C ABI (`clients/c/roadmap_monitor_capi.h`) against the library: a C program compiled
//! with the system `cc` and linked to the built `cdylib` drives every call and each bad
//! input (tests/capi/drive.c); the events it sent, replayed through the Rust monitor, give
//! the very reports it read; and the header's struct layouts equal the Rust ones. A second
//! C program (tests/capi/sidecar.c) drives the sidecar handle against a real
//! `roadmap-monitor sidecar` process: the same reports and refusals as in process, and a
//! stopped, then killed, sidecar.

use roadmap_monitor::ffi::{RmCheckpoint, RmFigures, RmOptions};
use roadmap_monitor::space::{AlignedBox, BoxesSpace};
use roadmap_monitor::{CheckpointNumbers, report_fields};
use roadmap_monitor::{Criterion, Event, Monitor, MonitorConfig};
use std::mem::{align_of, offset_of, size_of};
use std::path::PathBuf;
use std::process::Command;

const HEADER_DIR: &str = concat!(env!("CARGO_MANIFEST_DIR"), "/clients/c");

/// target/<profile>, beside this test's deps/ directory, with the cdylib built there now
/// (`cargo test` builds the rlib only, so the shared library could be stale).
fn library_dir() -> PathBuf {
    static BUILT: std::sync::Mutex<Option<PathBuf>> = std::sync::Mutex::new(None);
    let mut built = BUILT.lock().unwrap_or_else(|e| e.into_inner());
    if let Some(dir) = built.as_ref() {
        return dir.clone();
    }
    let exe = std::env::current_exe().expect("test executable path");
    let dir = exe
        .parent()
        .and_then(|deps| deps.parent())
        .expect("target/<profile>");
    let profile = dir.file_name().unwrap().to_str().unwrap();
    let target = dir.parent().expect("target/");
    let status = Command::new(env!("CARGO"))
        .args(["build", "--quiet", "--lib", "--profile"])
        .arg(if profile == "debug" { "dev" } else { profile })
        .arg("--target-dir")
        .arg(target)
        .current_dir(env!("CARGO_MANIFEST_DIR"))
        .status()
        .expect("cargo runs");
    assert!(status.success(), "cargo build --lib failed");
    *built = Some(dir.to_path_buf());
    dir.to_path_buf()
}

/// Compiles `source` against the header and the library; returns the program's path.
fn compile(source: &str, name: &str) -> PathBuf {
    compile_with(source, name, &[])
}

/// [`compile`] with extra arguments for the compiler.
fn compile_with(source: &str, name: &str, extra: &[&str]) -> PathBuf {
    let lib = library_dir();
    assert!(
        lib.join("libroadmap_monitor.so").exists(),
        "no libroadmap_monitor.so in {}",
        lib.display()
    );
    let out = std::env::temp_dir().join(format!("{name}-{}", std::process::id()));
    let status = Command::new("cc")
        .args([
            "-std=c11", "-Wall", "-Wextra", "-Werror", "-I", HEADER_DIR, source, "-o",
        ])
        .arg(&out)
        .arg("-L")
        .arg(&lib)
        .arg(format!("-Wl,-rpath,{}", lib.display()))
        .args(["-lroadmap_monitor", "-lm"])
        .args(extra)
        .status()
        .expect("cc runs");
    assert!(status.success(), "cc failed on {source}");
    out
}

/// The reference space of docs/metrics.md §4, as drive.c's callback has it.
fn reference_space() -> BoxesSpace {
    BoxesSpace::new(
        vec![0.0, 0.0],
        vec![1.0, 1.0],
        vec![
            AlignedBox::new(vec![0.45, 0.0], vec![0.55, 0.4]),
            AlignedBox::new(vec![0.45, 0.6], vec![0.55, 1.0]),
        ],
    )
    .unwrap()
}

#[test]
fn a_c_program_drives_every_call_and_reads_what_rust_computes() {
    let program = compile(
        concat!(env!("CARGO_MANIFEST_DIR"), "/tests/capi/drive.c"),
        "rm-capi-drive",
    );
    let output = Command::new(&program).output().expect("the C program runs");
    let _ = std::fs::remove_file(&program);
    let stdout = String::from_utf8(output.stdout).unwrap();
    assert!(
        output.status.success(),
        "{stdout}\n{}",
        String::from_utf8_lossy(&output.stderr)
    );
    assert!(!stdout.contains("FAIL"), "{stdout}");
    assert!(
        output.stderr.is_empty(),
        "nothing on stderr (no panic message): {}",
        String::from_utf8_lossy(&output.stderr)
    );

    let space = reference_space();
    let config = MonitorConfig::builder(2)
        .sample_witnesses(&space, 40, 7)
        .criterion("spec3b:window=2".parse::<Criterion>().unwrap() | Criterion::node_cap(1000))
        .build()
        .unwrap();
    let expected_witnesses: Vec<Vec<f64>> = config.witnesses().map(<[f64]>::to_vec).collect();
    let mut monitor = Monitor::new(config, &space).unwrap();
    let (mut reports, mut refusals, mut saw_witnesses) = (0, 0, false);
    let mut last = None;
    for line in stdout.lines() {
        let value: serde_json::Value = serde_json::from_str(line).expect(line);
        if let Some(witnesses) = value.get("witnesses") {
            let got: Vec<Vec<f64>> = serde_json::from_value(witnesses.clone()).unwrap();
            assert_eq!(
                got, expected_witnesses,
                "sampled through the callback as in Rust"
            );
            saw_witnesses = true;
        } else if let Some(message) = value.get("refused") {
            assert!(!message.as_str().unwrap().is_empty());
            refusals += 1;
        } else if let Some(report) = value.get("report") {
            let ours = last.take().expect("a checkpoint event before its report");
            let ours: serde_json::Value = serde_json::from_str(
                &serde_json::to_string(&roadmap_monitor::CheckpointReport::to_json(&ours)).unwrap(),
            )
            .unwrap();
            // The C program prints every field of the report, read through the C struct.
            let keys: Vec<&String> = report.as_object().unwrap().keys().collect();
            assert_eq!(keys, ours.as_object().unwrap().keys().collect::<Vec<_>>());
            for (key, got) in report.as_object().unwrap() {
                let want = &ours[key];
                match (got.as_f64(), want.as_f64()) {
                    // Bit for bit: C printed %.17g, which reads back exactly.
                    (Some(g), Some(w)) => assert_eq!(g.to_bits(), w.to_bits(), "{key} at {report}"),
                    _ => assert_eq!(got, want, "{key} at {report}"),
                }
            }
            reports += 1;
        } else if value.get("failures").is_some() {
            assert_eq!(value["failures"], 0);
        } else {
            let event: Event = serde_json::from_value(value).unwrap();
            if event == Event::Checkpoint {
                last = Some(monitor.checkpoint());
            } else {
                monitor.apply(&event).unwrap();
            }
        }
    }
    assert!(saw_witnesses);
    assert_eq!(reports, 8);
    assert_eq!(refusals, 17);
}

/// Kills and reaps the sidecar when the test ends, however it ends.
#[cfg(all(feature = "cli", feature = "ipc"))]
struct Reaped(std::process::Child);

#[cfg(all(feature = "cli", feature = "ipc"))]
impl Drop for Reaped {
    fn drop(&mut self) {
        let _ = self.0.kill();
        let _ = self.0.wait();
    }
}

#[cfg(all(feature = "cli", feature = "ipc"))]
#[test]
fn a_c_program_drives_a_sidecar_process_through_the_same_calls() {
    use std::io::{BufRead, BufReader};
    let program = compile_with(
        concat!(env!("CARGO_MANIFEST_DIR"), "/tests/capi/sidecar.c"),
        "rm-capi-sidecar",
        &["-pthread"],
    );
    let service = format!("rm-capi-{}", std::process::id());
    let mut child = Command::new(env!("CARGO_BIN_EXE_roadmap-monitor"))
        .args(["sidecar", "--scene", "boxes-2d", "--service", &service])
        .args(["--witness-count", "25", "--seed", "3"])
        .args(["--criterion", "spec3b:window=2"])
        .stdout(std::process::Stdio::null())
        .stderr(std::process::Stdio::piped())
        .spawn()
        .expect("the sidecar starts");
    let stderr = child.stderr.take().unwrap();
    let sidecar = Reaped(child);
    let mut lines = BufReader::new(stderr).lines();
    let serving = lines.next().expect("a line on stderr").unwrap();
    assert!(serving.contains("serving"), "{serving}");
    // The sidecar's session lines, read on while the program runs (a full pipe would
    // block it).
    let log = std::thread::spawn(move || lines.map_while(Result::ok).collect::<Vec<_>>());

    let output = Command::new(&program)
        .arg(&service)
        .arg(sidecar.0.id().to_string())
        .output()
        .expect("the C program runs");
    let _ = std::fs::remove_file(&program);
    drop(sidecar);
    let log = log.join().unwrap().join("\n");
    let stdout = String::from_utf8(output.stdout).unwrap();
    assert!(
        output.status.success() && !stdout.contains("FAIL"),
        "{stdout}\n{}\nsidecar:\n{log}",
        String::from_utf8_lossy(&output.stderr)
    );
    assert!(
        output.stderr.is_empty(),
        "nothing on stderr (no panic message): {}",
        String::from_utf8_lossy(&output.stderr)
    );
    let (mut compared, mut refusals, mut stopped_by) = (0, 0, Vec::new());
    for line in stdout.lines() {
        let value: serde_json::Value = serde_json::from_str(line).expect(line);
        if value.get("compared").is_some() {
            compared += 1;
            stopped_by.push(value["stopped_by"].as_str().unwrap().to_string());
        } else if let Some(message) = value.get("refused") {
            assert!(!message.as_str().unwrap().is_empty());
            refusals += 1;
        } else {
            assert_eq!(value["failures"], 0, "{line}");
        }
    }
    assert_eq!(compared, 8, "{stdout}");
    assert!(
        stopped_by.iter().any(|s| !s.is_empty()),
        "the run stops (spec3b or the node cap): {stopped_by:?}"
    );
    // 16 bad connects; 30 bad calls, each on both handles; the rejection, the stall, the
    // death.
    assert_eq!(refusals, 16 + 30 + 3, "{stdout}");
    // The sidecar saw the sessions: the comparison's, the rejection's, the stall's, the
    // last one's (then it was killed); the bad connects were refused by it.
    assert!(log.contains("refused session"), "{log}");
    assert!(log.matches("started").count() >= 4, "{log}");
}

macro_rules! layout {
    ($out:ident, $c:literal, $t:ty, [$($f:ident),* $(,)?]) => {
        $out.push((format!("{} size", $c), size_of::<$t>()));
        $out.push((format!("{} align", $c), align_of::<$t>()));
        $( $out.push((format!("{}.{}", $c, stringify!($f)), offset_of!($t, $f))); )*
    };
}

#[test]
fn the_header_layouts_equal_the_rust_structs() {
    let mut rust = Vec::new();
    layout!(
        rust,
        "rm_options",
        RmOptions,
        [
            dimension,
            visible,
            user,
            thread_safe,
            lower,
            upper,
            witnesses,
            witness_count,
            sample_witnesses,
            seed,
            usable_fraction,
            usable_basis,
            criterion,
            node_cap,
            confidence,
            rollback_on_callback_error
        ]
    );
    #[cfg(feature = "ipc")]
    layout!(
        rust,
        "rm_connect_options",
        roadmap_monitor::ffi::RmConnectOptions,
        [
            dimension,
            scene_fingerprint,
            lower,
            upper,
            witnesses,
            witness_count,
            node_cap,
            connect_timeout,
            send_timeout,
            report_timeout,
            liveness_interval,
            report_spin,
            batch_nodes,
            batch_edges
        ]
    );
    layout!(
        rust,
        "rm_figures",
        RmFigures,
        [
            nodes,
            edges,
            components,
            usable_components,
            largest_component,
            witnesses,
            witness_connectable,
            coverage,
            witness_queries,
            connectivity,
            efficiency,
            coverage_low,
            coverage_high,
            connectivity_low,
            connectivity_high
        ]
    );
    layout!(
        rust,
        "rm_checkpoint_numbers",
        CheckpointNumbers,
        [
            checkpoint,
            figures,
            revealing,
            trapped,
            new_nodes,
            oracle_calls
        ]
    );
    layout!(
        rust,
        "rm_checkpoint",
        RmCheckpoint,
        [numbers, converged, stopped, stopped_by]
    );
    // Every number of the report, read off the core's type: a field the header lacks
    // does not compile.
    let numbers = offset_of!(RmCheckpoint, numbers);
    for (i, field) in report_fields().iter().filter(|f| f.is_number()).enumerate() {
        rust.push((format!("rm_checkpoint.{}", field.path), numbers + 8 * i));
    }
    // The status codes: the header's enumerators against the Rust discriminants.
    use roadmap_monitor::ffi::RmStatus;
    for (name, status) in [
        ("RM_OK", RmStatus::Ok),
        ("RM_ERR_NULL", RmStatus::Null),
        ("RM_ERR_CONFIG", RmStatus::Config),
        ("RM_ERR_DIMENSION", RmStatus::Dimension),
        ("RM_ERR_NOT_FINITE", RmStatus::NotFinite),
        ("RM_ERR_OUT_OF_BOUNDS", RmStatus::OutOfBounds),
        ("RM_ERR_DUPLICATE_ID", RmStatus::DuplicateId),
        ("RM_ERR_UNKNOWN_NODE", RmStatus::UnknownNode),
        ("RM_ERR_SELF_LOOP", RmStatus::SelfLoop),
        ("RM_ERR_NO_SUCH_EDGE", RmStatus::NoSuchEdge),
        ("RM_ERR_CALLBACK", RmStatus::Callback),
        ("RM_ERR_POISONED", RmStatus::Poisoned),
        ("RM_ERR_PANIC", RmStatus::Panic),
        ("RM_ERR_FULL", RmStatus::Full),
        ("RM_ERR_CONNECT", RmStatus::Connect),
        ("RM_ERR_DISCONNECTED", RmStatus::Disconnected),
        ("RM_ERR_TIMEOUT", RmStatus::Timeout),
        ("RM_ERR_REJECTED", RmStatus::Rejected),
        ("RM_ERR_WRONG_THREAD", RmStatus::WrongThread),
        ("RM_ERR_UNSUPPORTED", RmStatus::Unsupported),
    ] {
        rust.push((name.to_string(), status as usize));
    }
    // A status added to the Rust enum does not compile here until it is listed above.
    let _listed = |s: RmStatus| match s {
        RmStatus::Ok
        | RmStatus::Null
        | RmStatus::Config
        | RmStatus::Dimension
        | RmStatus::NotFinite
        | RmStatus::OutOfBounds
        | RmStatus::DuplicateId
        | RmStatus::UnknownNode
        | RmStatus::SelfLoop
        | RmStatus::NoSuchEdge
        | RmStatus::Callback
        | RmStatus::Poisoned
        | RmStatus::Panic
        | RmStatus::Full
        | RmStatus::Connect
        | RmStatus::Disconnected
        | RmStatus::Timeout
        | RmStatus::Rejected
        | RmStatus::WrongThread
        | RmStatus::Unsupported => (),
    };
    let mut source = String::from(
        "#include <stdio.h>\n#include <stddef.h>\n#include \"roadmap_monitor_capi.h\"\nint main(void) {\n",
    );
    for (key, _) in &rust {
        if key.starts_with("RM_") {
            source.push_str(&format!("    printf(\"{key} %zu\\n\", (size_t){key});\n"));
            continue;
        }
        let expr = match key.split_once(' ') {
            Some((ty, "size")) => format!("sizeof({ty})"),
            Some((ty, _)) => format!("_Alignof({ty})"),
            None => {
                let (ty, field) = key.split_once('.').unwrap();
                format!("offsetof({ty}, {field})")
            }
        };
        source.push_str(&format!("    printf(\"{key} %zu\\n\", (size_t){expr});\n"));
    }
    source.push_str("    return sizeof(rm_status) == sizeof(int) ? 0 : 1;\n}\n");
    let path = std::env::temp_dir().join(format!("rm-capi-layout-{}.c", std::process::id()));
    std::fs::write(&path, source).unwrap();
    let program = compile(path.to_str().unwrap(), "rm-capi-layout");
    let output = Command::new(&program).output().unwrap();
    let _ = (std::fs::remove_file(&program), std::fs::remove_file(&path));
    assert!(output.status.success(), "rm_status is not int-sized");
    let c: Vec<(String, usize)> = String::from_utf8(output.stdout)
        .unwrap()
        .lines()
        .map(|l| {
            let (k, v) = l.rsplit_once(' ').unwrap();
            (k.to_string(), v.parse().unwrap())
        })
        .collect();
    assert_eq!(c, rust);
    assert_eq!(
        size_of::<roadmap_monitor::ffi::RmStatus>(),
        size_of::<std::ffi::c_int>()
    );
}
