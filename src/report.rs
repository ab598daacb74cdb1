//! What the monitor reports.
//!
//! [`CheckpointNumbers`] holds every number of a checkpoint's report, once: plain
//! `#[repr(C)]` data of `u64` and `f64` fields only, so that the C ABI and the wire record
//! embed it by value and any bytes a peer sends are a valid value. Every other form of the
//! report (its JSON, the MCAP schema, the CSV columns, the run summary, the Python client's
//! record) is derived from [`report_fields`] or checked against it by a test, so a field
//! added here reaches them all or fails a test.

use serde::de::{DeserializeSeed, Deserializer, MapAccess, Visitor};
use serde::{Deserialize, Serialize};
use std::ops::{Deref, DerefMut};

/// The figures of one roadmap: its size, components, and what the witnesses see of it.
/// Plain data: embedded by value in
/// [`CheckpointNumbers`], and the C ABI's `RmFigures`.
///
/// ```
/// use roadmap_monitor::{Monitor, MonitorConfig, space::BoxesSpace};
/// let mut m = Monitor::new(MonitorConfig::builder(2).witnesses(vec![vec![0.5, 0.5]]).build()?, BoxesSpace::unit(2))?;
/// m.add_node(0, &[0.1, 0.1])?;
/// let f = m.figures();
/// assert_eq!((f.nodes, f.components, f.witness_connectable, f.coverage), (1, 1, 1, 1.0));
/// # Ok::<(), Box<dyn std::error::Error>>(())
/// ```
#[repr(C)]
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
pub struct Figures {
    /// Number of nodes.
    pub nodes: u64,
    /// Number of distinct edges.
    pub edges: u64,
    /// Number of connected components.
    pub components: u64,
    /// Number of usable components.
    pub usable_components: u64,
    /// Size of the largest component (0 when empty).
    pub largest_component: u64,
    /// Number of witnesses `W`.
    pub witnesses: u64,
    /// Witnesses that see at least one usable component.
    pub witness_connectable: u64,
    /// `witness_connectable / W` (0 when `W = 0`).
    pub coverage: f64,
    /// Unordered pairs of distinct witnesses that both see one same usable component.
    pub witness_queries: u64,
    /// `witness_queries / (W (W - 1) / 2)` (0 when `W < 2`).
    pub connectivity: f64,
    /// Nodes in usable components over nodes (0 when empty).
    pub efficiency: f64,
    /// Lower end of the Wilson interval of coverage at the config's confidence
    /// ([`MonitorConfig::confidence`](crate::MonitorConfig::confidence)): the roadmap's
    /// coverage of the whole free space, of which `coverage` is the witnesses' estimate.
    /// `[0, 1]` when `W = 0`.
    #[serde(default)]
    pub coverage_low: f64,
    /// Upper end of the coverage interval.
    #[serde(default = "one")]
    pub coverage_high: f64,
    /// Lower end of the interval of connectivity (a U-statistic over witness pairs;
    /// [`connectivity_interval`](crate::confidence::connectivity_interval)). `[0, 1]` when `W < 2`.
    #[serde(default)]
    pub connectivity_low: f64,
    /// Upper end of the connectivity interval.
    #[serde(default = "one")]
    pub connectivity_high: f64,
}

fn one() -> f64 {
    1.0
}

/// The figures of the empty roadmap: no nodes, no witnesses, and the intervals `[0, 1]`
/// (nothing is known yet).
///
/// ```
/// let f = roadmap_monitor::Figures::default();
/// assert_eq!((f.coverage, f.coverage_low, f.coverage_high), (0.0, 0.0, 1.0));
/// ```
impl Default for Figures {
    fn default() -> Self {
        Self {
            nodes: 0,
            edges: 0,
            components: 0,
            usable_components: 0,
            largest_component: 0,
            witnesses: 0,
            witness_connectable: 0,
            coverage: 0.0,
            witness_queries: 0,
            connectivity: 0.0,
            efficiency: 0.0,
            coverage_low: 0.0,
            coverage_high: 1.0,
            connectivity_low: 0.0,
            connectivity_high: 1.0,
        }
    }
}

