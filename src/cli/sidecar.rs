//! `roadmap-monitor sidecar`: a monitor in its own process, fed over iceoryx2.

use super::CliError;
use crate::client::{EventSink, Hello, NoSink, REPORT_FINAL, StreamReport};
use crate::ipc::{SessionEnd, Sidecar, SidecarConfig, SidecarObserver};
use crate::log::{LogHeader, RecordError, Recorder, RecorderSink, SyncFile};
use crate::{BuildError, Criterion, MonitorConfig};

#[derive(clap::Args, Debug)]
pub struct Args {
    /// Scene file or built-in scene name; a planner's hello must match its dimension and
    /// fingerprint.
    #[arg(long)]
    scene: String,
    /// Witness file, JSON `{"witnesses": [[..], ..]}`, used when a planner sends no
    /// witnesses.
    #[arg(long, conflicts_with = "witness_count")]
    witnesses: Option<String>,
    /// Sample this many witnesses uniformly from C-free instead: uniform in the bounds,
    /// kept when valid.
    #[arg(long)]
    witness_count: Option<usize>,
    /// Seed for --witness-count.
    #[arg(long, default_value_t = 1)]
    seed: u64,
    /// The NAME of the services `roadmap-monitor/NAME/*`.
    #[arg(long)]
    service: String,
    #[command(flatten)]
    usable: super::common::UsableArgs,
    #[command(flatten)]
    criterion: super::common::CriterionChoice,
    /// Exit when the first planner session ends (goodbye or death) instead of waiting for
    /// the next planner.
    #[arg(long)]
    once: bool,
    /// Print one JSON object per report on standard output.
    #[arg(long)]
    json: bool,
    /// Record every accepted event to this file, flushed to disk at every checkpoint: an
    /// MCAP recording (with the checkpoint reports) when FILE ends in `.mcap`, else the
    /// binary event log (session 2 and later get `.2`, `.3`, ... appended; a name already taken
    /// is skipped for the next number, never overwritten). Refused at start-up when FILE
    /// exists or cannot be created.
    #[arg(long)]
    record: Option<std::path::PathBuf>,
    /// Microseconds to keep polling for the planner's next message before blocking (a
    /// message within it costs no wake-up; at most this much CPU time per pause; 0: block
    /// at once).
    #[arg(long, default_value_t = crate::ipc::IDLE_SPIN.as_micros() as u64)]
    idle_spin_us: u64,
}

/// The recording of session `number` (1-based): FILE, then FILE.2, FILE.3, ...
fn record_path(base: &std::path::Path, number: u64) -> std::path::PathBuf {
    if number == 1 {
        return base.to_path_buf();
    }
    let mut name = base.as_os_str().to_owned();
    name.push(format!(".{number}"));
    name.into()
}

/// Whether `--record` names an MCAP file (by its `.mcap` extension).
fn is_mcap(base: &std::path::Path) -> bool {
    base.extension().is_some_and(|e| e == "mcap")
}

/// Creates `path`, failing if it exists.
fn create_new(path: &std::path::Path) -> std::io::Result<std::fs::File> {
    std::fs::OpenOptions::new()
        .write(true)
        .create_new(true)
        .open(path)
}

/// Refuses `--record FILE` at start-up when FILE exists or cannot be created (the test
/// file is removed again: the recording starts with the first session).
fn check_record_path(path: &std::path::Path) -> Result<(), CliError> {
    match create_new(path) {
        Ok(file) => {
            drop(file);
            std::fs::remove_file(path).map_err(|e| {
                CliError::bad_input(format!("--record {}: cannot remove: {e}", path.display()))
            })
        }
        Err(e) if e.kind() == std::io::ErrorKind::AlreadyExists => {
            Err(CliError::bad_input(format!(
                "--record {}: exists; a recording is never overwritten (move it or pick another path)",
                path.display()
            )))
        }
        Err(e) => Err(CliError::bad_input(format!(
            "--record {}: cannot create: {e}",
            path.display()
        ))),
    }
}

fn read_witness_file(path: &str) -> Result<Vec<Vec<f64>>, CliError> {
    crate::io::read_witnesses(path).map_err(|e| CliError::bad_input(e.to_string()))
}

struct Printer {
    json: bool,
    record: Option<std::path::PathBuf>,
    scene_name: String,
    scene_fingerprint: u64,
    sessions: u64,
}

impl SidecarObserver for Printer {
    fn session_started(&mut self, hello: &Hello, config: &MonitorConfig) -> Box<dyn EventSink> {
        eprintln!(
            "roadmap-monitor sidecar: session {} started ({} witnesses)",
            hello.session,
            config.witness_count()
        );
        self.sessions += 1;
        let Some(base) = &self.record else {
            return Box::new(NoSink);
        };
        let header = LogHeader::new(config.clone())
            .with_scene(self.scene_name.clone(), self.scene_fingerprint);
        // The session's number, or the next one whose file does not exist yet: an existing
        // file (a crashed sidecar's log) is never truncated.
        let opened = loop {
            let path = record_path(base, self.sessions);
            match create_new(&path) {
                Err(e) if e.kind() == std::io::ErrorKind::AlreadyExists => self.sessions += 1,
                result => break (path, result),
            }
        };
        let (path, file) = opened;
        let stopped = |path: &std::path::Path, error: &dyn std::fmt::Display| {
            eprintln!(
                "roadmap-monitor sidecar: {}: recording stopped: {error}",
                path.display()
            );
        };
        let file = match file {
            Ok(file) => SyncFile::new(file),
            Err(e) => {
                stopped(&path, &format!("cannot create: {e}"));
                return Box::new(NoSink);
            }
        };
        // The base name's extension chooses the format (a later session's `x.mcap.2` too).
        let sink: Result<Box<dyn EventSink>, RecordError> = if is_mcap(base) {
            #[cfg(feature = "mcap")]
            {
                let path = path.clone();
                crate::log::McapRecorder::new(file, &header).map(|recorder| {
                    Box::new(RecorderSink::new(recorder, move |e| stopped(&path, e)))
                        as Box<dyn EventSink>
                })
            }
            #[cfg(not(feature = "mcap"))]
            Err(RecordError::Header(
                "this build writes no MCAP (the `mcap` feature is off)".into(),
            ))
        } else {
            let path = path.clone();
            Recorder::new(file, &header).map(|recorder| {
                Box::new(RecorderSink::new(recorder, move |e| stopped(&path, e)))
                    as Box<dyn EventSink>
            })
        };
        match sink {
            Ok(sink) => {
                eprintln!(
                    "roadmap-monitor sidecar: session {} records to {}",
                    hello.session,
                    path.display()
                );
                sink
            }
            Err(e) => {
                stopped(&path, &e);
                Box::new(NoSink)
            }
        }
    }

