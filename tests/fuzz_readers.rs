//! Every file reader and `Monitor::restore` against mutated inputs, with a fixed seed:
//! roadmap JSON, witness JSON, event JSON lines, the binary log, GraphML, scene files
//! (boxes and robot types) and snapshots with their CRC fixed up (forgeries). Each input
//! must give a value or a typed error naming the file, never a panic or an absurd
//! allocation; more than 10,000 cases in all, in a few seconds.

use rand::{RngExt, SeedableRng};
use rand_chacha::ChaCha8Rng;
use roadmap_monitor::catalogue::parse_scene;
use roadmap_monitor::io::{EventLines, parse_graphml, parse_roadmap, parse_witnesses};
use roadmap_monitor::log::{LogHeader, LogReader, Recorder, Snapshot};
use roadmap_monitor::space::BoxesSpace;
use roadmap_monitor::{Event, Monitor, MonitorConfig};

/// Pieces that tend to matter to a reader: delimiters, numbers at the edges of their
/// types, markup, and bincode's varint length markers.
const SNIPPETS: &[&[u8]] = &[
    b"{",
    b"}",
    b"[",
    b"]",
    b",",
    b"\"",
    b"\n",
    b"-",
    b"1e308",
    b"-1e308",
    b"1e-50",
    b"18446744073709551615",
    b"NaN",
    b"null",
    b"{\"nodes\":[]}",
    b"<node id=\"x\">",
    b"</graph>",
    b"<graphml>",
    b"&amp;",
    b"<![CDATA[",
    &[0xfb],
    &[0xfc],
    &[0xfd, 0xff, 0xff, 0xff, 0xff, 0xff, 0xff, 0xff, 0x7f],
    &[0xff],
    &[0x00],
];

/// `valid` after 1 to 4 random edits: byte changes, insertions of bytes or snippets,
/// deletions, truncation and duplication of a range.
fn mutate(rng: &mut ChaCha8Rng, valid: &[u8]) -> Vec<u8> {
    let mut bytes = valid.to_vec();
    for _ in 0..rng.random_range(1..=4) {
        let len = bytes.len();
        let at = if len == 0 {
            0
        } else {
            rng.random_range(0..len)
        };
        match rng.random_range(0..7) {
            0 if len > 0 => bytes[at] = rng.random(),
            1 if len > 0 => bytes[at] ^= 1 << rng.random_range(0..8),
            2 => bytes.insert(at, rng.random()),
            3 => {
                let snippet = SNIPPETS[rng.random_range(0..SNIPPETS.len())];
                bytes.splice(at..at, snippet.iter().copied());
            }
            4 if len > 0 => {
                let end = (at + rng.random_range(1..16)).min(len);
                bytes.drain(at..end);
            }
            5 => bytes.truncate(at),
            _ if len > 0 => {
                let end = (at + rng.random_range(1..32)).min(len);
                let copy = bytes[at..end].to_vec();
                bytes.splice(at..at, copy);
            }
            _ => {}
        }
    }
    bytes
}

fn text(bytes: &[u8]) -> String {
    String::from_utf8_lossy(bytes).into_owned()
}

/// Runs `cases` mutations of `valid` through `read`; returns the number of cases.
fn fuzz(seed: u64, cases: usize, valid: &[u8], mut read: impl FnMut(&[u8])) -> usize {
    let mut rng = ChaCha8Rng::seed_from_u64(seed);
    read(valid);
    for _ in 0..cases {
        let input = mutate(&mut rng, valid);
        read(&input);
    }
    cases + 1
}

fn roadmap_text() -> String {
    let nodes: Vec<String> = (0..12)
        .map(|i| format!("{{\"id\": {}, \"q\": [{}, 0.25]}}", i * 7, i as f64 / 12.0))
        .collect();
    let edges: Vec<String> = (1..12)
        .map(|i| format!("[{}, {}]", (i - 1) * 7, i * 7))
        .collect();
    format!(
        "{{\"nodes\": [{}],\n \"edges\": [{}]}}\n",
        nodes.join(", "),
        edges.join(", ")
    )
}

fn graphml_text() -> String {
    let mut text = String::from(
        "<?xml version=\"1.0\"?>\n<graphml>\n<key id=\"key0\" for=\"node\" attr.name=\"coords\" attr.type=\"string\"/>\n<graph id=\"G\" edgedefault=\"undirected\">\n",
    );
    for i in 0..10 {
        text += &format!(
            "<node id=\"n{i}\"><data key=\"key0\">{},{}</data></node>\n",
            i as f64 / 10.0,
            0.5
        );
    }
    for i in 1..10 {
        text += &format!(
            "<edge id=\"e{i}\" source=\"n{}\" target=\"n{i}\"/>\n",
            i - 1
        );
    }
    text + "</graph>\n</graphml>\n"
}

