//! `roadmap-monitor convert`: event files between JSON lines, the binary log and MCAP; and the
//! run settings that `replay`, `criteria` and `convert` take from a log's header unless
//! the command line says otherwise.

use super::CliError;
use super::common;
use crate::catalogue::LoadedScene;
use crate::log::{EventRecorder, EventSource, EventsError, LogHeader, Recorder, open_events};
use crate::{Criterion, Event, MonitorConfig, UsableBasis};
use std::io::{BufWriter, Write};
use std::path::PathBuf;

/// The scene, witnesses, usable fraction and basis, and criterion of a run. Each option
/// given overrides what a recording's header (binary log or MCAP) says; an option neither given nor in a
/// header takes its default (x = 0.01, basis largest, no witnesses). The criterion is one
/// rule: any criterion option given describes the criterion whole (parameters not given
/// take that rule's defaults, never the log's); with none, the log's own criterion, else
/// the crate's default.
#[derive(clap::Args, Debug, Clone, Default)]
pub struct RunSettings {
    /// A scene file or the name of a built-in scene [default: the one the log names].
    #[arg(long)]
    pub scene: Option<String>,
    /// A witness file, JSON `{"witnesses": [[..], ..]}` [default: the log's witnesses,
    /// else none].
    #[arg(long)]
    pub witnesses: Option<PathBuf>,
    /// The usable fraction x in [0, 1] [default: the log's, else 0.01].
    #[arg(long, value_parser = common::parse_fraction, allow_negative_numbers = true)]
    pub usable_fraction: Option<f64>,
    /// What x is a fraction of: largest (component) or total (nodes) [default: the
    /// log's, else largest].
    #[arg(long)]
    pub usable_basis: Option<UsableBasis>,
    #[command(flatten)]
    pub criterion: common::CriterionChoice,
    /// Stop (without converging) once the roadmap has this many nodes.
    #[arg(long)]
    pub max_nodes: Option<u64>,
}

impl RunSettings {
    /// The criterion: the one the criterion options describe, else the header's (the
    /// run's own), else the crate's default; or'ed with `--max-nodes` when given.
    pub fn criterion(&self, header: Option<&LogHeader>) -> Result<Criterion, CliError> {
        if self.max_nodes == Some(0) {
            return Err(CliError::bad_input("--max-nodes: must be at least 1 node"));
        }
        let own = header.map_or_else(Criterion::default, |h| h.config.criterion().clone());
        common::criterion_with_cap(&self.criterion, self.max_nodes, own)
    }

    /// The scene: `--scene`, else the one the header names; `None` when neither says.
    /// Warns on standard error when `--scene` overrides a header scene of another
    /// fingerprint.
    pub fn scene(&self, header: Option<&LogHeader>) -> Result<Option<LoadedScene>, CliError> {
        let name = match (&self.scene, header.and_then(|h| h.scene.as_ref())) {
            (Some(given), _) => given,
            (None, Some(logged)) => logged,
            (None, None) => return Ok(None),
        };
        let scene = common::scene(name)?;
        if let Some(logged) = header.and_then(|h| h.scene_fingerprint)
            && logged != scene.fingerprint
        {
            eprintln!(
                "roadmap-monitor: warning: scene {} (fingerprint {:016x}) is not the recorded scene {} (fingerprint {logged:016x})",
                scene.name,
                scene.fingerprint,
                header.and_then(|h| h.scene.as_deref()).unwrap_or("?")
            );
        }
        Ok(Some(scene))
    }

    /// The config of dimension `dimension`: the options over the header (of the log at
    /// `events`, named in errors) over the defaults.
    pub fn config(
        &self,
        events: &std::path::Path,
        header: Option<&LogHeader>,
        dimension: usize,
    ) -> Result<MonitorConfig, CliError> {
        let logged = header.map(|h| &h.config);
        if let Some(c) = logged
            && c.dimension() != dimension
        {
            return Err(CliError::bad_input(format!(
                "{}: the event log is {}-D but the scene is {dimension}-D",
                events.display(),
                c.dimension()
            )));
        }
        let witnesses = match (&self.witnesses, logged) {
            (Some(_), _) => common::witnesses(&self.witnesses)?,
            (None, Some(c)) => c.witnesses().map(<[f64]>::to_vec).collect(),
            (None, None) => Vec::new(),
        };
        let config = MonitorConfig::builder(dimension)
            .usable_fraction(
                self.usable_fraction
                    .or(logged.map(MonitorConfig::usable_fraction))
                    .unwrap_or(0.01),
            )
            .usable_basis(
                self.usable_basis
                    .or(logged.map(MonitorConfig::usable_basis))
                    .unwrap_or_default(),
            )
            .witnesses(witnesses)
            .criterion(self.criterion(header)?)
            .confidence(self.criterion.confidence_or(
                logged.map_or(crate::DEFAULT_CONFIDENCE, MonitorConfig::confidence),
            )?)
            .build();
        config.map_err(|e| {
            let at = match &e {
                crate::BuildError::Witness { .. } => self
                    .witnesses
                    .as_ref()
                    .map_or(format!("{}: the log's witnesses", events.display()), |p| {
                        p.display().to_string()
                    }),
                crate::BuildError::UsableFraction(_) => "--usable-fraction".into(),
                crate::BuildError::Criterion(_) => "--criterion".into(),
                _ => "config".into(),
            };
            CliError::bad_input(format!("{at}: {e}"))
        })
    }

