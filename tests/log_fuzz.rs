//! Fuzzing the readers with property tests: random bytes, mutated valid logs and JSON
//! lines. Every input gives events or an error with its offset or line, never a panic;
//! and the corpus in tests/corpus/ (small hand-made and mutated files) reads as expected.

use proptest::prelude::*;
use roadmap_monitor::io::EventLines;
use roadmap_monitor::log::{EventRecorder, LOG_MAGIC, LogHeader, LogReader, Recorder, open_events};
use roadmap_monitor::{Criterion, Event, MonitorConfig};
use std::path::Path;

fn valid_log() -> Vec<u8> {
    let config = MonitorConfig::builder(2)
        .witnesses(vec![vec![0.25, 0.75]])
        .criterion(Criterion::spec(2, 0.02, 0.1) | Criterion::node_cap(50))
        .build()
        .unwrap();
    let mut recorder = Recorder::new(
        Vec::new(),
        &LogHeader::new(config).with_scene("boxes-2d", 1),
    )
    .unwrap()
    .with_batch_bytes(40);
    for i in 0..12u64 {
        recorder
            .record(&Event::Node {
                id: i * 300,
                q: vec![i as f64 / 12.0, 0.5],
            })
            .unwrap();
        if i > 0 {
            recorder
                .record(&Event::Edge {
                    a: i * 300,
                    b: (i - 1) * 300,
                })
                .unwrap();
        }
        if i > 2 {
            recorder.record_edges(i * 300, &[0, 300]).unwrap();
        }
        if i % 4 == 3 {
            recorder.record(&Event::Checkpoint).unwrap();
        }
    }
    recorder.finish().unwrap()
}

/// Reads `bytes` to the end; checks what a reader promises whatever the bytes.
fn check_log(bytes: &[u8]) {
    match LogReader::new(bytes) {
        Err(e) => {
            assert!(e.offset() <= bytes.len() as u64, "{e}");
            assert!(!e.to_string().is_empty());
        }
        Ok(reader) => {
            let log = reader.read_all();
            assert!(log.end_offset <= bytes.len() as u64);
            match &log.stop {
                None => assert_eq!(log.end_offset, bytes.len() as u64),
                Some(e) => {
                    assert!(
                        e.offset() >= log.end_offset && e.offset() <= bytes.len() as u64,
                        "{e}"
                    )
                }
            }
        }
    }
}

fn check_jsonl(bytes: &[u8]) {
    let mut last_line = 0;
    for item in EventLines::new("fuzz.jsonl", bytes) {
        match item {
            Ok((line, _)) => {
                assert!(line > last_line);
                last_line = line;
            }
            Err(e) => {
                assert!(e.line.is_some_and(|l| l > last_line), "{e}");
                assert!(e.to_string().starts_with("fuzz.jsonl: line "), "{e}");
            }
        }
    }
}

proptest! {
    #![proptest_config(ProptestConfig::with_cases(512))]

    #[test]
    fn random_bytes_never_panic(bytes in prop::collection::vec(any::<u8>(), 0..400)) {
        check_log(&bytes);
        check_jsonl(&bytes);
    }

    #[test]
    fn random_bytes_after_the_magic_never_panic(bytes in prop::collection::vec(any::<u8>(), 0..400)) {
        let mut log = LOG_MAGIC.to_vec();
        log.extend_from_slice(&[1, 0, 0, 0]);
        log.extend(bytes);
        check_log(&log);
    }

    #[test]
    fn mutated_logs_never_panic(
        edits in prop::collection::vec((any::<prop::sample::Index>(), any::<u8>()), 1..6),
        cut in any::<prop::sample::Index>(),
    ) {
        let mut bytes = valid_log();
        for (at, value) in &edits {
            let i = at.index(bytes.len());
            bytes[i] = *value;
        }
        check_log(&bytes);
        let end = cut.index(bytes.len() + 1);
        check_log(&bytes[..end]);
    }

    /// A record forged with a good CRC over random payload bytes: decoding, not the CRC,
    /// must hold the line.
    #[test]
    fn forged_records_with_good_crcs_never_panic(payload in prop::collection::vec(any::<u8>(), 1..200)) {
        let mut bytes = valid_log();
        bytes.extend_from_slice(&(payload.len() as u32).to_le_bytes());
        bytes.extend_from_slice(&crc32fast::hash(&payload).to_le_bytes());
        bytes.extend_from_slice(&payload);
        check_log(&bytes);
    }

    #[test]
    fn mutated_jsonl_never_panics(
        edits in prop::collection::vec((any::<prop::sample::Index>(), any::<u8>()), 1..6),
    ) {
        let mut bytes = std::fs::read(corpus("valid.jsonl")).unwrap();
        for (at, value) in &edits {
            let i = at.index(bytes.len());
            bytes[i] = *value;
        }
        check_jsonl(&bytes);
    }

    #[test]
    fn jsonl_like_lines_never_panic(lines in prop::collection::vec(
        prop_oneof![
            Just("{\"op\": \"node\", \"id\": 1, \"q\": [0.5, 0.5]}".to_string()),
            Just("{\"op\": \"edge\", \"a\": 1, \"b\": 2}".to_string()),
            Just("{\"op\": \"checkpoint\"}".to_string()),
            "\\PC{0,40}",
            "\\{\"op\": \"[a-z_]{0,12}\", \"(id|a|b|q)\": (-?[0-9]{1,25}|\\[[0-9., e-]{0,20}\\]|null|\"x\")\\}",
        ],
        0..12,
    )) {
        check_jsonl(lines.join("\n").as_bytes());
    }
}

