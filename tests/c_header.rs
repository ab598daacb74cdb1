//! The C headers under `clients/c/` are cbindgen's output from the Rust definitions, with
//! the committed configurations: a header that differs fails here with the lines that
//! differ. `RM_BLESS_HEADERS=1 cargo test --release --test c_header` rewrites them.

use std::path::Path;

const ROOT: &str = env!("CARGO_MANIFEST_DIR");

/// Each header: its path, its configuration, and the sources it is made from.
const HEADERS: &[(&str, &str, &[&str])] = &[
    (
        "clients/c/roadmap_monitor_report.h",
        "clients/c/report.cbindgen.toml",
        &["src/report.rs"],
    ),
    (
        "clients/c/roadmap_monitor_capi.h",
        "cbindgen.toml",
        &["src/ffi.rs", "src/ffi/sidecar.rs", "src/ffi/threaded.rs"],
    ),
    (
        "clients/c/roadmap_monitor.h",
        "clients/c/wire.cbindgen.toml",
        &["src/client/records.rs", "src/ipc/services.rs"],
    ),
];

/// The header cbindgen makes from `sources` with the configuration at `config`.
fn generate(config: &str, sources: &[&str]) -> String {
    let config = cbindgen::Config::from_file(Path::new(ROOT).join(config)).expect(config);
    let mut builder = cbindgen::Builder::new().with_config(config);
    for source in sources {
        builder = builder.with_src(Path::new(ROOT).join(source));
    }
    let bindings = builder.generate().expect("cbindgen reads the sources");
    let mut bytes = Vec::new();
    bindings.write(&mut bytes);
    String::from_utf8(bytes).expect("a header is text")
}

/// The lines where `committed` and `generated` first differ, numbered, each side.
fn difference(committed: &str, generated: &str) -> String {
    let (a, b): (Vec<&str>, Vec<&str>) = (committed.lines().collect(), generated.lines().collect());
    let first = a
        .iter()
        .zip(&b)
        .position(|(x, y)| x != y)
        .unwrap_or(a.len().min(b.len()));
    let show = |lines: &[&str], sign: char| {
        lines
            .iter()
            .enumerate()
            .skip(first)
            .take(8)
            .map(|(i, l)| format!("{sign}{:5} {l}\n", i + 1))
            .collect::<String>()
    };
    format!("committed:\n{}generated:\n{}", show(&a, '-'), show(&b, '+'))
}

#[test]
fn the_committed_c_headers_are_what_cbindgen_generates() {
    let bless = std::env::var_os("RM_BLESS_HEADERS").is_some();
    let mut stale = Vec::new();
    for (header, config, sources) in HEADERS {
        let generated = generate(config, sources);
        let path = Path::new(ROOT).join(header);
        let committed = std::fs::read_to_string(&path).unwrap_or_default();
        if committed != generated {
            if bless {
                std::fs::write(&path, &generated).expect(header);
            } else {
                stale.push(format!(
                    "{header} differs from cbindgen's output ({config}):\n{}",
                    difference(&committed, &generated)
                ));
            }
        }
    }
    assert!(
        stale.is_empty(),
        "{}\nrun `RM_BLESS_HEADERS=1 cargo test --release --test c_header` and commit the headers",
        stale.join("\n")
    );
}
