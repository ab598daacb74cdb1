//! The layers of docs/design.md ("Layout"), read from the source files: no file of the
//! core names a module above it, and each module above names only the ones its row of the
//! table allows. A new `use` across the layers fails here before it becomes a cycle.

use std::path::{Path, PathBuf};

/// The files of the core, relative to `src/`; every file under `src/monitor/` belongs too.
const CORE_FILES: &[&str] = &[
    "config.rs",
    "confidence.rs",
    "criteria.rs",
    "error.rs",
    "event.rs",
    "report.rs",
    "roadmap.rs",
    "visibility.rs",
];

/// The modules above the core.
const OUTER_MODULES: &[&str] = &[
    "io",
    "log",
    "scene",
    "sampling",
    "ipc",
    "client",
    "cli",
    "compare",
    "space",
    "catalogue",
    "ffi",
    "study",
    "sweep",
];

/// The crate-level modules `text` names: the first segment after each `crate::`, and
/// every first segment of a `crate::{...}` group (nested groups included).
fn crate_modules_named(text: &str) -> Vec<String> {
    let mut named = Vec::new();
    let mut rest = text;
    while let Some(at) = rest.find("crate::") {
        let before = rest[..at].chars().next_back();
        rest = &rest[at + "crate::".len()..];
        // `roadmap_monitor_crate::` or `mycrate::` are other paths.
        if before.is_some_and(|c| c.is_alphanumeric() || c == '_') {
            continue;
        }
        if let Some(group) = rest.strip_prefix('{') {
            // Split the group at its top-level commas; each item starts with its module.
            let (mut depth, mut item) = (1usize, String::new());
            for c in group.chars() {
                match c {
                    '{' => depth += 1,
                    '}' => depth -= 1,
                    _ => {}
                }
                if depth == 0 || (depth == 1 && c == ',') {
                    let name: String = item
                        .trim_start()
                        .chars()
                        .take_while(|c| c.is_alphanumeric() || *c == '_')
                        .collect();
                    if !name.is_empty() {
                        named.push(name);
                    }
                    item.clear();
                    if depth == 0 {
                        break;
                    }
                } else {
                    item.push(c);
                }
            }
        } else {
            let name: String = rest
                .chars()
                .take_while(|c| c.is_alphanumeric() || *c == '_')
                .collect();
            named.push(name);
        }
    }
    named
}

/// The modules above the core, each with the modules besides the core it may name.
const MAY_USE: &[(&str, &[&str])] = &[
    ("space", &[]),
    ("scene", &["space"]),
    ("catalogue", &["space", "scene"]),
    ("compare", &[]),
    ("sampling", &["space"]),
    ("study", &["sampling", "space", "compare"]),
    ("sweep", &["sampling", "space", "catalogue"]),
    ("io", &[]),
    ("log", &["io", "space", "catalogue"]),
    ("client", &[]),
    ("ipc", &["client", "space", "catalogue"]),
    ("ffi", &["space", "client", "ipc"]),
];

fn rust_files_under(dir: &Path, out: &mut Vec<PathBuf>) {
    for entry in std::fs::read_dir(dir).expect("the directory reads") {
        let path = entry.expect("the entry reads").path();
        if path.is_dir() {
            rust_files_under(&path, out);
        } else if path.extension().is_some_and(|e| e == "rs") {
            out.push(path);
        }
    }
}

fn core_files() -> Vec<PathBuf> {
    let src = Path::new(env!("CARGO_MANIFEST_DIR")).join("src");
    let mut files: Vec<PathBuf> = CORE_FILES.iter().map(|f| src.join(f)).collect();
    rust_files_under(&src.join("monitor"), &mut files);
    files
}

#[test]
fn the_reader_finds_every_form_of_path() {
    let named = crate_modules_named(
        "use crate::io::ReadError;\nuse crate::{config::X, log::{A, B}, Monitor};\n\
         /// see [`x`](crate::ipc::Sidecar)\nlet a = mycrate::cli::run();\n\
         use crate::{\n    scene,\n    sampling::Probe,\n};",
    );
    assert_eq!(
        named,
        ["io", "config", "log", "Monitor", "ipc", "scene", "sampling"]
    );
    assert!(!crate_modules_named("use crate::iox::A;").contains(&"io".to_string()));
}

#[test]
fn the_core_names_no_outer_module() {
    let files = core_files();
    assert!(files.len() > CORE_FILES.len(), "src/monitor/ has files");
    let mut offences = Vec::new();
    for path in &files {
        let text = std::fs::read_to_string(path)
            .unwrap_or_else(|e| panic!("{} does not read: {e}", path.display()));
        for module in crate_modules_named(&text) {
            if OUTER_MODULES.contains(&module.as_str()) {
                offences.push(format!("{} names crate::{module}", path.display()));
            }
        }
    }
    assert!(offences.is_empty(), "{}", offences.join("\n"));
}

/// The files of module `name`: `src/name.rs` and everything under `src/name/`.
fn module_files(name: &str) -> Vec<PathBuf> {
    let src = Path::new(env!("CARGO_MANIFEST_DIR")).join("src");
    let mut files = Vec::new();
    if src.join(name).is_dir() {
        rust_files_under(&src.join(name), &mut files);
    }
    if src.join(format!("{name}.rs")).is_file() {
        files.push(src.join(format!("{name}.rs")));
    }
    assert!(!files.is_empty(), "module {name} has no files");
    files
}

#[test]
fn each_outer_module_names_only_what_its_row_allows() {
    let mut offences = Vec::new();
    for (module, allowed) in MAY_USE {
        for path in module_files(module) {
            let text = std::fs::read_to_string(&path)
                .unwrap_or_else(|e| panic!("{} does not read: {e}", path.display()));
            for named in crate_modules_named(&text) {
                let outer = OUTER_MODULES.contains(&named.as_str());
                if outer && named != *module && !allowed.contains(&named.as_str()) {
                    offences.push(format!("{} names crate::{named}", path.display()));
                }
            }
        }
    }
    assert!(offences.is_empty(), "{}", offences.join("\n"));
}

/// Every module of the crate is placed: in the core, in the table, or `cli` (which may use
/// everything), so that a new module cannot slip past the checks above.
#[test]
fn every_module_has_a_layer() {
    let src = Path::new(env!("CARGO_MANIFEST_DIR")).join("src");
    let mut unplaced = Vec::new();
    for entry in std::fs::read_dir(&src).expect("src/ reads") {
        let path = entry.expect("the entry reads").path();
        let file = path
            .file_name()
            .and_then(|n| n.to_str())
            .unwrap_or_default();
        let module = file.strip_suffix(".rs").unwrap_or(file);
        let placed = CORE_FILES.contains(&file)
            || module == "monitor"
            || MAY_USE.iter().any(|(m, _)| *m == module)
            || ["cli", "bin", "lib"].contains(&module);
        if !placed {
            unplaced.push(file.to_string());
        }
    }
    assert!(
        unplaced.is_empty(),
        "place these in docs/design.md's table and here: {unplaced:?}"
    );
}