fn corpus(name: &str) -> std::path::PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR"))
        .join("tests/corpus")
        .join(name)
}

/// Writes the binary corpus files when asked (ROADMAP_MONITOR_WRITE_CORPUS=1), so they
/// can be remade after a format change; otherwise checks them.
#[test]
fn corpus_reads_as_expected() {
    let log = valid_log();
    if std::env::var_os("ROADMAP_MONITOR_WRITE_CORPUS").is_some() {
        std::fs::write(corpus("valid.rmlog"), &log).unwrap();
        std::fs::write(corpus("cut.rmlog"), &log[..log.len() - 7]).unwrap();
        let mut flipped = log.clone();
        let at = log.len() / 2;
        flipped[at] ^= 0x10;
        std::fs::write(corpus("flipped.rmlog"), &flipped).unwrap();
        let mut huge = log[..60.min(log.len())].to_vec();
        huge[12..16].copy_from_slice(&u32::MAX.to_le_bytes());
        std::fs::write(corpus("huge-header-length.rmlog"), &huge).unwrap();
        let mut version = log.clone();
        version[8] = 99;
        std::fs::write(corpus("version-99.rmlog"), &version).unwrap();
    }
    let read = |name: &str| std::fs::read(corpus(name)).unwrap();
    assert_eq!(
        read("valid.rmlog"),
        log,
        "the format changed: remake the corpus"
    );
    let all = LogReader::new(&log[..]).unwrap().read_all();
    assert!(all.stop.is_none());
    let cut = LogReader::new(&read("cut.rmlog")[..]).unwrap().read_all();
    assert!(cut.stop.unwrap().is_truncation());
    assert_eq!(cut.events, all.events[..cut.events.len()]);
    let flipped = LogReader::new(&read("flipped.rmlog")[..])
        .unwrap()
        .read_all();
    assert!(flipped.stop.is_some_and(|e| !e.is_truncation()));
    assert!(LogReader::new(&read("huge-header-length.rmlog")[..]).is_err());
    assert!(LogReader::new(&read("version-99.rmlog")[..]).is_err());

    for entry in
        std::fs::read_dir(Path::new(env!("CARGO_MANIFEST_DIR")).join("tests/corpus")).unwrap()
    {
        let path = entry.unwrap().path();
        let bytes = std::fs::read(&path).unwrap();
        check_log(&bytes);
        check_jsonl(&bytes);
        // Whatever the kind, open_events reads it to the end or to an error.
        if let Ok(source) = open_events(&path) {
            for item in source {
                if item.is_err() {
                    break;
                }
            }
        }
    }
    let events: Vec<_> = EventLines::new("valid.jsonl", &read("valid.jsonl")[..])
        .collect::<Result<_, _>>()
        .unwrap();
    assert_eq!(events.len(), 6);
    let bad: Vec<_> = EventLines::new("bad-line-3.jsonl", &read("bad-line-3.jsonl")[..]).collect();
    assert_eq!(bad.last().unwrap().as_ref().unwrap_err().line, Some(3));
}