impl Figures {
    /// The figures as a JSON object, each under its field's name.
    ///
    /// ```
    /// let v = roadmap_monitor::Figures::default().to_json();
    /// assert_eq!(v["usable_components"], 0);
    /// ```
    pub fn to_json(&self) -> serde_json::Map<String, serde_json::Value> {
        match serde_json::to_value(self) {
            Ok(serde_json::Value::Object(map)) => map,
            _ => unreachable!("Figures serializes to an object"),
        }
    }
}

/// Every number of a checkpoint's report: plain data of `u64` and `f64` fields only, laid
/// out as C lays them out. The C ABI's `RmCheckpoint` and the wire's `ReportRecord` embed
/// it by value, so a field added here (with its computation in
/// [`Monitor::checkpoint`](crate::Monitor::checkpoint)) reaches every boundary; the tests
/// of each boundary fail until it does (see [`report_fields`]).
///
/// ```
/// let n = roadmap_monitor::CheckpointNumbers::default();
/// assert_eq!((n.checkpoint, n.figures.coverage_high), (0, 1.0));
/// assert_eq!(std::mem::size_of_val(&n), 8 * roadmap_monitor::report_fields().iter().filter(|f| f.is_number()).count());
/// ```
#[repr(C)]
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
pub struct CheckpointNumbers {
    /// The checkpoint's number, 1-based (0 before the first).
    pub checkpoint: u64,
    /// The figures of the roadmap now.
    pub figures: Figures,
    /// Revealing nodes of the roadmap now against the roadmap at the previous checkpoint.
    pub revealing: u64,
    /// Trapped nodes of the roadmap now against the roadmap at the previous checkpoint.
    pub trapped: u64,
    /// Nodes added since the previous checkpoint.
    pub new_nodes: u64,
    /// Visibility queries the monitor has made so far.
    pub oracle_calls: u64,
    /// The smallest chance per node of progress that the quiet run (the nodes since the
    /// last checkpoint that made progress) rules out at the criterion's confidence,
    /// anytime-valid: with probability at least `1 - delta`, at no checkpoint of a run is
    /// it at or below a chance that every node had. 1 when nothing is ruled out yet.
    /// Measured at the criterion's [`evidence_parameters`](crate::Criterion::evidence_parameters).
    #[serde(default = "one")]
    pub ruled_out_chance: f64,
    /// Nodes added since the last checkpoint that made progress (0 at one that did).
    #[serde(default)]
    pub quiet_nodes: u64,
    /// Witnesses that see no node of the roadmap, of any component: free configurations
    /// the planner's sampler has not come near.
    #[serde(default)]
    pub witness_unreached: u64,
}

/// The numbers before the first checkpoint: the figures of the empty roadmap, nothing
/// counted, nothing ruled out (`ruled_out_chance = 1`).
///
/// ```
/// let n = roadmap_monitor::CheckpointNumbers::default();
/// assert_eq!((n.ruled_out_chance, n.quiet_nodes, n.figures.coverage_high), (1.0, 0, 1.0));
/// ```
impl Default for CheckpointNumbers {
    fn default() -> Self {
        Self {
            checkpoint: 0,
            figures: Figures::default(),
            revealing: 0,
            trapped: 0,
            new_nodes: 0,
            oracle_calls: 0,
            ruled_out_chance: 1.0,
            quiet_nodes: 0,
            witness_unreached: 0,
        }
    }
}