    fn session_refused(&mut self, hello: &Hello, reason: &str) {
        eprintln!(
            "roadmap-monitor sidecar: refused session {}: {reason}",
            hello.session
        );
    }

    fn report(&mut self, session: u64, kind: u32, report: &StreamReport) {
        if self.json {
            let mut line = report.report.to_json();
            if let Some(map) = line.as_object_mut() {
                map.insert("session".into(), session.into());
                map.insert(
                    "kind".into(),
                    if kind == REPORT_FINAL {
                        "final"
                    } else {
                        "checkpoint"
                    }
                    .into(),
                );
                map.insert("accepted_events".into(), report.accepted_events.into());
                map.insert("rejected_nodes".into(), report.rejected.nodes.into());
                map.insert("rejected_edges".into(), report.rejected.edges.into());
                map.insert("rejected_removals".into(), report.rejected.removals.into());
                map.insert("rejected_messages".into(), report.rejected.messages.into());
            }
            crate::cli::outln!("{line}");
        } else {
            let r = &report.report;
            crate::cli::outln!(
                "checkpoint {}: {} nodes, {} edges, coverage {:.4}, connectivity {:.4}, converged {}",
                r.checkpoint,
                r.figures.nodes,
                r.figures.edges,
                r.figures.coverage,
                r.figures.connectivity,
                r.converged
            );
        }
    }

    fn session_ended(&mut self, session: u64, end: SessionEnd) {
        eprintln!("roadmap-monitor sidecar: session {session} ended: {end}");
    }
}

pub fn run(args: Args) -> Result<(), CliError> {
    super::common::check_service_name("--service", &args.service)?;
    if let Some(count) = args.witness_count {
        super::common::check_count(
            "--witness-count",
            count as u64,
            0,
            super::common::MAX_WITNESS_COUNT,
        )?;
    }
    let scene = super::common::scene(&args.scene)?;
    let mut config = SidecarConfig::new(&args.service, scene.clone());
    config.usable_fraction = args.usable.usable_fraction;
    config.usable_basis = args.usable.usable_basis;
    config.criterion = args.criterion.resolve(Criterion::default())?;
    config.confidence = args.criterion.confidence_or(crate::DEFAULT_CONFIDENCE)?;
    config.once = args.once;
    config.idle_spin = std::time::Duration::from_micros(args.idle_spin_us);
    if let Some(path) = &args.witnesses {
        config.witnesses = read_witness_file(path)?;
    } else if let Some(count) = args.witness_count {
        // Uniform as every sampler of the crate means it (the space's `sample_uniform`),
        // kept when valid: robot scenes too.
        let sampled = MonitorConfig::builder(scene.space.state_dimension())
            .sample_witnesses(&*scene.space, count, args.seed)
            .build()
            .map_err(|e| CliError::bad_input(format!("--witness-count: {e}")))?;
        config.witnesses = sampled.witnesses().map(<[f64]>::to_vec).collect();
    }
    if let Some(path) = &args.record {
        check_record_path(path)?;
    }
    let mut sidecar = Sidecar::new(config).map_err(|e| match e {
        crate::ipc::SidecarError::Config(refused) => {
            CliError::bad_input(config_refusal(&refused, args.witnesses.as_deref()))
        }
        other => CliError::failure(other.to_string()),
    })?;
    eprintln!(
        "roadmap-monitor sidecar: serving roadmap-monitor/{}/ (scene {}, {}-D)",
        args.service,
        scene.name,
        scene.space.state_dimension()
    );
    super::keep_serving_without_stdout();
    let mut printer = Printer {
        json: args.json,
        record: args.record.clone(),
        scene_name: scene.name.clone(),
        scene_fingerprint: scene.fingerprint,
        sessions: 0,
    };
    sidecar
        .run(&mut printer)
        .map_err(|e| CliError::failure(e.to_string()))
}

/// The one line for a sidecar config the builder refused, naming the flag (or the
/// witness file) it came from.
fn config_refusal(refused: &BuildError, witness_file: Option<&str>) -> String {
    match (refused, witness_file) {
        (BuildError::Witness { .. }, Some(path)) => format!("{path}: {refused}"),
        (BuildError::Witness { .. }, None) => format!("--witness-count: {refused}"),
        (BuildError::UsableFraction(_), _) => format!("--usable-fraction: {refused}"),
        (BuildError::Confidence(_), _) => format!("--confidence: {refused}"),
        _ => refused.to_string(),
    }
}
