//! Fuzzing with a fixed seed: the contents of MCAP chunks (records of every kind, forged
//! lengths, mutated bodies, bad events) through the library's streaming reader, and the
//! `criteria --grid` parser against a model of its grammar. More than 20,000 cases each, in
//! seconds in release.

mod mcap_craft;

use mcap_craft::{chunk, encode, event_channel, file, message, record};
use rand::{RngExt, SeedableRng};
use rand_chacha::ChaCha8Rng;
use roadmap_monitor::Event;
use roadmap_monitor::cli::{MAX_GRID_RULES, parse_grids};
use roadmap_monitor::log::McapReader;

fn random_event(rng: &mut ChaCha8Rng) -> Event {
    let id = |rng: &mut ChaCha8Rng| match rng.random_range(0..4) {
        0 => rng.random_range(0..250),
        1 => rng.random_range(250..70_000),
        2 => rng.random(),
        _ => u64::MAX,
    };
    match rng.random_range(0..5) {
        0 => Event::Node {
            id: id(rng),
            q: (0..rng.random_range(0..4)).map(|_| rng.random()).collect(),
        },
        1 => Event::Edge {
            a: id(rng),
            b: id(rng),
        },
        2 => Event::RemoveEdge {
            a: id(rng),
            b: id(rng),
        },
        3 => Event::RemoveNode { id: id(rng) },
        _ => Event::Checkpoint,
    }
}

/// A record that a chunk must not hold.
fn intruder(rng: &mut ChaCha8Rng) -> Vec<u8> {
    let opcode = [
        0x01u8, 0x02, 0x06, 0x07, 0x08, 0x09, 0x0A, 0x0B, 0x0C, 0x0D, 0x0E, 0x0F, 0x10, 0x80, 0xFF,
    ][rng.random_range(0..15)];
    let body: Vec<u8> = (0..rng.random_range(0..16)).map(|_| rng.random()).collect();
    record(opcode, &body)
}

enum Damage {
    /// Nothing: the reader must give every event.
    None,
    /// A record of a kind chunks do not hold, after the first `before` events.
    Intruder { before: usize },
    /// Random edits of the chunk's bytes (the CRC left out, so that the records are read).
    Bytes,
    /// An undecodable event appended to a message.
    BadEvent { before: Option<usize> },
}

#[test]
fn mcap_chunk_contents_never_panic_and_lose_nothing_silently() {
    let mut rng = ChaCha8Rng::seed_from_u64(2026);
    let mut counts = [0usize; 4];
    for case in 0..24_000 {
        let mut events = Vec::new();
        let mut data = Vec::new();
        let damage = match case % 4 {
            0 => Damage::None,
            1 => Damage::Intruder { before: 0 },
            2 => Damage::Bytes,
            _ => Damage::BadEvent { before: None },
        };
        let mut damage = damage;
        let chunks = rng.random_range(1..4);
        let damaged_chunk = rng.random_range(0..chunks);
        for c in 0..chunks {
            let mut records = if c == 0 { event_channel() } else { Vec::new() };
            let least =
                usize::from(c == damaged_chunk && matches!(damage, Damage::BadEvent { .. }));
            for _ in 0..rng.random_range(least..4) {
                let batch: Vec<Event> = (0..rng.random_range(0..6))
                    .map(|_| random_event(&mut rng))
                    .collect();
                let mut payload = encode(&batch);
                let log_time = events.len() as u64;
                let mut bad = false;
                if c == damaged_chunk
                    && let Damage::BadEvent { before } = &mut damage
                    && before.is_none()
                {
                    *before = Some(events.len() + batch.len());
                    payload.extend(
                        [[9u8, 0].as_slice(), &[0, 3], &[5, 1, 200]][rng.random_range(0..3)],
                    );
                    bad = true;
                }
                events.extend(batch);
                records.extend(message(1, log_time, &payload));
                if bad {
                    break;
                }
                if rng.random_range(0..8) == 0 {
                    // Messages of a channel never announced are skipped.
                    records.extend(message(9, 0, b"ignored"));
                }
            }
            if c == damaged_chunk {
                match &mut damage {
                    Damage::Intruder { before } => {
                        *before = events.len();
                        records.extend(intruder(&mut rng));
                    }
                    Damage::Bytes => {
                        for _ in 0..rng.random_range(1..4) {
                            if records.is_empty() {
                                break;
                            }
                            let at = rng.random_range(0..records.len());
                            match rng.random_range(0..3) {
                                0 => records[at] = rng.random(),
                                1 => records[at] ^= 1 << rng.random_range(0..8),
                                _ => records.truncate(at),
                            }
                        }
                    }
                    _ => {}
                }
            }
            let crc = !matches!(damage, Damage::Bytes) && rng.random();
            data.extend(chunk(&records, crc));
            if matches!(damage, Damage::Intruder { .. } | Damage::BadEvent { .. })
                && c == damaged_chunk
            {
                break;
            }
        }
        let bytes = file(&data);
        let mut got = Vec::new();
        let mut error = None;
        match McapReader::new(&bytes[..]) {
            Ok(reader) => {
                for item in reader {
                    match item {
                        Ok(e) => got.push(e),
                        Err(e) => {
                            error = Some(e.to_string());
                            break;
                        }
                    }
                }
            }
            Err(e) => error = Some(e.to_string()),
        }
        // Every error is a sentence with a place, never a debug form.
        if let Some(message) = &error {
            assert!(!message.contains("{ ") && !message.is_empty(), "{message}");
        }
        let same = |a: &[Event], b: &[Event]| format!("{a:?}") == format!("{b:?}");
        match damage {
            Damage::None => {
                assert!(error.is_none(), "case {case}: {error:?}");
                assert!(same(&got, &events), "case {case}");
                counts[0] += 1;
            }
            Damage::Intruder { before } => {
                let message = error.unwrap_or_else(|| panic!("case {case}: no error"));
                assert!(
                    message.contains("inside the chunk"),
                    "case {case}: {message}"
                );
                assert!(same(&got, &events[..before]), "case {case}");
                counts[1] += 1;
            }
            Damage::BadEvent { before } => {
                let before = before.expect("a bad event was written");
                let message = error.unwrap_or_else(|| panic!("case {case}: no error"));
                assert!(
                    message.contains("does not decode"),
                    "case {case}: {message}"
                );
                assert!(same(&got, &events[..before]), "case {case}");
                counts[3] += 1;
            }
            Damage::Bytes => {
                // A damaged chunk gives events or a typed error, never more events than
                // were written (a length field cannot conjure any).
                assert!(got.len() <= events.len() + bytes.len(), "case {case}");
                counts[2] += 1;
            }
        }
    }
    assert!(counts.iter().all(|&c| c >= 5_000), "{counts:?}");
}

