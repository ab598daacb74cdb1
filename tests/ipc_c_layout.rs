//! The C header's layouts equal the Rust records: a C program compiled with the system
//! `cc` prints every size, alignment and field offset, and they are checked against
//! `std::mem::offset_of!`.

use roadmap_monitor::client::*;
use std::collections::BTreeMap;
use std::mem::{align_of, offset_of, size_of};
use std::process::Command;

const HEADER_DIR: &str = concat!(env!("CARGO_MANIFEST_DIR"), "/clients/c");

macro_rules! layout {
    ($map:ident, $c:literal, $t:ty, [$($f:ident),* $(,)?]) => {
        $map.insert(format!("{} size", $c), size_of::<$t>());
        $map.insert(format!("{} align", $c), align_of::<$t>());
        $( $map.insert(format!("{}.{}", $c, stringify!($f)), offset_of!($t, $f)); )*
    };
}

fn rust_layouts() -> BTreeMap<String, usize> {
    let mut m = BTreeMap::new();
    layout!(m, "rm_node_word", NodeWord, [bits]);
    layout!(m, "rm_edge_record", EdgeRecord, [a, b]);
    layout!(
        m,
        "rm_batch_header",
        BatchHeader,
        [session, sequence, kind, count]
    );
    layout!(
        m,
        "rm_control_record",
        ControlRecord,
        [session, sequence, number, kind, reserved]
    );
    layout!(
        m,
        "rm_witness_record",
        WitnessRecord,
        [dimension, reserved, values]
    );
    layout!(
        m,
        "rm_hello",
        Hello,
        [
            session,
            scene_fingerprint,
            planner_node_high,
            planner_node_low,
            protocol_version,
            dimension,
            witness_count,
            flags
        ]
    );
    layout!(
        m,
        "rm_report_record",
        ReportRecord,
        [
            session,
            numbers,
            accepted_events,
            rejected_nodes,
            rejected_edges,
            rejected_removals,
            rejected_messages,
            sidecar_node_high,
            sidecar_node_low,
            kind,
            status,
            converged,
            dimension,
            stopped_by,
            message,
        ]
    );
    layout!(
        m,
        "rm_figures",
        roadmap_monitor::Figures,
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
        m,
        "rm_checkpoint_numbers",
        roadmap_monitor::CheckpointNumbers,
        [
            checkpoint,
            figures,
            revealing,
            trapped,
            new_nodes,
            oracle_calls
        ]
    );
    // Every number of the report, read off the core's type: a field the header lacks
    // does not compile.
    for (path, offset) in report_numbers() {
        m.insert(format!("rm_report_record.{path}"), offset);
    }
    m
}

/// The report's numbers as the wire record holds them: path and offset.
fn report_numbers() -> Vec<(String, usize)> {
    let numbers = offset_of!(ReportRecord, numbers);
    roadmap_monitor::report_fields()
        .into_iter()
        .filter(|f| f.is_number())
        .enumerate()
        .map(|(i, f)| (f.path, numbers + 8 * i))
        .collect()
}

/// The C program: the same list, printed by the C compiler's view of the header.
fn c_program(layouts: &BTreeMap<String, usize>) -> String {
    let mut body = String::new();
    for key in layouts.keys() {
        let line = if let Some(t) = key.strip_suffix(" size") {
            format!("printf(\"{key} %zu\\n\", sizeof({t}));")
        } else if let Some(t) = key.strip_suffix(" align") {
            format!("printf(\"{key} %zu\\n\", (size_t)_Alignof({t}));")
        } else {
            let (t, f) = key.split_once('.').unwrap();
            format!("printf(\"{key} %zu\\n\", offsetof({t}, {f}));")
        };
        body.push_str("    ");
        body.push_str(&line);
        body.push('\n');
    }
    format!(
        "#include <stddef.h>\n#include <stdio.h>\n#include \"roadmap_monitor.h\"\nint main(void) {{\n{body}    printf(\"constants %d %u %u %u\\n\", RM_MAX_DIMENSION, RM_PROTOCOL_VERSION, RM_REPORT_FINAL, RM_STATUS_BUSY);\n    printf(\"batch words %llu %llu %llu\\n\", (unsigned long long)rm_node_batch_words(RM_BATCH_ADD, 256, 7), (unsigned long long)rm_node_batch_words(RM_BATCH_REMOVE, 3, 7), (unsigned long long)rm_node_batch_words(77, 1, 7));\n    return 0;\n}}\n"
    )
}