    /// Turns `Monitor::new`'s error into one line naming the witness file (or the log at
    /// `events`, for its own witnesses) or the scene at fault.
    pub fn monitor_error(
        &self,
        error: crate::BuildError,
        events: &std::path::Path,
        scene: &LoadedScene,
    ) -> CliError {
        let at = match &error {
            crate::BuildError::Witness { index, .. } => match &self.witnesses {
                Some(p) => format!("{}: witnesses[{index}]", p.display()),
                None => format!("{}: the event log's witness {index}", events.display()),
            },
            _ => scene.name.clone(),
        };
        CliError::bad_input(format!("{at}: {error}"))
    }

    /// Opens `events` and settles scene and config, for commands that run a monitor:
    /// the scene must be given or named by the log.
    pub fn open(
        &self,
        events: &std::path::Path,
    ) -> Result<(EventSource, LoadedScene, MonitorConfig), CliError> {
        let source = open_events(events).map_err(events_error)?;
        let scene = self.scene(source.header())?.ok_or_else(|| {
            CliError::bad_input(format!(
                "{}: --scene is required (the event file names no scene)",
                events.display()
            ))
        })?;
        let config = self.config(events, source.header(), scene.space.state_dimension())?;
        Ok((source, scene, config))
    }
}

/// A bad event file is bad input (exit 2).
pub fn events_error(e: EventsError) -> CliError {
    CliError::bad_input(e.to_string())
}

#[derive(clap::Args, Debug)]
pub struct Args {
    #[command(flatten)]
    pub settings: RunSettings,
    /// The input event file (JSON lines, binary log or MCAP; told apart by the first bytes).
    #[arg(long)]
    pub events: PathBuf,
    /// The output: a name ending in `.jsonl` gets JSON lines, `.mcap` an MCAP recording
    /// (with checkpoint reports when the scene is known), any other the binary log.
    #[arg(long)]
    pub out: PathBuf,
    /// Print a JSON summary.
    #[arg(long)]
    pub json: bool,
}

/// What `convert --out` writes, by the file name's extension.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
enum OutFormat {
    Jsonl,
    Binary,
    Mcap,
}

impl OutFormat {
    fn of(out: &std::path::Path) -> Result<Self, CliError> {
        match out.extension().and_then(|e| e.to_str()) {
            Some("jsonl") => Ok(Self::Jsonl),
            #[cfg(feature = "mcap")]
            Some("mcap") => Ok(Self::Mcap),
            #[cfg(not(feature = "mcap"))]
            Some("mcap") => Err(CliError::bad_input(
                "--out: this build writes no MCAP (the `mcap` feature is off)",
            )),
            _ => Ok(Self::Binary),
        }
    }

    fn name(self) -> &'static str {
        match self {
            Self::Jsonl => "jsonl",
            Self::Binary => "binary",
            Self::Mcap => "mcap",
        }
    }

    fn description(self) -> &'static str {
        match self {
            Self::Jsonl => "JSON lines",
            Self::Binary => "binary log",
            Self::Mcap => "MCAP",
        }
    }
}

/// Records the `buffered` events, then the rest of `source`, into `recorder`; with a
/// `monitor`, each checkpoint is recorded with the report the monitor gives for it.
/// Returns the recorder and the number of events.
fn copy_events<R: EventRecorder, V: crate::Visibility>(
    buffered: Vec<Event>,
    source: &mut EventSource,
    mut recorder: R,
    mut monitor: Option<crate::Monitor<V>>,
) -> Result<(R, u64), CliError> {
    let path = source.path().display().to_string();
    let mut count = 0u64;
    let mut record = |recorder: &mut R, event: &Event, at: &dyn Fn() -> String| {
        let report = match monitor.as_mut() {
            Some(m) => m
                .apply(event)
                .map_err(|e| CliError::bad_input(format!("{path}: {}: {e}", at())))?,
            None => None,
        };
        match report {
            Some(report) => recorder.record_checkpoint(&report),
            None => recorder.record_ref(crate::EventRef::from_event(event)),
        }
        .map_err(|e| CliError::failure(e.to_string()))
    };
    for event in &buffered {
        record(&mut recorder, event, &|| {
            "an event before the first node".into()
        })?;
        count += 1;
    }
    while let Some(event) = source.next() {
        let event = event.map_err(events_error)?;
        let position = EventSource::position(source);
        record(&mut recorder, &event, &|| position.to_string())?;
        count += 1;
    }
    Ok((recorder, count))
}

/// Whether `a` and `b` name the same existing file (the same device and inode).
fn same_file(a: &std::path::Path, b: &std::path::Path) -> bool {
    #[cfg(unix)]
    {
        use std::os::unix::fs::MetadataExt;
        match (std::fs::metadata(a), std::fs::metadata(b)) {
            (Ok(x), Ok(y)) => x.dev() == y.dev() && x.ino() == y.ino(),
            _ => false,
        }
    }
    #[cfg(not(unix))]
    {
        a.canonicalize()
            .ok()
            .is_some_and(|x| b.canonicalize().ok() == Some(x))
    }
}