/// The values a generated grid key holds, and how many rules the model expects.
fn key_values(rng: &mut ChaCha8Rng, key: &str) -> (String, Option<u64>) {
    match rng.random_range(0..8) {
        // A comma list of good values.
        0..=3 => {
            let n = rng.random_range(1..4);
            let values: Vec<String> = (0..n)
                .map(|_| match key {
                    "window" => rng.random_range(1..6).to_string(),
                    "max_nodes" => {
                        if rng.random() {
                            "none".into()
                        } else {
                            rng.random_range(0..5000).to_string()
                        }
                    }
                    "delta" => format!("{:.2}", rng.random_range(0.01..0.5)),
                    "bound" => format!("{:.3}", rng.random_range(0.001..0.5)),
                    _ => format!("{:.3}", rng.random_range(0.001..0.5)),
                })
                .collect();
            let distinct = values.len() as u64;
            (values.join(","), Some(distinct))
        }
        // A range with a known count.
        4 | 5 => {
            let count = rng.random_range(1..30u64);
            let (start, step) = match key {
                "window" | "max_nodes" => (1.0, 1.0),
                _ => (0.001, 0.001),
            };
            let stop = start + step * (count - 1) as f64;
            (format!("{start}:{stop}:{step}"), Some(count))
        }
        // A range far too long, or wrapping: refused.
        6 => {
            let step = ["1e-20", "1e-300", "5e-324", "0.0000001"][rng.random_range(0..4)];
            (format!("0:1:{step}"), None)
        }
        // Garbage.
        _ => {
            let junk = [
                "", "x", "1:2", "1:0:1", "nan", "inf", "1e400", "-1", "0:1:0", ":", ",", "1,,2",
            ];
            (junk[rng.random_range(0..junk.len())].to_string(), None)
        }
    }
}

#[test]
fn grids_parse_to_exactly_the_product_or_refuse() {
    let mut rng = ChaCha8Rng::seed_from_u64(26);
    let spec_keys = ["window", "eps", "rho", "max_nodes"];
    let confident_keys = ["delta", "bound", "tolerance", "max_nodes"];
    let mut accepted = 0;
    for case in 0..25_000 {
        let mut grids = Vec::new();
        let mut expected: Option<u64> = Some(0);
        for _ in 0..rng.random_range(1..3) {
            let keys = if rng.random() {
                &spec_keys
            } else {
                &confident_keys
            };
            let mut parts = Vec::new();
            let mut product: Option<u64> = Some(1);
            for key in keys.iter() {
                if rng.random_range(0..3) == 0 {
                    continue;
                }
                let (values, count) = key_values(&mut rng, key);
                parts.push(format!("{key}={values}"));
                product = product.zip(count).map(|(p, c)| p * c);
            }
            if rng.random_range(0..50) == 0 {
                // A huge but well-formed grid: refused before it is built.
                parts = vec!["window=1:1000:1".into(), "eps=0.0001:0.1:0.0001".into()];
                product = Some(1000 * 1000);
            }
            if rng.random_range(0..40) == 0 {
                match parts.first().cloned() {
                    Some(first) => parts.push(first),
                    None => parts.extend(["eps=0.1".to_string(), "eps=0.2".to_string()]),
                }
                product = None;
            }
            if rng.random_range(0..40) == 0 {
                parts.push("bogus=1".into());
                product = None;
            }
            // With confident keys named, the spec keys are refused; without, the
            // confident grid is only max_nodes and reads as a spec grid.
            grids.push(parts.join(";"));
            expected = expected.zip(product).map(|(e, p)| e + p);
        }
        let result = parse_grids(&grids);
        match (&result, expected) {
            (Ok(rules), Some(n)) => {
                assert_eq!(rules.len() as u64, n, "case {case}: {grids:?}");
                accepted += 1;
            }
            (Ok(rules), None) => panic!("case {case}: {grids:?} gave {} rules", rules.len()),
            (Err(message), Some(n)) => {
                // Only a grid too large (or a value a rule refuses) may fail when the
                // model expects rules.
                assert!(
                    n > MAX_GRID_RULES
                        || message.contains("must")
                        || message.contains("not a")
                        || message.contains("in (0"),
                    "case {case}: {grids:?}: {message}"
                );
            }
            (Err(message), None) => {
                assert!(message.starts_with("--grid #"), "case {case}: {message}");
            }
        }
        if let Ok(rules) = &result {
            assert!(rules.len() as u64 <= MAX_GRID_RULES);
        }
    }
    assert!(accepted > 5_000, "{accepted}");
}