#[test]
fn c_header_layouts_equal_the_rust_records() {
    let expected = rust_layouts();
    let dir = std::env::temp_dir().join(format!("rm-c-layout-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    let source = dir.join("layout.c");
    let binary = dir.join("layout");
    std::fs::write(&source, c_program(&expected)).unwrap();
    let compiled = Command::new("cc")
        .args(["-std=c11", "-Wall", "-Werror", "-I", HEADER_DIR])
        .arg(&source)
        .arg("-o")
        .arg(&binary)
        .output()
        .expect("the system C compiler `cc` runs");
    assert!(
        compiled.status.success(),
        "{}",
        String::from_utf8_lossy(&compiled.stderr)
    );
    let run = Command::new(&binary).output().unwrap();
    assert!(run.status.success());
    let text = String::from_utf8(run.stdout).unwrap();
    let mut got = BTreeMap::new();
    let mut constants = None;
    let mut batch_words = None;
    for line in text.lines() {
        if let Some(rest) = line.strip_prefix("batch words ") {
            batch_words = Some(rest.to_string());
            continue;
        }
        if let Some(rest) = line.strip_prefix("constants ") {
            constants = Some(rest.to_string());
            continue;
        }
        let (key, value) = line.rsplit_once(' ').unwrap();
        got.insert(key.to_string(), value.parse::<usize>().unwrap());
    }
    assert_eq!(got, expected);
    assert_eq!(
        constants.as_deref(),
        Some(format!("{MAX_DIMENSION} {PROTOCOL_VERSION} {REPORT_FINAL} {STATUS_BUSY}").as_str())
    );
    // The header's rm_node_batch_words is node_batch_words (0 for None).
    let words = |kind, count| node_batch_words(kind, count, 7).unwrap_or(0);
    assert_eq!(
        batch_words,
        Some(format!(
            "{} {} {}",
            words(BATCH_ADD, 256),
            words(BATCH_REMOVE, 3),
            words(77, 1)
        ))
    );
    let _ = std::fs::remove_dir_all(&dir);
}

/// The Python client's ctypes records are the Rust ones: every field (the report's
/// numbers read off the core's type) at the same offset, the same sizes.
#[test]
fn python_client_records_equal_the_rust_records() {
    let client = concat!(env!("CARGO_MANIFEST_DIR"), "/clients/python");
    // Only the ctypes definitions are read: without iceoryx2's Python package installed,
    // an empty module stands in for the import.
    let script = r#"
import ctypes, importlib.util, sys, types
if importlib.util.find_spec("iceoryx2") is None:
    sys.modules["iceoryx2"] = types.ModuleType("iceoryx2")
sys.path.insert(0, sys.argv[1])
import roadmap_monitor_client as c
def walk(t, prefix, base):
    for name, kind in t._fields_:
        offset = base + getattr(t, name).offset
        print("%s%s %d" % (prefix, name, offset))
        if isinstance(kind, type) and issubclass(kind, ctypes.Structure):
            walk(kind, prefix + name + ".", offset)
for name in ["NodeWord", "EdgeRecord", "BatchHeader", "ControlRecord", "WitnessRecord", "Hello", "ReportRecord"]:
    t = getattr(c, name)
    print("%s size %d" % (name, ctypes.sizeof(t)))
    walk(t, name + ".", 0)
print("version %d" % c.PROTOCOL_VERSION)
print("dict " + ",".join(sorted(c.ReportRecord().to_dict())))
"#;
    let run = Command::new("python3")
        .args(["-c", script, client])
        .output()
        .expect("python3 runs");
    assert!(
        run.status.success(),
        "{}",
        String::from_utf8_lossy(&run.stderr)
    );
    let text = String::from_utf8(run.stdout).unwrap();
    let mut got = BTreeMap::new();
    let mut version = None;
    let mut dict = None;
    for line in text.lines() {
        if let Some(v) = line.strip_prefix("version ") {
            version = Some(v.parse::<u32>().unwrap());
        } else if let Some(keys) = line.strip_prefix("dict ") {
            dict = Some(keys.to_string());
        } else {
            let (key, value) = line.rsplit_once(' ').unwrap();
            got.insert(key.to_string(), value.parse::<usize>().unwrap());
        }
    }
    assert_eq!(version, Some(PROTOCOL_VERSION));
    // The C names are the Python ones with `rm_` and snake case; sizes and offsets alike.
    let c_name = |python: &str| match python {
        "NodeWord" => "rm_node_word",
        "EdgeRecord" => "rm_edge_record",
        "BatchHeader" => "rm_batch_header",
        "ControlRecord" => "rm_control_record",
        "WitnessRecord" => "rm_witness_record",
        "Hello" => "rm_hello",
        _ => "rm_report_record",
    };
    let mut expected = BTreeMap::new();
    for (key, value) in rust_layouts() {
        for python in [
            "NodeWord",
            "EdgeRecord",
            "BatchHeader",
            "ControlRecord",
            "WitnessRecord",
            "Hello",
            "ReportRecord",
        ] {
            let c = c_name(python);
            if key == format!("{c} size") {
                expected.insert(format!("{python} size"), value);
            } else if let Some(field) = key.strip_prefix(&format!("{c}.")) {
                expected.insert(format!("{python}.{field}"), value);
            }
        }
    }
    // The nested records' own fields, below `numbers`.
    for (path, offset) in report_numbers() {
        expected.insert(format!("ReportRecord.{path}"), offset);
    }
    expected.insert(
        "ReportRecord.numbers.figures".into(),
        offset_of!(ReportRecord, numbers) + offset_of!(roadmap_monitor::CheckpointNumbers, figures),
    );
    assert_eq!(got, expected);
    // Its report dict has every field of the report.
    let dict = dict.unwrap();
    for field in roadmap_monitor::report_fields() {
        assert!(
            dict.split(',').any(|k| k == field.name),
            "the Python client's report lacks {}: {dict}",
            field.name
        );
    }
}

#[test]
fn c_header_compiles_as_cpp_with_iceoryx2_type_names() {
    let dir = std::env::temp_dir().join(format!("rm-cpp-layout-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    let source = dir.join("names.cpp");
    std::fs::write(
        &source,
        format!(
            "#include \"roadmap_monitor.h\"\n#include <cstring>\n\
             static_assert(sizeof(rm_node_word) == 8, \"node word\");\n\
             static_assert(sizeof(rm_report_record) == {}, \"report\");\n\
             int main() {{ return std::strcmp(rm_node_word::IOX2_TYPE_NAME, \"roadmap_monitor::NodeWord\"); }}\n",
            size_of::<ReportRecord>()
        ),
    )
    .unwrap();
    let binary = dir.join("names");
    let compiled = Command::new("c++")
        .args(["-std=c++17", "-Wall", "-Werror", "-I", HEADER_DIR])
        .arg(&source)
        .arg("-o")
        .arg(&binary)
        .output()
        .expect("the system C++ compiler runs");
    assert!(
        compiled.status.success(),
        "{}",
        String::from_utf8_lossy(&compiled.stderr)
    );
    assert!(Command::new(&binary).status().unwrap().success());
    let _ = std::fs::remove_dir_all(&dir);
}
