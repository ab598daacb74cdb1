//! The binary event log: round trips, cuts at every byte, corruption.

use roadmap_monitor::log::{
    EventFormat, EventRecorder, LOG_MAGIC, LogError, LogHeader, LogReader, Recorder, RecorderSink,
    open_events,
};
use roadmap_monitor::space::BoxesSpace;
use roadmap_monitor::{Criterion, Event, Monitor, MonitorConfig, UsableBasis};

fn config() -> MonitorConfig {
    MonitorConfig::builder(2)
        .usable_fraction(0.2)
        .usable_basis(UsableBasis::Total)
        .witnesses(vec![vec![0.1, 0.9], vec![0.5, 0.5], vec![0.9, 0.1]])
        .criterion(Criterion::spec(2, 0.02, 0.1).named("mine"))
        .build()
        .unwrap()
}

/// A small run: three checkpoints, with a record per checkpoint and, with a tiny batch
/// size, several records between them.
fn small_log(batch_bytes: usize) -> (Vec<u8>, Vec<Event>) {
    let header = LogHeader::new(config()).with_scene("boxes-2d", 0xfeed);
    let mut recorder = Recorder::new(Vec::new(), &header)
        .unwrap()
        .with_batch_bytes(batch_bytes);
    let mut events = Vec::new();
    for i in 0..9u64 {
        events.push(Event::Node {
            id: i * 1000,
            q: vec![i as f64 / 10.0, 0.5],
        });
        if i > 0 {
            events.push(Event::Edge {
                a: i * 1000,
                b: (i - 1) * 1000,
            });
        }
        if i % 3 == 2 {
            events.push(Event::Checkpoint);
        }
    }
    events.push(Event::RemoveEdge { a: 0, b: 1000 });
    events.push(Event::RemoveNode { id: 8000 });
    for e in &events {
        recorder.record(e).unwrap();
    }
    (recorder.finish().unwrap(), events)
}

#[test]
fn round_trip_keeps_header_and_events() {
    let (bytes, events) = small_log(64 << 10);
    assert!(bytes.starts_with(&LOG_MAGIC));
    let reader = LogReader::new(&bytes[..]).unwrap();
    assert_eq!(reader.header().config, config());
    assert_eq!(reader.header().scene.as_deref(), Some("boxes-2d"));
    assert_eq!(reader.header().scene_fingerprint, Some(0xfeed));
    let log = reader.read_all();
    assert!(log.stop.is_none(), "{:?}", log.stop);
    assert_eq!(log.events, events);
    // One record per checkpoint, plus the tail.
    assert_eq!(log.records, 4);
    assert_eq!(log.end_offset, bytes.len() as u64);
}

/// Offsets at which each record ends, and the events before each.
fn record_ends(bytes: &[u8]) -> Vec<(u64, usize)> {
    let mut reader = LogReader::new(bytes).unwrap();
    let mut ends = vec![(reader.offset(), 0)];
    let mut count = 0;
    while let Some(record) = reader.next_record().unwrap() {
        count += record.len();
        ends.push((reader.offset(), count));
    }
    ends
}

#[test]
fn a_cut_at_every_byte_keeps_every_whole_record() {
    for batch in [1, 20, 64 << 10] {
        let (bytes, events) = small_log(batch);
        let ends = record_ends(&bytes);
        let header_end = ends[0].0 as usize;
        for cut in 0..=bytes.len() {
            let prefix = &bytes[..cut];
            match LogReader::new(prefix) {
                Err(e) => {
                    assert!(cut < header_end, "cut {cut}: {e}");
                    // An empty file is no log; any other cut header is a cut.
                    assert_eq!(e.is_truncation(), cut > 0, "cut {cut}: {e}");
                    assert_eq!(e.offset(), 0);
                }
                Ok(reader) => {
                    assert!(cut >= header_end);
                    let log = reader.read_all();
                    // The last record that ends at or before the cut.
                    let &(end, count) = ends
                        .iter()
                        .rev()
                        .find(|(end, _)| *end as usize <= cut)
                        .unwrap();
                    assert_eq!(log.end_offset, end, "cut {cut}");
                    assert_eq!(log.events, events[..count], "cut {cut}");
                    match log.stop {
                        None => assert_eq!(end as usize, cut),
                        Some(e) => {
                            assert!(e.is_truncation(), "cut {cut}: {e}");
                            assert_eq!(e.offset(), end, "cut {cut}");
                            assert!(e.to_string().contains(&format!("byte {end}")));
                        }
                    }
                }
            }
        }
    }
}