fn binary_log() -> Vec<u8> {
    let config = MonitorConfig::builder(2)
        .witnesses(vec![vec![0.25, 0.75]])
        .build()
        .unwrap();
    let mut recorder = Recorder::new(
        Vec::new(),
        &LogHeader::new(config).with_scene("boxes-2d", 1),
    )
    .unwrap()
    .with_batch_bytes(64);
    for i in 0..16u64 {
        recorder
            .record(&Event::Node {
                id: i,
                q: vec![i as f64 / 16.0, 0.5],
            })
            .unwrap();
        if i > 0 {
            recorder.record(&Event::Edge { a: i - 1, b: i }).unwrap();
        }
        if i % 5 == 4 {
            recorder.record(&Event::Checkpoint).unwrap();
        }
    }
    recorder.finish().unwrap()
}

const BOXES_SCENE: &str = r#"{"type": "boxes", "lower": [0, 0], "upper": [1, 1],
  "obstacles": [{"lower": [0.45, 0.0], "upper": [0.55, 0.6]}, {"lower": [0.1, 0.7], "upper": [0.3, 0.8]}]}"#;

const PLANAR_SCENE: &str = r#"{"type": "planar", "lower": [0, 0], "upper": [4, 2],
  "robot": {"parts": [{"shape": "box", "half_extents": [0.2, 0.1]},
                      {"shape": "polygon", "points": [[0, 0], [0.2, 0], [0.1, 0.2]], "position": [0.2, 0]}]},
  "obstacles": [{"shape": "box", "lower": [1.9, 0], "upper": [2.1, 1.2]},
                {"shape": "polygon", "points": [[3, 1], [3.5, 1], [3.2, 1.6]]}],
  "resolution": 0.01}"#;

const CHAIN_SCENE: &str = r#"{"type": "chain",
 "lower": [0, 0, 0], "upper": [4, 2, 2],
 "robot": {
   "parts": [
     {"shape": "box", "half_extents": [0.4, 0.1, 0.1]},
     {"shape": "capsule", "half_length": 0.3, "radius": 0.1, "position": [0.3, 0, 0], "link": 1}
   ],
   "joints": [
     {"parent": 0, "position": [0.4, 0, 0], "axis": [0, 0, 1], "lower": -1.57, "upper": 1.57}
   ]
 },
 "obstacles": [
   {"shape": "box", "lower": [1.9, -1, -1], "upper": [2.1, 0.8, 3]},
   {"shape": "convex", "points": [[3, 1, 1], [3.5, 1, 1], [3, 1.5, 1], [3, 1, 1.5]]}
 ],
 "local_planner": "safe", "tolerance": 0.001,
 "start": [1, 1, 1, 0, 0, 0, 0], "goal": [3, 0.5, 0.5, 0, 0, 0, 0.5]}"#;

fn sample_snapshot() -> (BoxesSpace, Vec<u8>) {
    let space = BoxesSpace::new(
        vec![0.0, 0.0],
        vec![1.0, 1.0],
        vec![roadmap_monitor::space::AlignedBox::new(
            vec![0.45, 0.0],
            vec![0.55, 0.6],
        )],
    )
    .unwrap();
    let config = MonitorConfig::builder(2)
        .witnesses(
            (0..20)
                .map(|i| vec![(i as f64 + 0.5) / 20.0, 0.9])
                .collect(),
        )
        .build()
        .unwrap();
    let mut monitor = Monitor::new(config, &space).unwrap();
    for i in 0..16u64 {
        monitor
            .add_node(i, &[(i as f64 + 0.5) / 16.0, 0.8])
            .unwrap();
        if i > 0 && i != 8 {
            let _ = monitor.add_edge(i - 1, i);
        }
        if i % 5 == 4 {
            monitor.checkpoint();
        }
    }
    monitor.add_node(99, &[0.2, 0.95]).unwrap();
    let mut bytes = Vec::new();
    monitor.save_snapshot(&mut bytes).unwrap();
    (space, bytes)
}

/// `payload` as a snapshot file with a correct length and CRC: only `restore` can tell.
fn forged(preamble: &[u8], payload: &[u8]) -> Vec<u8> {
    let mut file = preamble[..24].to_vec();
    file[12..20].copy_from_slice(&(payload.len() as u64).to_le_bytes());
    file[20..24].copy_from_slice(&crc32fast::hash(payload).to_le_bytes());
    file.extend_from_slice(payload);
    file
}

