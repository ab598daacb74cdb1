//! MCAP recordings (issue 17): round trips between the three event formats, replay alike
//! from all three, the checkpoint channel equal to `replay --json`, cuts at many bytes,
//! bad files refused with one line naming file, channel and log time or offset, and a
//! sidecar recording killed with SIGKILL keeping every checkpoint it had flushed.

mod helpers;

use helpers::{TempDir, binary, json_lines, stderr, stdout};

mod ipc_common;

use ipc_common::{SidecarProcess, prm_stream, unique_service};
use roadmap_monitor::catalogue::load_scene;
use roadmap_monitor::client::MonitorClient;
use roadmap_monitor::ipc::{ConnectOptions, SidecarClient};
use roadmap_monitor::log::{
    CHECKPOINTS_TOPIC, EVENTS_ENCODING, EVENTS_SCHEMA, EVENTS_TOPIC, EventFormat, EventRecorder,
    LogHeader, McapReadError, McapReader, McapRecorder, RecorderSink, open_events,
};
use roadmap_monitor::{Event, Monitor, MonitorConfig};
use std::collections::BTreeMap;
use std::io::Cursor;
use std::time::{Duration, Instant};

/// A 2-D run in boxes-2d's bounds with 30 witnesses and a removal, as JSON lines.
fn write_run(dir: &TempDir) -> (String, String) {
    let mut text = String::new();
    let mut state = 12345u64;
    let mut next = || {
        state = state
            .wrapping_mul(6364136223846793005)
            .wrapping_add(1442695040888963407);
        (state >> 11) as f64 / (1u64 << 53) as f64
    };
    for i in 0..300u64 {
        text += &format!(
            "{{\"op\": \"node\", \"id\": {}, \"q\": [{}, {}]}}\n",
            i * 3 + 1,
            next(),
            next()
        );
        if i > 0 {
            let j = (next() * i as f64) as u64;
            text += &format!(
                "{{\"op\": \"edge\", \"a\": {}, \"b\": {}}}\n",
                i * 3 + 1,
                j * 3 + 1
            );
        }
        if i == 150 {
            text += "{\"op\": \"remove_node\", \"id\": 4}\n";
        }
        if i % 25 == 24 {
            text += "{\"op\": \"checkpoint\"}\n";
        }
    }
    let witnesses: Vec<String> = (0..30)
        .map(|_| format!("[{}, {}]", next(), next()))
        .collect();
    let events = dir.path("run.jsonl");
    let w = dir.path("w.json");
    std::fs::write(&events, text).unwrap();
    std::fs::write(&w, format!("{{\"witnesses\": [{}]}}", witnesses.join(", "))).unwrap();
    (events, w)
}

fn events_of(path: &str) -> Vec<Event> {
    open_events(path)
        .unwrap()
        .collect::<Result<_, _>>()
        .unwrap()
}

/// Every message of `topic` in a whole MCAP file, read with the `mcap` crate's own
/// reader: (log time, data).
fn topic_messages(bytes: &[u8], topic: &str) -> Vec<(u64, Vec<u8>)> {
    mcap::MessageStream::new(bytes)
        .unwrap()
        .map(|m| m.unwrap())
        .filter(|m| m.channel.topic == topic)
        .map(|m| (m.log_time, m.data.into_owned()))
        .collect()
}

fn convert(from: &str, to: &str, extra: &[&str]) {
    let mut args = vec!["convert", "--events", from, "--out", to];
    args.extend_from_slice(extra);
    let out = binary(&args);
    assert!(
        out.status.success(),
        "convert {from} {to}: {}",
        stderr(&out)
    );
}