#[test]
fn a_flipped_byte_is_an_error_with_its_offset_and_earlier_records_stand() {
    let (bytes, events) = small_log(20);
    let ends = record_ends(&bytes);
    let header_end = ends[0].0 as usize;
    for at in 0..bytes.len() {
        for mask in [0x01u8, 0x80, 0xff] {
            let mut bad = bytes.clone();
            bad[at] ^= mask;
            match LogReader::new(&bad[..]) {
                Err(e) => {
                    assert!(at < header_end, "flip at {at}: {e}");
                    assert!(e.offset() <= at as u64);
                }
                Ok(reader) => {
                    let log = reader.read_all();
                    if at < header_end {
                        // Only a flip that leaves the header equal in meaning gets here
                        // (none does: the CRC covers the payload, and the preamble is
                        // checked field by field).
                        panic!("flip at {at} in the header was accepted");
                    }
                    // The record holding the flipped byte.
                    let i = ends.iter().position(|(end, _)| *end as usize > at).unwrap();
                    let (start, count) = ends[i - 1];
                    assert_eq!(log.events[..count], events[..count], "flip at {at}");
                    match log.stop {
                        Some(e) => {
                            assert_eq!(log.events.len(), count, "flip at {at}");
                            assert_eq!(e.offset(), start, "flip at {at}: {e}");
                        }
                        None => panic!("flip at {at} went unseen"),
                    }
                }
            }
        }
    }
}

#[test]
fn wrong_magic_version_and_huge_lengths_are_errors() {
    let (bytes, _) = small_log(64 << 10);
    assert!(matches!(
        LogReader::new(&b"{\"op\":\"checkpoint\"}\n"[..]),
        Err(LogError::NotALog { .. })
    ));
    assert!(matches!(
        LogReader::new(&b""[..]),
        Err(LogError::NotALog { .. })
    ));
    let mut v99 = bytes.clone();
    v99[8] = 99;
    let e = LogReader::new(&v99[..]).unwrap_err();
    assert!(
        matches!(e, LogError::Unsupported { version: 99, .. }),
        "{e}"
    );
    assert_eq!(e.offset(), 8);
    let mut huge_header = bytes.clone();
    huge_header[12..16].copy_from_slice(&u32::MAX.to_le_bytes());
    assert!(matches!(
        LogReader::new(&huge_header[..]),
        Err(LogError::TooLarge { offset: 12, .. })
    ));
    // A header length within bounds but beyond the file: a cut, no big allocation.
    let mut long_header = bytes[..20].to_vec();
    long_header[12..16].copy_from_slice(&(1u32 << 29).to_le_bytes());
    assert!(
        LogReader::new(&long_header[..])
            .unwrap_err()
            .is_truncation()
    );
    // A record length beyond the maximum.
    let header_end = record_ends(&bytes)[0].0 as usize;
    let mut huge_record = bytes[..header_end].to_vec();
    huge_record.extend_from_slice(&u32::MAX.to_le_bytes());
    huge_record.extend_from_slice(&[0; 4]);
    let log = LogReader::new(&huge_record[..]).unwrap().read_all();
    assert!(
        matches!(log.stop, Some(LogError::TooLarge { offset, .. }) if offset == header_end as u64)
    );
    // A zero-length record.
    let mut empty = bytes[..header_end].to_vec();
    empty.extend_from_slice(&[0; 8]);
    let log = LogReader::new(&empty[..]).unwrap().read_all();
    assert!(matches!(log.stop, Some(LogError::Decode { .. })));
}