/// Restores `file`; a monitor that comes back must keep working.
fn restore(space: &BoxesSpace, file: &[u8]) -> bool {
    let Ok(snapshot) = Snapshot::read_from(file) else {
        return false;
    };
    match Monitor::restore(snapshot, space) {
        Err(e) => {
            assert!(!e.to_string().is_empty());
            false
        }
        Ok(mut monitor) => {
            for i in 0..5u64 {
                let _ = monitor.add_node(1000 + i, &[0.05 + 0.1 * i as f64, 0.3]);
                let _ = monitor.add_edge(1000 + i, i);
            }
            let _ = monitor.remove_node(3);
            monitor.checkpoint();
            let _ = monitor.figures();
            true
        }
    }
}

#[test]
fn every_reader_survives_mutated_input() {
    let start = std::time::Instant::now();
    let mut cases = 0;

    let roadmap = roadmap_text();
    assert!(parse_roadmap("fuzz.json", &roadmap).is_ok());
    cases += fuzz(1, 1500, roadmap.as_bytes(), |b| {
        if let Err(e) = parse_roadmap("fuzz.json", &text(b)) {
            assert!(e.to_string().starts_with("fuzz.json: "), "{e}");
        }
    });

    let witnesses = "{\"witnesses\": [[0.5, 0.05], [0.95, 0.95], [0.1, 0.2]]}\n";
    assert!(parse_witnesses("w.json", witnesses).is_ok());
    cases += fuzz(2, 1000, witnesses.as_bytes(), |b| {
        if let Err(e) = parse_witnesses("w.json", &text(b)) {
            assert!(e.to_string().starts_with("w.json: "), "{e}");
        }
    });

    let lines = "{\"op\": \"node\", \"id\": 0, \"q\": [0.1, 0.1]}\n{\"op\": \"node\", \"id\": 7, \"q\": [0.9, 0.1]}\n{\"op\": \"edge\", \"a\": 0, \"b\": 7}\n{\"op\": \"checkpoint\"}\n{\"op\": \"remove_edge\", \"a\": 0, \"b\": 7}\n{\"op\": \"remove_node\", \"id\": 7}\n{\"op\": \"checkpoint\"}\n";
    cases += fuzz(3, 1500, lines.as_bytes(), |b| {
        for item in EventLines::new("e.jsonl", b) {
            if let Err(e) = item {
                assert!(e.to_string().starts_with("e.jsonl: line "), "{e}");
            }
        }
    });

    let log = binary_log();
    cases += fuzz(4, 1500, &log, |b| {
        if let Ok(reader) = LogReader::new(b) {
            let read = reader.read_all();
            assert!(read.end_offset <= b.len() as u64);
        }
    });

    let graphml = graphml_text();
    assert_eq!(
        parse_graphml("g.graphml", &graphml).unwrap().nodes.len(),
        10
    );
    cases += fuzz(5, 1500, graphml.as_bytes(), |b| {
        if let Err(e) = parse_graphml("g.graphml", &text(b)) {
            assert!(e.to_string().starts_with("g.graphml: "), "{e}");
        }
    });

    for (seed, scene) in [(6, BOXES_SCENE), (7, PLANAR_SCENE), (8, CHAIN_SCENE)] {
        parse_scene("s.json", scene).unwrap();
        cases += fuzz(seed, 700, scene.as_bytes(), |b| {
            if let Err(e) = parse_scene("s.json", &text(b)) {
                assert!(e.to_string().starts_with("s.json"), "{e}");
            }
        });
    }

    // Forged snapshots: every byte of the payload set to each varint length marker and to
    // extremes, then random edits, each with its CRC fixed up.
    let (space, file) = sample_snapshot();
    assert!(restore(&space, &file));
    let payload = file[24..].to_vec();
    for at in 0..payload.len() {
        for value in [0x00, 0x7f, 0xfb, 0xfc, 0xfd, 0xff] {
            let mut bad = payload.clone();
            bad[at] = value;
            restore(&space, &forged(&file, &bad));
            cases += 1;
        }
    }
    cases += fuzz(9, 1500, &payload, |b| {
        restore(&space, &forged(&file, b));
    });

    let seconds = start.elapsed().as_secs_f64();
    assert!(cases >= 10_000, "{cases} cases");
    assert!(seconds < 60.0, "{cases} cases took {seconds:.1} s");
    eprintln!("{cases} fuzz cases in {seconds:.2} s");
}