#[test]
fn round_trips_keep_every_event_and_all_three_formats_replay_alike() {
    let dir = TempDir::new("round");
    let (jsonl, w) = write_run(&dir);
    let settings = ["--scene", "boxes-2d", "--witnesses", w.as_str()];
    let (bin_log, mcap_file) = (dir.path("run.rmlog"), dir.path("run.mcap"));
    convert(&jsonl, &bin_log, &settings);
    convert(&jsonl, &mcap_file, &settings);
    assert_eq!(open_events(&mcap_file).unwrap().format(), EventFormat::Mcap);

    // JSONL -> MCAP -> JSONL and binary -> MCAP -> binary keep every event.
    let original = events_of(&jsonl);
    assert!(original.contains(&Event::RemoveNode { id: 4 }));
    let back = dir.path("back.jsonl");
    convert(&mcap_file, &back, &[]);
    assert_eq!(events_of(&back), original);
    let from_binary = dir.path("from-binary.mcap");
    convert(&bin_log, &from_binary, &[]);
    let binary_back = dir.path("back.rmlog");
    convert(&from_binary, &binary_back, &[]);
    assert_eq!(events_of(&binary_back), events_of(&bin_log));
    assert_eq!(events_of(&from_binary), original);
    // The settings travel too: the binary log's header equals the MCAP file's.
    assert_eq!(
        open_events(&binary_back).unwrap().header(),
        open_events(&bin_log).unwrap().header()
    );
    assert_eq!(
        open_events(&mcap_file).unwrap().header(),
        open_events(&bin_log).unwrap().header()
    );

    // Replay: the same reports from all three (the logs carry scene and witnesses).
    let mut jsonl_args = vec!["replay", "--json", "--events", jsonl.as_str()];
    jsonl_args.extend_from_slice(&settings);
    let from_jsonl = binary(&jsonl_args);
    assert!(from_jsonl.status.success(), "{}", stderr(&from_jsonl));
    let reports = stdout(&from_jsonl);
    assert_eq!(reports.lines().count(), 12);
    for file in [&bin_log, &mcap_file, &from_binary] {
        let out = binary(&["replay", "--json", "--events", file]);
        assert!(out.status.success(), "{file}: {}", stderr(&out));
        assert_eq!(stdout(&out), reports, "{file}");
    }

    // The checkpoint channel holds exactly what replay prints, at the checkpoint
    // events' indices.
    let bytes = std::fs::read(&mcap_file).unwrap();
    let checkpoints = topic_messages(&bytes, CHECKPOINTS_TOPIC);
    let printed = json_lines(&reports);
    let from_channel: Vec<serde_json::Value> = checkpoints
        .iter()
        .map(|(_, data)| serde_json::from_slice(data).unwrap())
        .collect();
    assert_eq!(from_channel, printed);
    let indices: Vec<u64> = original
        .iter()
        .enumerate()
        .filter(|(_, e)| **e == Event::Checkpoint)
        .map(|(i, _)| i as u64)
        .collect();
    let times: Vec<u64> = checkpoints.iter().map(|(t, _)| *t).collect();
    assert_eq!(times, indices);
    // Every figure of the schema is in every message, and nothing else.
    let schema = mcap::MessageStream::new(&bytes)
        .unwrap()
        .map(|m| m.unwrap())
        .find(|m| m.channel.topic == CHECKPOINTS_TOPIC)
        .and_then(|m| m.channel.schema.clone())
        .unwrap();
    assert_eq!(schema.encoding, "jsonschema");
    let schema: serde_json::Value = serde_json::from_slice(&schema.data).unwrap();
    let properties: Vec<&String> = schema["properties"].as_object().unwrap().keys().collect();
    for message in &from_channel {
        let keys: Vec<&String> = message.as_object().unwrap().keys().collect();
        assert_eq!(keys, properties);
    }
    for figure in [
        "coverage_low",
        "coverage_high",
        "connectivity_low",
        "connectivity_high",
    ] {
        assert!(printed[0][figure].is_number(), "{figure}");
    }

    // The event channel's log times follow the run: non-decreasing event indices.
    let event_times: Vec<u64> = topic_messages(&bytes, EVENTS_TOPIC)
        .iter()
        .map(|(t, _)| *t)
        .collect();
    assert!(
        event_times.windows(2).all(|w| w[0] < w[1]),
        "{event_times:?}"
    );
    assert_eq!(event_times[0], 0);

    // eval takes a recorded run for its roadmap: the figures of the run's end.
    let eval = |file: &str| {
        let out = binary(
            &["eval", "--roadmap", file, "--json"]
                .iter()
                .copied()
                .chain(settings)
                .collect::<Vec<_>>(),
        );
        assert!(out.status.success(), "eval {file}: {}", stderr(&out));
        serde_json::from_str::<serde_json::Value>(&stdout(&out)).unwrap()
    };
    let figures = eval(&mcap_file);
    assert_eq!(figures, eval(&bin_log));
    let last = printed.last().unwrap();
    for key in ["nodes", "edges", "components", "coverage", "connectivity"] {
        assert_eq!(figures[key], last[key], "{key}");
    }

    // criteria reads MCAP as it reads the binary log.
    for file in [&bin_log, &mcap_file] {
        let out = binary(&["criteria", "--events", file, "--json"]);
        assert!(out.status.success(), "criteria {file}: {}", stderr(&out));
    }
    let a = binary(&["criteria", "--events", &bin_log, "--json"]);
    let b = binary(&["criteria", "--events", &mcap_file, "--json"]);
    assert_eq!(
        stdout(&a).replace(&bin_log, "F"),
        stdout(&b).replace(&mcap_file, "F")
    );
}