#[test]
fn a_record_whose_crc_matches_but_payload_is_garbage_is_a_decode_error() {
    let (bytes, _) = small_log(64 << 10);
    let header_end = record_ends(&bytes)[0].0 as usize;
    let mut forged = bytes[..header_end].to_vec();
    let payload = [9u8, 1, 2, 3];
    forged.extend_from_slice(&(payload.len() as u32).to_le_bytes());
    forged.extend_from_slice(&crc32fast::hash(&payload).to_le_bytes());
    forged.extend_from_slice(&payload);
    let log = LogReader::new(&forged[..]).unwrap().read_all();
    match log.stop {
        Some(LogError::Decode { offset, .. }) => assert_eq!(offset, header_end as u64 + 8),
        other => panic!("{other:?}"),
    }
}

#[test]
fn open_events_tells_jsonl_from_binary() {
    let dir = std::env::temp_dir().join(format!("rm-log-test-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    let (bytes, events) = small_log(64 << 10);
    let binary = dir.join("run.rmlog");
    std::fs::write(&binary, &bytes).unwrap();
    let source = open_events(&binary).unwrap();
    assert_eq!(source.format(), EventFormat::Binary);
    assert_eq!(source.header().unwrap().config, config());
    let read: Vec<Event> = source.collect::<Result<_, _>>().unwrap();
    assert_eq!(read, events);

    let jsonl = dir.join("run.jsonl");
    let text: String = events
        .iter()
        .map(|e| serde_json::to_string(e).unwrap() + "\n")
        .collect();
    std::fs::write(&jsonl, text).unwrap();
    let source = open_events(&jsonl).unwrap();
    assert_eq!(source.format(), EventFormat::Jsonl);
    assert!(source.header().is_none());
    let read: Vec<Event> = source.collect::<Result<_, _>>().unwrap();
    assert_eq!(read, events);

    std::fs::write(
        &jsonl,
        "{\"op\": \"checkpoint\"}\n{\"op\": \"node\", \"id\": -1, \"q\": []}\n",
    )
    .unwrap();
    let results: Vec<_> = open_events(&jsonl).unwrap().collect();
    assert_eq!(results.len(), 2);
    let message = results[1].as_ref().unwrap_err().to_string();
    assert!(
        message.contains("run.jsonl") && message.contains("line 2"),
        "{message}"
    );

    let cut = dir.join("cut.rmlog");
    std::fs::write(&cut, &bytes[..bytes.len() - 1]).unwrap();
    let results: Vec<_> = open_events(&cut).unwrap().collect();
    let message = results.last().unwrap().as_ref().unwrap_err().to_string();
    assert!(
        message.contains("cut.rmlog") && message.contains("byte"),
        "{message}"
    );
    std::fs::remove_dir_all(&dir).unwrap();
}

#[test]
fn a_recorded_run_replays_to_the_same_reports() {
    let space = BoxesSpace::unit(2);
    let recorder = Recorder::new(Vec::new(), &LogHeader::new(config())).unwrap();
    let mut live = Monitor::new(config(), &space)
        .unwrap()
        .with_sink(RecorderSink::new(recorder, |e| panic!("{e}")));
    let mut reports = Vec::new();
    for i in 0..40u64 {
        let q = [(i * 37 % 100) as f64 / 100.0, (i * 59 % 100) as f64 / 100.0];
        live.add_node(i, &q).unwrap();
        if i > 1 {
            live.add_edges(i, &[i / 2, i / 3]).unwrap();
        }
        assert!(live.add_edge(i, i).is_err());
        if i % 7 == 6 {
            reports.push(live.checkpoint());
        }
    }
    let (_, sink) = live.into_parts();
    let log = LogReader::new(&sink.finish().unwrap().finish().unwrap()[..])
        .unwrap()
        .read_all();
    assert!(log.stop.is_none());
    let mut monitor = Monitor::new(log.header.config.clone(), &space).unwrap();
    let replayed: Vec<_> = log
        .events
        .iter()
        .filter_map(|e| monitor.apply(e).unwrap())
        .collect();
    assert_eq!(replayed, reports);
}

#[test]
fn appending_to_a_cut_log_drops_the_torn_record_and_goes_on() {
    let dir = std::env::temp_dir().join(format!("rm-log-append-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    let (bytes, events) = small_log(20);
    let header_end = record_ends(&bytes)[0].0 as usize;
    for cut in (header_end..=bytes.len()).step_by(7) {
        let path = dir.join("cut.rmlog");
        std::fs::write(&path, &bytes[..cut]).unwrap();
        let (mut recorder, before) = Recorder::append(&path).unwrap();
        assert_eq!(before.events, events[..before.events.len()]);
        assert_eq!(recorder.bytes_written(), before.end_offset);
        for e in &events[before.events.len()..] {
            recorder.record(e).unwrap();
        }
        recorder.finish().unwrap();
        let after = LogReader::open(&path).unwrap().read_all();
        assert!(after.stop.is_none(), "cut {cut}: {:?}", after.stop);
        assert_eq!(after.events, events, "cut {cut}");
        assert_eq!(after.header.config, config());
    }
    // A corrupted record is not silently buried under new ones.
    let path = dir.join("bad.rmlog");
    let mut bad = bytes.clone();
    bad[header_end + 9] ^= 1;
    std::fs::write(&path, &bad).unwrap();
    let error = Recorder::append(&path).unwrap_err();
    assert!(
        error.to_string().contains("bad.rmlog") && error.to_string().contains("checksum"),
        "{error}"
    );
    std::fs::remove_dir_all(&dir).unwrap();
}

#[test]
fn a_full_disk_is_an_error_naming_the_offset() {
    // /dev/full accepts the open and fails every write with ENOSPC.
    if !std::path::Path::new("/dev/full").exists() {
        return;
    }
    let header = LogHeader::new(config());
    match Recorder::create("/dev/full", &header) {
        Err(e @ roadmap_monitor::log::RecordError::Write { offset: 0, .. }) => {
            assert!(e.to_string().contains("byte 0"), "{e}");
        }
        other => panic!("{other:?}"),
    }
    // A pipe whose reader goes away after the header: the first record is the error,
    // at the offset where it was to go.
    let (reader, writer) = std::io::pipe().unwrap();
    let mut recorder = Recorder::new(writer, &header).unwrap();
    let header_bytes = recorder.bytes_written();
    drop(reader);
    recorder
        .record(&Event::Node {
            id: 0,
            q: vec![0.5, 0.5],
        })
        .unwrap();
    match recorder.record(&Event::Checkpoint) {
        Err(roadmap_monitor::log::RecordError::Write { offset, .. }) => {
            assert_eq!(offset, header_bytes)
        }
        other => panic!("{other:?}"),
    }
    assert_eq!(recorder.records(), 0);
}

#[test]
fn events_too_large_for_a_record_are_refused_and_big_batches_are_split() {
    let header = LogHeader::new(config());
    let mut recorder = Recorder::new(Vec::new(), &header).unwrap();
    recorder
        .record(&Event::Node {
            id: 1,
            q: vec![0.5, 0.5],
        })
        .unwrap();
    // 2.1 million values: 16.8 MB, above the 16 MiB record maximum.
    let huge = vec![0.5; 2_100_000];
    match recorder.record_node(2, &huge) {
        Err(e @ roadmap_monitor::log::RecordError::TooLarge { .. }) => {
            assert!(e.to_string().contains("exceeds"), "{e}")
        }
        other => panic!("{other:?}"),
    }
    // 1.1 million values (8.8 MB) twice: each fits, the two do not share a record.
    let big = vec![0.25; 1_100_000];
    recorder.record_node(3, &big).unwrap();
    recorder.record_node(4, &big).unwrap();
    let many: Vec<u64> = (0..1_200_000).collect();
    recorder.record_edges(1, &many).unwrap();
    assert_eq!(recorder.events(), 3 + many.len() as u64);
    let log = LogReader::new(&recorder.finish().unwrap()[..])
        .unwrap()
        .read_all();
    assert!(log.stop.is_none(), "{:?}", log.stop);
    assert_eq!(log.events.len(), 3 + many.len());
    assert_eq!(
        log.events[1],
        Event::Node {
            id: 3,
            q: big.clone()
        }
    );
    assert_eq!(log.events[3], Event::Edge { a: 1, b: 0 });
    assert_eq!(log.events.last(), Some(&Event::Edge { a: 1, b: 1_199_999 }));
}