/// A node state that JSON lines cannot hold (NaN or an infinity would be written as
/// `null` and not read back): the index and value of its first such coordinate.
fn unwritable_in_json(event: &Event) -> Option<(u64, usize, f64)> {
    match event {
        Event::Node { id, q } => q
            .iter()
            .position(|x| !x.is_finite())
            .map(|i| (*id, i, q[i])),
        _ => None,
    }
}

pub fn run(args: Args) -> Result<(), CliError> {
    if same_file(&args.events, &args.out) {
        return Err(CliError::bad_input(format!(
            "--out {}: is the input file itself (it would be overwritten while read)",
            args.out.display()
        )));
    }
    let mut source = open_events(&args.events).map_err(events_error)?;
    let format = OutFormat::of(&args.out)?;
    let to_jsonl = format == OutFormat::Jsonl;
    let out_name = args.out.display().to_string();
    let write_error = |e: std::io::Error| CliError::failure(format!("{out_name}: {e}"));
    let mut count = 0u64;
    if to_jsonl {
        let file = std::fs::File::create(&args.out).map_err(write_error)?;
        let mut out = BufWriter::new(file);
        let written = (|| {
            while let Some(event) = source.next() {
                let event = event.map_err(events_error)?;
                if let Some((id, i, x)) = unwritable_in_json(&event) {
                    return Err(CliError::bad_input(format!(
                        "{}: {}: node {id}: q[{i}] is {x}, which JSON lines cannot hold (convert to a binary log or MCAP instead)",
                        args.events.display(),
                        source.position()
                    )));
                }
                let line = serde_json::to_string(&event).expect("events serialize");
                writeln!(out, "{line}").map_err(write_error)?;
                count += 1;
            }
            out.flush().map_err(write_error)
        })();
        if let Err(e) = written {
            // No half-written file that reads as a shorter run.
            drop(out);
            let _ = std::fs::remove_file(&args.out);
            return Err(e);
        }
    } else {
        // The header needs the dimension: the scene's, the log's, or the first node's.
        let header = source.header().cloned();
        let scene = args.settings.scene(header.as_ref())?;
        let mut buffered: Vec<Event> = Vec::new();
        let dimension = match (&scene, &header) {
            (Some(s), _) => s.space.state_dimension(),
            (None, Some(h)) => h.config.dimension(),
            (None, None) => loop {
                match source.next() {
                    Some(event) => {
                        let event = event.map_err(events_error)?;
                        let d = match &event {
                            Event::Node { q, .. } => Some(q.len()),
                            _ => None,
                        };
                        buffered.push(event);
                        if let Some(d) = d {
                            break d;
                        }
                    }
                    None => break 1,
                }
            },
        };
        let config = args
            .settings
            .config(&args.events, header.as_ref(), dimension)?;
        let mut log_header = LogHeader::new(config);
        if let Some(s) = &scene {
            log_header = log_header.with_scene(s.name.clone(), s.fingerprint);
        }
        let failed = |e: crate::log::RecordError| CliError::failure(format!("{out_name}: {e}"));
        if format == OutFormat::Mcap {
            #[cfg(feature = "mcap")]
            {
                // The checkpoint channel needs the reports: replay when the scene is known.
                let monitor = match &scene {
                    Some(s) => Some(
                        crate::Monitor::new(log_header.config.clone(), s.space.clone())
                            .map_err(|e| args.settings.monitor_error(e, &args.events, s))?,
                    ),
                    None => None,
                };
                let recorder =
                    crate::log::McapRecorder::create(&args.out, &log_header).map_err(failed)?;
                let (recorder, written) = copy_events(buffered, &mut source, recorder, monitor)?;
                count = written;
                recorder.finish().map_err(failed)?;
            }
        } else {
            // Synced to disk once at the end, not at every checkpoint as a live recording
            // is: the input still holds every event should the copy be cut.
            let file = std::fs::File::create(&args.out).map_err(write_error)?;
            let recorder = Recorder::new(BufWriter::new(file), &log_header)
                .map_err(|e| CliError::failure(format!("{out_name}: {e}")))?;
            let (recorder, written) = copy_events::<
                _,
                std::sync::Arc<dyn crate::space::StateSpace + Send + Sync>,
            >(buffered, &mut source, recorder, None)?;
            count = written;
            let file = recorder
                .finish()
                .map_err(failed)?
                .into_inner()
                .map_err(|e| write_error(e.into_error()))?;
            file.sync_all().map_err(write_error)?;
        }
    }
    let summary = serde_json::json!({
        "events": count,
        "in": args.events.display().to_string(),
        "out": out_name,
        "format": format.name(),
    });
    if args.json {
        common::print_json(&summary);
    } else {
        crate::cli::outln!(
            "{count} events from {} to {} ({})",
            args.events.display(),
            args.out.display(),
            format.description()
        );
    }
    Ok(())
}