#[test]
fn run_out_writes_a_run_mcap_that_replays_to_the_run_s_own_reports() {
    let dir = TempDir::new("run");
    let out_dir = dir.path("out");
    let out = binary(&["run", "--out", &out_dir, "--max-nodes", "300", "--json"]);
    assert!(out.status.success(), "{}", stderr(&out));
    let recording = format!("{out_dir}/run.mcap");
    let replay = binary(&["replay", "--json", "--events", &recording]);
    assert!(replay.status.success(), "{}", stderr(&replay));
    let replayed = json_lines(&stdout(&replay));
    let metrics = json_lines(&std::fs::read_to_string(format!("{out_dir}/metrics.jsonl")).unwrap());
    assert_eq!(replayed.len(), metrics.len());
    for (r, m) in replayed.iter().zip(&metrics) {
        for (key, value) in r.as_object().unwrap() {
            assert_eq!(&m[key], value, "{key}");
        }
    }
    let bytes = std::fs::read(&recording).unwrap();
    let channel: Vec<serde_json::Value> = topic_messages(&bytes, CHECKPOINTS_TOPIC)
        .iter()
        .map(|(_, d)| serde_json::from_slice(d).unwrap())
        .collect();
    assert_eq!(channel, replayed);
}

/// A recorded stream with removals, through a monitor's `RecorderSink` in memory, with small
/// event messages: the bytes, the events, and the live reports.
fn recorded(batch: usize) -> (Vec<u8>, Vec<Event>, Vec<serde_json::Value>) {
    let mut events = prm_stream(400, 40, 0.2, 3);
    events.insert(200, Event::RemoveNode { id: 11 });
    let config = MonitorConfig::builder(2)
        .witnesses(ipc_common::witnesses(20, 5))
        .build()
        .unwrap();
    let fingerprint = load_scene("boxes-2d").unwrap().fingerprint;
    let recorder = McapRecorder::in_memory(
        &LogHeader::new(config.clone()).with_scene("boxes-2d", fingerprint),
    )
    .unwrap()
    .with_batch_bytes(batch);
    let monitor = Monitor::new(config, ipc_common::scene_space()).unwrap();
    let mut run = monitor.with_sink(RecorderSink::new(recorder, |e| panic!("{e}")));
    let mut accepted = Vec::new();
    let mut reports = Vec::new();
    for event in &events {
        if let Ok(report) = run.apply(event) {
            accepted.push(event.clone());
            if let Some(report) = report {
                reports.push(report.to_json());
            }
        }
    }
    let (_, sink) = run.into_parts();
    let recorder = sink.finish().unwrap();
    assert_eq!(recorder.events(), accepted.len() as u64);
    (recorder.finish().unwrap().into_inner(), accepted, reports)
}

#[test]
fn the_library_recorder_keeps_events_reports_and_settings() {
    let (bytes, events, reports) = recorded(1 << 16);
    let reader = McapReader::new(&bytes[..]).unwrap();
    let header = reader.header().unwrap().clone();
    assert_eq!(header.scene.as_deref(), Some("boxes-2d"));
    assert_eq!(
        header.scene_fingerprint,
        Some(load_scene("boxes-2d").unwrap().fingerprint)
    );
    assert_eq!(header.config.witness_count(), 20);
    let back: Vec<Event> = reader.collect::<Result<_, _>>().unwrap();
    assert_eq!(back, events);
    let channel: Vec<serde_json::Value> = topic_messages(&bytes, CHECKPOINTS_TOPIC)
        .iter()
        .map(|(_, d)| serde_json::from_slice(d).unwrap())
        .collect();
    assert_eq!(channel, reports);
    // The settings are an MCAP metadata record a viewer shows.
    let summary = mcap::Summary::read(&bytes).unwrap().unwrap();
    assert_eq!(summary.metadata_indexes.len(), 1);
    assert_eq!(summary.metadata_indexes[0].name, "roadmap_monitor.header");
}

