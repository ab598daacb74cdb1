use super::files::{ReadError, RoadmapFile};
use crate::roadmap::RoadmapNode;
use quick_xml::Reader;
use quick_xml::events::{BytesStart, Event};
use std::collections::HashMap;
use std::path::Path;

fn attribute(element: &BytesStart, name: &[u8]) -> Option<String> {
    element
        .attributes()
        .flatten()
        .find(|a| a.key.as_ref() == name)
        .and_then(|a| a.unescape_value().ok().map(|v| v.into_owned()))
}

/// Parses an OMPL `PlannerData::printGraphML` export (GraphML): each vertex's `coords`
/// property (the state's real values, separated by commas or spaces) becomes a node whose
/// id is its position in the file, each edge an edge (OMPL writes both directions; a
/// repeated edge changes nothing). `path` names the file in errors.
///
/// # Errors
///
/// [`ReadError`] naming the line and what is wrong: malformed XML, no `coords` key, a
/// vertex without coordinates or with a value that is not a finite number, an edge to an
/// unknown vertex.
///
/// ```
/// let text = r#"<?xml version="1.0"?>
/// <graphml><key id="key0" for="node" attr.name="coords" attr.type="string"/>
/// <graph id="G" edgedefault="undirected">
/// <node id="n0"><data key="key0">0.1,0.2</data></node>
/// <node id="n1"><data key="key0">0.3,0.4</data></node>
/// <edge id="e0" source="n0" target="n1"/><edge id="e1" source="n1" target="n0"/>
/// </graph></graphml>"#;
/// let map = roadmap_monitor::io::parse_graphml("pd.graphml", text)?;
/// assert_eq!(map.nodes[1].q, vec![0.3, 0.4]);
/// assert_eq!(map.edges.len(), 2);
/// # Ok::<(), roadmap_monitor::io::ReadError>(())
/// ```
pub fn parse_graphml(path: impl AsRef<Path>, text: &str) -> Result<RoadmapFile, ReadError> {
    let path = path.as_ref();
    // Lines counted forward from the last event's offset: each byte is scanned once.
    let mut counted_to = 0usize;
    let mut lines_before = 0usize;
    let mut line_at = |offset: u64| {
        let offset = (offset as usize).min(text.len()).max(counted_to);
        lines_before += text.as_bytes()[counted_to..offset]
            .iter()
            .filter(|&&b| b == b'\n')
            .count();
        counted_to = offset;
        lines_before + 1
    };
    let mut reader = Reader::from_str(text);
    // Open elements, to refuse a file cut short; the root must be <graphml>.
    let mut depth = 0usize;
    let mut seen_root = false;
    let mut coords_key: Option<String> = None;
    let mut ids: HashMap<String, u64> = HashMap::new();
    let mut map = RoadmapFile::default();
    let mut in_node: Option<String> = None;
    let mut in_coords = false;
    let mut coords_text = String::new();
    let mut edges: Vec<(String, String, usize)> = Vec::new();
    loop {
        let at = reader.buffer_position();
        let event = reader.read_event().map_err(|e| {
            ReadError::new(path, format!("malformed XML: {e}")).at_line(line_at(at))
        })?;
        let line = line_at(at);
        match &event {
            Event::Start(e) | Event::Empty(e) => {
                if depth == 0 {
                    if seen_root {
                        return Err(ReadError::new(path, "a second root element").at_line(line));
                    }
                    if e.local_name().as_ref() != b"graphml" {
                        return Err(ReadError::new(
                            path,
                            format!(
                                "not GraphML: the root element is <{}>, not <graphml>",
                                String::from_utf8_lossy(e.name().as_ref())
                            ),
                        )
                        .at_line(line));
                    }
                    seen_root = true;
                }
                if matches!(event, Event::Start(_)) {
                    depth += 1;
                }
            }
            Event::End(_) => depth = depth.saturating_sub(1),
            Event::Text(t) if depth == 0 && !t.iter().all(|b| b.is_ascii_whitespace()) => {
                return Err(ReadError::new(
                    path,
                    "not GraphML: text outside the <graphml> element",
                )
                .at_line(line));
            }
            Event::CData(_) if depth == 0 => {
                return Err(ReadError::new(
                    path,
                    "not GraphML: CDATA outside the <graphml> element",
                )
                .at_line(line));
            }
            Event::Eof if !seen_root => {
                return Err(ReadError::new(path, "not GraphML: no <graphml> element").at_line(line));
            }
            Event::Eof if depth > 0 => {
                return Err(ReadError::new(
                    path,
                    format!("the file ends inside an element ({depth} not closed)"),
                )
                .at_line(line));
            }
            _ => {}
        }
        match event {
            Event::Eof => break,
            Event::Start(e) | Event::Empty(e)
                if e.name().as_ref() == b"key"
                    && attribute(&e, b"attr.name").as_deref() == Some("coords")
                    && attribute(&e, b"for").as_deref() != Some("edge") =>
            {
                coords_key = attribute(&e, b"id");
            }
            Event::Start(e) if e.name().as_ref() == b"node" => {
                let id = attribute(&e, b"id")
                    .ok_or_else(|| ReadError::new(path, "node: no id attribute").at_line(line))?;
                in_node = Some(id);
                coords_text.clear();
            }
            Event::Empty(e) if e.name().as_ref() == b"node" => {
                return Err(ReadError::new(path, "node: no coords").at_line(line));
            }
            Event::Start(e) if e.name().as_ref() == b"data" && in_node.is_some() => {
                in_coords = coords_key.is_some() && attribute(&e, b"key") == coords_key;
            }
            Event::Text(t) if in_coords => {
                let piece = t
                    .decode()
                    .map_err(|e| ReadError::new(path, format!("coords: {e}")).at_line(line))?;
                coords_text.push_str(&piece);
            }
            Event::End(e) if e.name().as_ref() == b"data" => in_coords = false,
            Event::End(e) if e.name().as_ref() == b"node" => {
                let name = in_node.take().unwrap_or_default();
                if coords_key.is_none() {
                    return Err(ReadError::new(
                        path,
                        "no <key> with attr.name=\"coords\" before the nodes",
                    )
                    .at_line(line));
                }
                let q = coords_text
                    .split(|c: char| c == ',' || c.is_whitespace())
                    .filter(|s| !s.is_empty())
                    .map(|s| s.parse::<f64>().ok().filter(|v| v.is_finite()))
                    .collect::<Option<Vec<f64>>>()
                    .ok_or_else(|| {
                        ReadError::new(
                            path,
                            format!(
                                "node {name}: coords {:?} are not finite numbers",
                                coords_text.trim()
                            ),
                        )
                        .at_line(line)
                    })?;
                if q.is_empty() {
                    return Err(
                        ReadError::new(path, format!("node {name}: no coords")).at_line(line)
                    );
                }
                let id = map.nodes.len() as u64;
                if ids.insert(name.clone(), id).is_some() {
                    return Err(
                        ReadError::new(path, format!("node {name}: id used twice")).at_line(line)
                    );
                }
                map.nodes.push(RoadmapNode { id, q });
            }
            Event::Start(e) | Event::Empty(e) if e.name().as_ref() == b"edge" => {
                let end = |name: &[u8]| {
                    attribute(&e, name).ok_or_else(|| {
                        ReadError::new(
                            path,
                            format!("edge: no {} attribute", String::from_utf8_lossy(name)),
                        )
                        .at_line(line)
                    })
                };
                edges.push((end(b"source")?, end(b"target")?, line));
            }
            _ => {}
        }
    }
    for (source, target, line) in edges {
        let find = |name: &str| {
            ids.get(name).copied().ok_or_else(|| {
                ReadError::new(path, format!("edge: unknown vertex {name:?}")).at_line(line)
            })
        };
        map.edges.push([find(&source)?, find(&target)?]);
    }
    Ok(map)
}