/// What a checkpoint reports: the figures, the nodes revealing, trapped and new against the
/// previous checkpoint, what the quiet run has ruled out, and the verdict (one line of
/// `replay --json`).
/// Its numbers are one [`CheckpointNumbers`], which it dereferences to
/// (`report.revealing` reads `report.numbers.revealing`).
///
/// ```
/// use roadmap_monitor::{Monitor, MonitorConfig, space::BoxesSpace};
/// let mut m = Monitor::new(MonitorConfig::builder(2).build()?, BoxesSpace::unit(2))?;
/// m.add_node(0, &[0.1, 0.1])?;
/// let r = m.checkpoint();
/// assert_eq!((r.checkpoint, r.revealing, r.trapped, r.new_nodes), (1, 1, 0, 1));
/// assert_eq!(r.to_json()["checkpoint"], 1);
/// # Ok::<(), Box<dyn std::error::Error>>(())
/// ```
#[derive(Clone, Debug, Default, PartialEq, Serialize, Deserialize)]
pub struct CheckpointReport {
    /// Every number of the report.
    pub numbers: CheckpointNumbers,
    /// Whether the convergence criterion says converged.
    pub converged: bool,
    /// The name of the criterion that holds, or `None`.
    pub stopped_by: Option<String>,
}

impl Deref for CheckpointReport {
    type Target = CheckpointNumbers;
    fn deref(&self) -> &CheckpointNumbers {
        &self.numbers
    }
}

impl DerefMut for CheckpointReport {
    fn deref_mut(&mut self) -> &mut CheckpointNumbers {
        &mut self.numbers
    }
}

impl CheckpointReport {
    /// One flat JSON object, a line of `replay --json`: the fields of
    /// [`report_fields`].
    ///
    /// ```
    /// # use roadmap_monitor::{Monitor, MonitorConfig, space::BoxesSpace};
    /// # let mut m = Monitor::new(MonitorConfig::builder(2).build()?, BoxesSpace::unit(2))?;
    /// let line = m.checkpoint().to_json();
    /// assert!(line["stopped_by"].is_null() && line["nodes"] == 0);
    /// # Ok::<(), roadmap_monitor::BuildError>(())
    /// ```
    pub fn to_json(&self) -> serde_json::Value {
        let mut map = serde_json::Map::new();
        flatten_into(&mut map, numbers_json(&self.numbers));
        map.insert("converged".into(), self.converged.into());
        map.insert(
            "stopped_by".into(),
            self.stopped_by
                .clone()
                .map_or(serde_json::Value::Null, Into::into),
        );
        serde_json::Value::Object(map)
    }
}

fn numbers_json(numbers: &CheckpointNumbers) -> serde_json::Value {
    serde_json::to_value(numbers).expect("plain numbers serialize")
}

/// Moves the leaves of `value` (an object, maybe nested) into `map` under their own names.
fn flatten_into(map: &mut serde_json::Map<String, serde_json::Value>, value: serde_json::Value) {
    if let serde_json::Value::Object(fields) = value {
        for (name, value) in fields {
            match value {
                serde_json::Value::Object(_) => flatten_into(map, value),
                leaf => {
                    map.insert(name, leaf);
                }
            }
        }
    }
}

/// What a report field holds.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum FieldKind {
    /// A count (`u64`).
    Count,
    /// A real number (`f64`).
    Real,
    /// A yes or no (`converged`).
    Flag,
    /// A text or none (`stopped_by`).
    Text,
}

/// One field of the flat report.
#[derive(Clone, Debug, PartialEq, Eq)]
pub struct ReportField {
    /// Its name in the JSON report, the CSV and the MCAP schema (`nodes`).
    pub name: String,
    /// Its path in [`CheckpointReport`] (`numbers.figures.nodes`).
    pub path: String,
    /// What it holds.
    pub kind: FieldKind,
}

impl ReportField {
    /// Whether it is one of the [`CheckpointNumbers`] (8 bytes each, in layout order).
    ///
    /// ```
    /// assert!(roadmap_monitor::report_fields()[0].is_number());
    /// ```
    pub fn is_number(&self) -> bool {
        matches!(self.kind, FieldKind::Count | FieldKind::Real)
    }
}