#[test]
fn a_cut_at_any_of_many_bytes_replays_every_whole_chunk_and_says_where() {
    let (bytes, events, _) = recorded(200);
    let mut previous = 0;
    let mut cuts = 0;
    for cut in (0..=bytes.len()).step_by(7).chain([bytes.len()]) {
        let piece = &bytes[..cut];
        let reader = match McapReader::new(piece) {
            Ok(reader) => reader,
            Err(e) => {
                assert!(e.is_truncation(), "cut {cut}: {e}");
                continue;
            }
        };
        let mut read = Vec::new();
        let mut stop = None;
        for item in reader {
            match item {
                Ok(event) => read.push(event),
                Err(e) => stop = Some(e),
            }
        }
        assert_eq!(read, events[..read.len()], "cut {cut}");
        assert!(
            read.len() >= previous,
            "cut {cut}: fewer events than a shorter cut"
        );
        previous = read.len();
        match stop {
            Some(e) => {
                assert!(e.is_truncation(), "cut {cut}: {e}");
                assert!(e.to_string().starts_with("byte "), "{e}");
                cuts += 1;
            }
            None => assert_eq!(
                read.len(),
                events.len(),
                "cut {cut}: ended early with no error"
            ),
        }
    }
    assert_eq!(previous, events.len());
    assert!(cuts > 100);
}

/// The offsets of the top-level records of a whole MCAP file: (opcode, offset, length).
fn records(bytes: &[u8]) -> Vec<(u8, usize, usize)> {
    let mut at = 8;
    let mut out = Vec::new();
    while at + 9 <= bytes.len() - 8 {
        let length = u64::from_le_bytes(bytes[at + 1..at + 9].try_into().unwrap()) as usize;
        out.push((bytes[at], at, length));
        at += 9 + length;
    }
    out
}

