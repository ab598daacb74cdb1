//! Readers for the JSON files: roadmaps, witnesses and JSON-lines event streams, and
//! OMPL's PlannerData GraphML export.
//!
//! Every error names the file, then the line (event streams) or the field (as a path such
//! as `nodes[3].q[1]`), then what is wrong.

mod files;
mod graphml;

pub use crate::roadmap::RoadmapNode;
pub use files::{
    EventLines, MAX_EVENT_LINE_BYTES, MAX_TEXT_FILE_BYTES, ReadError, RoadmapFile,
    parse_event_line, parse_roadmap, parse_witnesses, read_roadmap, read_roadmap_text,
    read_witnesses,
};
pub(crate) use files::{open_regular, read_text_capped};
pub use graphml::parse_graphml;