/// The fields of the flat report ([`CheckpointReport::to_json`]), read off the types: the
/// [`CheckpointNumbers`] in their layout order (each 8 bytes, so the `i`-th sits at byte
/// `8 i` of it), then `converged` and `stopped_by`. Every boundary's copy of the report
/// is derived from this list or checked against it. O(fields).
///
/// ```
/// use roadmap_monitor::{report_fields, FieldKind};
/// let fields = report_fields();
/// assert_eq!((fields[1].name.as_str(), fields[1].path.as_str()), ("nodes", "numbers.figures.nodes"));
/// assert_eq!(fields.last().map(|f| f.kind), Some(FieldKind::Text));
/// ```
pub fn report_fields() -> Vec<ReportField> {
    // A JSON map keeps no order but the text does: read the leaves back in order.
    let text = serde_json::to_string(&CheckpointNumbers::default()).expect("numbers serialize");
    let mut fields = Leaves {
        path: "numbers".into(),
        name: String::new(),
    }
    .deserialize(&mut serde_json::Deserializer::from_str(&text))
    .expect("the numbers' own JSON reads back");
    for (name, kind) in [
        ("converged", FieldKind::Flag),
        ("stopped_by", FieldKind::Text),
    ] {
        fields.push(ReportField {
            name: name.into(),
            path: name.into(),
            kind,
        });
    }
    fields
}

/// The leaves of one JSON value at `path` (named `name`), in document order.
struct Leaves {
    path: String,
    name: String,
}

impl<'de> DeserializeSeed<'de> for Leaves {
    type Value = Vec<ReportField>;
    fn deserialize<D: Deserializer<'de>>(self, deserializer: D) -> Result<Self::Value, D::Error> {
        deserializer.deserialize_any(self)
    }
}

impl Leaves {
    fn leaf(self, kind: FieldKind) -> Vec<ReportField> {
        vec![ReportField {
            name: self.name,
            path: self.path,
            kind,
        }]
    }
}

impl<'de> Visitor<'de> for Leaves {
    type Value = Vec<ReportField>;

    fn expecting(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.write_str("numbers, or an object of them")
    }

    fn visit_u64<E>(self, _: u64) -> Result<Self::Value, E> {
        Ok(self.leaf(FieldKind::Count))
    }

    fn visit_f64<E>(self, _: f64) -> Result<Self::Value, E> {
        Ok(self.leaf(FieldKind::Real))
    }

    fn visit_map<A: MapAccess<'de>>(self, mut map: A) -> Result<Self::Value, A::Error> {
        let mut fields = Vec::new();
        while let Some(name) = map.next_key::<String>()? {
            let path = format!("{}.{name}", self.path);
            fields.extend(map.next_value_seed(Leaves { path, name })?);
        }
        Ok(fields)
    }
}

/// The room for the name of the criterion that holds in a report of fixed size (the C
/// ABI's `rm_checkpoint`, the wire's `ReportRecord`), its terminating NUL included: names
/// of up to 127 bytes arrive whole.
///
/// ```
/// assert_eq!(roadmap_monitor::client::STOPPED_BY_LEN, 128);
/// ```
pub const STOPPED_BY_LEN: usize = 128;

/// `text` as a text field of `N` bytes, the one rule for every fixed-size text of a report
/// (the C ABI's, the wire's): UTF-8 cut at a character boundary to at most `N - 1` bytes,
/// then NUL bytes to the end, so that the field is always a C string. O(N).
pub(crate) fn text_field<const N: usize>(text: &str) -> [u8; N] {
    let mut field = [0; N];
    let text = fit_text(text, N.saturating_sub(1));
    field[..text.len()].copy_from_slice(text.as_bytes());
    field
}

/// The text of a field [`text_field`] wrote: up to its first NUL (the whole field when a
/// peer sent none), invalid UTF-8 replaced. O(length).
pub(crate) fn field_text(field: &[u8]) -> String {
    let end = field.iter().position(|&b| b == 0).unwrap_or(field.len());
    String::from_utf8_lossy(&field[..end]).into_owned()
}