#[test]
fn bad_files_exit_2_with_one_line_naming_file_channel_and_place() {
    let dir = TempDir::new("bad");
    let (bytes, _, _) = recorded(1 << 16);
    let check = |name: &str, bytes: &[u8], needles: &[&str]| {
        let path = dir.path(name);
        std::fs::write(&path, bytes).unwrap();
        for command in ["replay", "criteria", "convert"] {
            let mut args = vec![command, "--events", path.as_str()];
            let out_path = dir.path("out.jsonl");
            if command == "convert" {
                args.extend(["--out", out_path.as_str()]);
            }
            let out = binary(&args);
            let err = stderr(&out);
            assert_eq!(out.status.code(), Some(2), "{command} {name}: {err}");
            assert_eq!(err.lines().count(), 1, "{command} {name}: {err}");
            assert!(err.contains(&path), "{command} {name}: {err}");
            for needle in needles {
                assert!(
                    err.contains(needle),
                    "{command} {name}: {err} lacks {needle}"
                );
            }
        }
    };

    // A corrupt chunk: one flipped byte inside the first chunk's records.
    let chunk = records(&bytes)
        .into_iter()
        .find(|(op, ..)| *op == 0x06)
        .unwrap();
    let mut corrupt = bytes.clone();
    corrupt[chunk.1 + 9 + chunk.2 - 20] ^= 0x40;
    check(
        "corrupt.mcap",
        &corrupt,
        &["chunk checksum mismatch", &format!("byte {}", chunk.1)],
    );
    match McapReader::new(&corrupt[..]).map(|r| r.collect::<Result<Vec<_>, _>>()) {
        Ok(Err(McapReadError::Corrupt { offset, .. })) => assert_eq!(offset, chunk.1 as u64),
        other => panic!("{other:?}"),
    }

    // A wrong schema on the roadmap channel.
    let wrong = foreign_file(EVENTS_TOPIC, "cbor", EVENTS_SCHEMA, &[4]);
    check(
        "wrong-schema.mcap",
        &wrong,
        &["channel /roadmap/events", "wrong schema", "cbor"],
    );

    // The right channel, and a message that does not decode.
    let undecodable = foreign_file(EVENTS_TOPIC, EVENTS_ENCODING, EVENTS_SCHEMA, &[0, 1, 0xff]);
    check(
        "undecodable.mcap",
        &undecodable,
        &["channel /roadmap/events", "log time 7", "does not decode"],
    );

    // Another tool's file: no roadmap channel.
    let camera = foreign_file("/camera/info", "json", "Info", b"{}");
    check("camera.mcap", &camera, &["no roadmap channel"]);
    assert!(matches!(
        McapReader::new(&camera[..]),
        Err(McapReadError::NoRoadmapChannel)
    ));

    // Nothing read before the damage is lost: a bad message after good ones.
    let mut recorder =
        McapRecorder::in_memory(&LogHeader::new(MonitorConfig::builder(2).build().unwrap()))
            .unwrap();
    recorder.record_node(0, &[0.5, 0.5]).unwrap();
    recorder.flush().unwrap();
    recorder.record_node(1, &[0.25, 0.5]).unwrap();
    recorder.flush().unwrap();
    let mut good = recorder.finish().unwrap().into_inner();
    let chunk = records(&good)
        .into_iter()
        .rfind(|(op, ..)| *op == 0x06)
        .unwrap();
    good[chunk.1 + 9 + chunk.2 - 3] ^= 0x01;
    let read: Vec<_> = McapReader::new(&good[..]).unwrap().collect();
    assert_eq!(read.len(), 2, "{read:?}");
    assert_eq!(
        read[0].as_ref().unwrap(),
        &Event::Node {
            id: 0,
            q: vec![0.5, 0.5]
        }
    );
    assert!(matches!(read[1], Err(McapReadError::Corrupt { .. })));
}

/// `foreign` written out: a whole MCAP file of one channel and one message at log time 7.
fn foreign_file(topic: &str, encoding: &str, schema: &str, data: &[u8]) -> Vec<u8> {
    let mut writer = mcap::WriteOptions::new()
        .compression(None)
        .create(Cursor::new(Vec::new()))
        .unwrap();
    let schema = writer.add_schema(schema, EVENTS_ENCODING, b"").unwrap();
    let channel = writer
        .add_channel(schema, topic, encoding, &BTreeMap::new())
        .unwrap();
    writer
        .write_to_known_channel(
            &mcap::records::MessageHeader {
                channel_id: channel,
                sequence: 0,
                log_time: 7,
                publish_time: 7,
            },
            data,
        )
        .unwrap();
    writer.finish().unwrap();
    writer.into_inner().into_inner()
}

const WAIT: Duration = Duration::from_secs(20);