/// `text` cut to at most `bytes` bytes at a character boundary.
fn fit_text(text: &str, bytes: usize) -> &str {
    let mut end = text.len().min(bytes);
    while !text.is_char_boundary(end) {
        end -= 1;
    }
    &text[..end]
}

/// The ids behind the last checkpoint's counts, for plots and debugging; see
/// [`Monitor::checkpoint_details`](crate::Monitor::checkpoint_details).
///
/// ```
/// let d = roadmap_monitor::CheckpointDetails::default();
/// assert!(d.revealing.is_empty() && d.trapped.is_empty() && d.uncovered_witnesses.is_empty());
/// ```
#[derive(Clone, Debug, Default, PartialEq, Eq, Serialize, Deserialize)]
pub struct CheckpointDetails {
    /// Ids of the revealing nodes, in insertion order.
    pub revealing: Vec<u64>,
    /// Ids of the trapped nodes, in insertion order.
    pub trapped: Vec<u64>,
    /// Positions of the witnesses that see no usable component.
    pub uncovered_witnesses: Vec<usize>,
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn text_is_cut_at_a_character_boundary() {
        assert_eq!(fit_text("spec3b", 4), "spec");
        assert_eq!(fit_text("spec3b", 40), "spec3b");
        assert_eq!(fit_text("é", 1), "");
        assert_eq!(fit_text("aé", 2), "a");
    }

    #[test]
    fn a_text_field_is_always_terminated() {
        let field: [u8; 5] = text_field("abcé");
        assert_eq!(field, *b"abc\0\0");
        assert_eq!(field_text(&field), "abc");
        let field: [u8; 5] = text_field("abcd");
        assert_eq!(
            (field, field_text(&field)),
            (*b"abcd\0", "abcd".to_string())
        );
        assert_eq!(field_text(b"abcde"), "abcde", "a peer's unterminated field");
        assert_eq!(field_text(&text_field::<0>("abc")), "");
    }

    /// The numbers are 8 bytes each with no padding, in the order `report_fields` gives,
    /// so that a boundary may place the `i`-th at byte `8 i`; and the flat JSON has exactly
    /// those fields.
    #[test]
    fn the_fields_are_the_layout_and_the_json() {
        let fields = report_fields();
        let numbers: Vec<&ReportField> = fields.iter().filter(|f| f.is_number()).collect();
        assert_eq!(size_of::<CheckpointNumbers>(), 8 * numbers.len());
        let sample = CheckpointNumbers {
            checkpoint: 1,
            figures: Figures {
                nodes: 2,
                coverage_high: 3.5,
                ..Figures::default()
            },
            oracle_calls: 4,
            ..CheckpointNumbers::default()
        };
        // SAFETY: plain data of 8-byte fields, read as 8-byte words.
        let words: &[u64] =
            unsafe { std::slice::from_raw_parts((&raw const sample).cast::<u64>(), numbers.len()) };
        let at = |name: &str| numbers.iter().position(|f| f.name == name).unwrap();
        assert_eq!(words[at("checkpoint")], 1);
        assert_eq!(words[at("nodes")], 2);
        assert_eq!(f64::from_bits(words[at("coverage_high")]), 3.5);
        assert_eq!(words[at("oracle_calls")], 4);
        let report = CheckpointReport {
            numbers: sample,
            ..CheckpointReport::default()
        };
        let json = report.to_json();
        let mut names: Vec<&str> = fields.iter().map(|f| f.name.as_str()).collect();
        names.sort_unstable();
        let keys: Vec<&str> = json
            .as_object()
            .unwrap()
            .keys()
            .map(String::as_str)
            .collect();
        assert_eq!(keys, names);
        for f in &fields {
            let value = &json[&f.name];
            let kind_ok = match f.kind {
                FieldKind::Count => value.is_u64(),
                FieldKind::Real => value.is_f64(),
                FieldKind::Flag => value.is_boolean(),
                FieldKind::Text => value.is_null() || value.is_string(),
            };
            assert!(kind_ok, "{}: {value}", f.name);
        }
    }
}