#[test]
fn a_sidecar_recording_killed_with_sigkill_keeps_every_flushed_checkpoint() {
    let events = prm_stream(3000, 100, 0.05, 11);
    let dir = TempDir::new("kill");
    for kill_after in [1usize, 5, 12] {
        let service = unique_service(&format!("mcap-kill-{kill_after}"));
        let path = dir.path(&format!("run-{kill_after}.mcap"));
        let mut sidecar = SidecarProcess::spawn(&service, &["--record", &path, "--once"]);
        let started = Instant::now();
        let mut client = loop {
            match SidecarClient::connect(&service, ConnectOptions::new(2)) {
                Ok(client) => break client,
                Err(_) if started.elapsed() < WAIT => std::thread::sleep(Duration::from_millis(50)),
                Err(e) => panic!("{e}"),
            }
        };
        let mut reports = Vec::new();
        let mut sent = 0;
        for event in &events {
            sent += 1;
            match event {
                Event::Node { id, q } => client.add_node(*id, q).unwrap(),
                Event::Edge { a, b } => client.add_edge(*a, *b).unwrap(),
                Event::Checkpoint => {
                    let n = client.checkpoint().unwrap();
                    // The report comes after the checkpoint was recorded and synced.
                    reports.push(client.wait_for_report(n, WAIT).unwrap());
                    if reports.len() == kill_after {
                        break;
                    }
                }
                _ => unreachable!(),
            }
        }
        // More events after the last flushed checkpoint, then the kill.
        for event in events[sent..].iter().take(500) {
            if let Event::Node { id, q } = event {
                client.add_node(*id, q).unwrap();
            }
        }
        sidecar.kill(); // SIGKILL on Unix
        let mut read = Vec::new();
        let mut stop = None;
        for item in open_events(&path).unwrap() {
            match item {
                Ok(event) => read.push(event),
                Err(e) => stop = Some(e),
            }
        }
        if let Some(e) = &stop {
            assert!(e.is_truncation(), "a kill may only cut the file: {e}");
        }
        let checkpoints = read.iter().filter(|e| **e == Event::Checkpoint).count();
        assert!(
            checkpoints >= kill_after,
            "{checkpoints} checkpoints in the file, {kill_after} were flushed"
        );
        // The sidecar may take a batch's nodes before its edges: the file holds what it
        // accepted, which replays to exactly the reports it sent.
        let header = open_events(&path).unwrap().header().unwrap().clone();
        let mut monitor = Monitor::new(header.config, ipc_common::scene_space()).unwrap();
        let replayed: Vec<_> = read
            .iter()
            .filter_map(|e| monitor.apply(e).unwrap())
            .collect();
        for (sent, again) in reports.iter().zip(&replayed) {
            assert_eq!(sent.report, *again);
        }
        // And their reports are on the checkpoint channel, equal to what the sidecar sent.
        let bytes = std::fs::read(&path).unwrap();
        let mut channel = Vec::new();
        for message in mcap::MessageStream::new(&bytes).unwrap() {
            match message {
                Ok(m) if m.channel.topic == CHECKPOINTS_TOPIC => {
                    channel.push(serde_json::from_slice::<serde_json::Value>(&m.data).unwrap())
                }
                Ok(_) => {}
                Err(_) => break,
            }
        }
        assert!(channel.len() >= kill_after);
        for (sent, recorded) in reports.iter().zip(&channel) {
            assert_eq!(sent.report.to_json(), *recorded);
        }
    }
}

#[test]
fn every_flipped_byte_and_random_tails_are_errors_or_events_never_panics() {
    // A small recording: 40 events of the stream, two checkpoints, several chunks.
    let mut events: Vec<Event> = prm_stream(30, 10, 0.3, 4).into_iter().take(40).collect();
    events.push(Event::Checkpoint);
    let header = LogHeader::new(MonitorConfig::builder(2).build().unwrap());
    let mut recorder = McapRecorder::in_memory(&header)
        .unwrap()
        .with_batch_bytes(100);
    for event in &events {
        recorder
            .record_ref(roadmap_monitor::EventRef::from_event(event))
            .unwrap();
    }
    let bytes = recorder.finish().unwrap().into_inner();
    let mut errors = 0;
    for at in 0..bytes.len() {
        for flip in [0x01u8, 0xff] {
            let mut bad = bytes.clone();
            bad[at] ^= flip;
            let Ok(reader) = McapReader::new(&bad[..]) else {
                errors += 1;
                continue;
            };
            let mut read = Vec::new();
            for item in reader {
                match item {
                    Ok(event) => read.push(event),
                    Err(_) => {
                        errors += 1;
                        break;
                    }
                }
            }
            // Chunks are CRC-checked: what reads is what was recorded.
            assert_eq!(
                read,
                events[..read.len().min(events.len())],
                "byte {at} ^ {flip:#x}"
            );
        }
    }
    assert!(
        errors > bytes.len(),
        "{errors} errors in {} flips",
        2 * bytes.len()
    );
    // Random bytes after the magic, including forged huge lengths.
    let mut state = 99u64;
    for length in [1usize, 9, 10, 100, 5000] {
        for _ in 0..50 {
            let mut file = b"\x89MCAP0\r\n".to_vec();
            for _ in 0..length {
                state = state.wrapping_mul(6364136223846793005).wrapping_add(1);
                file.push((state >> 56) as u8);
            }
            if let Ok(reader) = McapReader::new(&file[..]) {
                assert!(reader.count() <= length);
            }
        }
    }
}
